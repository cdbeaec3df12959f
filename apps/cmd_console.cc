// mvcap console: the operator's web page (console/console_server.h) for the live rig,
// calibration feedback, take review and marker placement, served until Ctrl-C.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "apps/commands.h"
#include "capture/video_codec.h"
#include "console/console_server.h"

namespace mvcap {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

struct ConsoleArgs {
  ConsoleOptions options;
  std::string codec = "ffvhuff";
  int queue_mb = 1024;
};

/// Runs `mvcap <command_line>` in-process for the page (calibrate), returning its error line.
std::string RunStage(const std::string& command_line) {
  CLI::App app{"mvcap"};
  RegisterCalibrateCommand(app);
  try {
    app.parse(command_line, false);
  } catch (const CLI::ParseError& e) {
    return std::string("bad arguments: ") + e.what();
  } catch (const CommandError& e) {
    return e.message;
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

void Run(ConsoleArgs& a) {
  a.options.recorder.codec = *ParseVideoCodec(a.codec);
  a.options.record_queue_bytes = int64_t{a.queue_mb} << 20;
  std::string error;
  auto console = ConsoleServer::Create(a.options, RunStage, &error);
  if (!console) throw CommandError{error};
  std::printf("mvcap console: open %s\n", console->Url().c_str());
  std::fflush(stdout);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::thread watcher([&console] {
    while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    console->Stop();
  });
  console->Serve();
  g_stop = true;
  watcher.join();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  spdlog::info("console: stopped");
}

}  // namespace

void RegisterConsoleCommand(CLI::App& app) {
  auto a = std::make_shared<ConsoleArgs>();
  CLI::App* cmd = app.add_subcommand(
      "console", "Serve the operator console (live rig, calibration, review, markers)");
  cmd->add_option("--camera", a->options.camera_specs,
                  "Live camera: aravis:<id>, v4l2:/dev/videoN or take:<dir> (replayed at its pace, "
                  "looped); repeat");
  cmd->add_option(
      "--take", a->options.folders,
      "A take or results folder the page may open (demo output, calibration take, ...); repeat");
  cmd->add_option("--port", a->options.port, "TCP port (0: any free port)")
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--listen", a->options.listen,
                  "Address to bind (default 127.0.0.1: this machine only)");
  cmd->add_option("--token", a->options.token,
                  "Access token (default: a random one, printed in the URL)");
  cmd->add_option("--record-dir", a->options.record_dir,
                  "Folder under which recorded takes are created");
  cmd->add_option(
         "--codec", a->codec,
         "Recording codec: ffvhuff (default; lossless, a third of FFV1's CPU), ffv1 (lossless, "
         "2-3x smaller), mjpeg or raw")
      ->check(CLI::IsMember({"ffvhuff", "ffv1", "mjpeg", "raw"}));
  cmd->add_option("--queue-mb", a->queue_mb,
                  "Memory for frames waiting to be encoded while recording, all cameras, MiB "
                  "(each camera's queue: its share, 2-10 s of frames)")
      ->check(CLI::Range(0, 1 << 20));
  cmd->add_option("--board", a->options.board, "board.yaml for the calibration view");
  cmd->add_option("--scan", a->options.scan,
                  "Scan for the marker placement view (with --template-skin)");
  cmd->add_option("--template-skin", a->options.template_skin,
                  "Skinned template (.json) for the marker placement view");
  cmd->add_option("--markers", a->options.markers,
                  "markers.json to start the marker placement from (default: the automatic set)");
  cmd->add_option(
      "--rig", a->options.rig,
      "Rig the reviewed results were tracked with (default <results>/calibration/rig.yaml)");
  cmd->callback([a] { Run(*a); });
}

}  // namespace mvcap
