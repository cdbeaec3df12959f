#pragma once
/// V4L2 mode negotiation, independent of a device: pick the pixel format, size and frame rate
/// from what a camera lists (VIDIOC_ENUM_FMT / ENUM_FRAMESIZES / ENUM_FRAMEINTERVALS).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace mvcap {

/// One discrete mode a V4L2 device offers.
struct V4l2Mode {
  uint32_t fourcc = 0;  ///< V4L2_PIX_FMT_* ("MJPG", "YUYV")
  int width = 0;        ///< pixels
  int height = 0;       ///< pixels
  double fps = 0;       ///< frames per second (1 / frame interval)
};

struct V4l2ModeRequest {
  /// Wanted fourcc; "" prefers MJPG (least USB bandwidth), then YUYV, then anything convertible.
  std::string fourcc;
  int width = 640;   ///< pixels; the closest size (by |dw| + |dh|) is chosen when not offered
  int height = 480;  ///< pixels
  double fps = 30;   ///< the closest rate is chosen, higher preferred on ties
};

/// "MJPG" for V4L2_PIX_FMT_MJPEG, etc. (four characters, little-endian order).
std::string FourccToString(uint32_t fourcc);
/// Inverse of FourccToString; 0 unless the string has exactly four characters.
uint32_t FourccFromString(const std::string& text);
/// True for the formats the V4L2 source decodes (MJPG, JPEG, YUYV, and GREY as mono8).
bool IsSupportedV4l2Fourcc(uint32_t fourcc);

/// Chooses the mode closest to `request` among `available`: fourcc first (the requested one, or
/// the preference order), then size, then frame rate. std::nullopt when no supported fourcc is
/// offered, or the requested fourcc is not.
std::optional<V4l2Mode> ChooseV4l2Mode(const std::vector<V4l2Mode>& available,
                                       const V4l2ModeRequest& request);

/// "MJPG 1280x720 @ 30 fps".
std::string V4l2ModeString(const V4l2Mode& mode);

}  // namespace mvcap
