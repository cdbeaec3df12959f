#pragma once
/// Opening frame sources from command-line specs: "aravis:<address|serial|id>",
/// "v4l2:/dev/videoN", "take:<dir>" (every camera of a recorded take).

#include <memory>
#include <string>
#include <vector>

#include "capture/camera_info.h"
#include "capture/frame_source.h"
#include "capture/trigger_mode.h"

namespace mvcap {

/// Settings shared by every camera opened for one capture; 0 / "" keep the camera's own.
struct SourceSettings {
  std::string pixel_format;   ///< Aravis GenICam name ("Mono8") or V4L2 fourcc ("MJPG", "YUYV")
  int width = 0, height = 0;  ///< pixels
  double frame_rate = 0;      ///< frames per second
  double exposure_us = 0;     ///< microseconds
  double gain = -1;           ///< camera units (dB on most GenICam cameras)
  TriggerMode trigger = TriggerMode::kFree;
  std::string trigger_line = "Line0";  ///< hardware trigger input
  bool packet_resend = true;           ///< GigE Vision
  int packet_size = 0;                 ///< GigE Vision, bytes
  std::string clock = "device";        ///< "device" or "host-monotonic"
  /// GigE Vision receive path: Aravis's packet socket (true, its default as root) or a UDP
  /// socket (false); AravisSourceOptions::packet_socket, capture/README.md "Capture under load".
  bool packet_socket = true;
};

/// Parses the GigE Vision receive path of `mvcap capture --gige-socket`: "packet" (Aravis's
/// packet socket) sets *packet_socket true, "udp" false. Anything else returns false with a
/// message naming the value and the two choices; *packet_socket is then unchanged.
bool ParseGigeSocket(const std::string& text, bool* packet_socket, std::string* error);

/// Splits "kind:rest". Returns false with a message for an unknown kind or an empty rest.
bool ParseSourceSpec(const std::string& spec, std::string* kind, std::string* address,
                     std::string* error);

/// Opens the sources of one spec (a take gives one per camera; others give one). Names are the
/// camera's serial (Aravis), device basename (V4L2) or take camera name. Returns false with one
/// line naming the camera on failure; kinds not built in (MVCAP_WITH_ARAVIS=OFF) fail too.
bool OpenSources(const std::string& spec, const SourceSettings& settings,
                 std::vector<std::unique_ptr<FrameSource>>* sources, std::string* error);

/// Every V4L2 and Aravis device present, with modes (what `mvcap cameras` prints).
std::vector<CameraInfo> ListCameras(bool with_modes);

}  // namespace mvcap
