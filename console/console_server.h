#pragma once
/// `mvcap console`: one local web page over HTTP for the live rig, calibration feedback, take
/// review and marker placement. The server (cpp-httplib) binds to 127.0.0.1 unless told
/// otherwise, answers only requests that carry the access token and come from its own origin
/// (console/request_guard.h), and serves files only from the folders it was started with
/// (console/served_folders.h). The page's assets are compiled into the binary.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "capture/recorder.h"

namespace mvcap {

struct ConsoleOptions {
  std::string listen = "127.0.0.1";       ///< address to bind
  int port = 8470;                        ///< 0: any free port (ConsoleServer::port() says which)
  std::string token;                      ///< "" draws a random one (console/access_token.h)
  std::vector<std::string> camera_specs;  ///< live cameras (`mvcap capture --camera` specs)
  /// Takes and results folders the page may open; the first results folder (a track report in
  /// it or in its tracking/) is reviewed.
  std::vector<std::string> folders;
  std::string record_dir = ".";  ///< recorded takes go to record_dir/<name>
  RecorderOptions recorder;      ///< codec, queue for recording
  /// Memory the recorder's queues may hold while recording, bytes (LiveSessionOptions).
  int64_t record_queue_bytes = int64_t{1} << 30;
  std::string board;  ///< board.yaml for the calibration view ("" : none)
  /// The rig the reviewed results were tracked with ("": <results>/calibration/rig.yaml).
  std::string rig;
  /// Marker placement: the scan and the skinned template (.json); the tracked template_mesh/
  /// comes from the reviewed results. Saved markers go to record_dir/markers.json.
  std::string scan, template_skin;
  std::string markers;  ///< markers.json to start from ("": the default set)
  int threads = 8;      ///< HTTP worker threads
  /// Throws std::invalid_argument naming the field when out of range.
  void Check() const;
};

/// A stage the console can run in-process with the command line's own code (`mvcap calibrate`
/// ...): gets the arguments after `mvcap`, returns "" on success or the error line.
using StageRunner = std::function<std::string(const std::string& command_line)>;

class ConsoleServer {
 public:
  /// Opens the cameras and folders and binds the socket (nothing is served yet). Returns nullptr
  /// with one line naming the camera, folder or address on failure.
  static std::unique_ptr<ConsoleServer> Create(const ConsoleOptions& options, StageRunner run_stage,
                                               std::string* error);
  ~ConsoleServer();

  /// Serves until Stop() (from another thread or a signal handler's thread).
  void Serve();
  /// Ends Serve(); safe from any thread.
  void Stop();

  int port() const;
  const std::string& token() const;
  /// "http://<listen>:<port>/?token=<token>", what the operator opens.
  std::string Url() const;

  struct Impl;

 private:
  ConsoleServer();
  std::unique_ptr<Impl> impl_;
};

}  // namespace mvcap
