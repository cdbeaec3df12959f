#pragma once
/// What `mvcap cameras` lists about one device.

#include <string>
#include <vector>

namespace mvcap {

struct CameraInfo {
  std::string kind;      ///< "aravis" or "v4l2"
  std::string id;        ///< what --camera kind:<id> accepts (address, serial or /dev/videoN)
  std::string serial;    ///< serial number, "" if unknown
  std::string model;     ///< vendor and model
  std::string protocol;  ///< "GigEVision", "USB3Vision", "V4L2"
  /// Modes as readable lines: "Mono8 512x512 @ 25 fps", "MJPG 1280x720 @ 30/1", ...
  std::vector<std::string> modes;
};

}  // namespace mvcap
