#include "capture/source_spec.h"

#include "capture/take.h"
#include "capture/take_source.h"
#ifdef MVCAP_WITH_ARAVIS
#include "capture/aravis_source.h"
#endif
#ifdef MVCAP_WITH_V4L2
#include "capture/v4l2_source.h"
#endif

namespace mvcap {

bool ParseSourceSpec(const std::string& spec, std::string* kind, std::string* address,
                     std::string* error) {
  const size_t colon = spec.find(':');
  if (colon == std::string::npos || colon + 1 >= spec.size()) {
    if (error)
      *error =
          "camera '" + spec + "': expected aravis:<address|serial>, v4l2:/dev/videoN or take:<dir>";
    return false;
  }
  *kind = spec.substr(0, colon);
  *address = spec.substr(colon + 1);
  if (*kind != "aravis" && *kind != "v4l2" && *kind != "take") {
    if (error) *error = "camera '" + spec + "': unknown kind '" + *kind + "' (aravis, v4l2, take)";
    return false;
  }
  return true;
}

bool ParseGigeSocket(const std::string& text, bool* packet_socket, std::string* error) {
  if (text != "packet" && text != "udp") {
    if (error) *error = "GigE Vision socket '" + text + "': expected packet or udp";
    return false;
  }
  *packet_socket = text == "packet";
  return true;
}

bool OpenSources(const std::string& spec, const SourceSettings& settings,
                 std::vector<std::unique_ptr<FrameSource>>* sources, std::string* error) {
  std::string kind, address;
  if (!ParseSourceSpec(spec, &kind, &address, error)) return false;
  if (kind == "take") {
    Take take;
    if (!ReadTake(address, ReadTakeOptions{}, &take, error)) return false;
    for (size_t c = 0; c < take.cameras.size(); ++c) {
      auto source = TakeSource::Open(take, static_cast<int>(c), TakeSourceOptions{true}, error);
      if (!source) return false;
      sources->push_back(std::move(source));
    }
    return true;
  }
  if (kind == "aravis") {
#ifdef MVCAP_WITH_ARAVIS
    AravisSourceOptions options;
    options.device = address;
    if (!settings.pixel_format.empty()) options.pixel_format = settings.pixel_format;
    options.width = settings.width;
    options.height = settings.height;
    options.frame_rate = settings.frame_rate;
    options.exposure_us = settings.exposure_us;
    options.gain = settings.gain;
    options.trigger = settings.trigger;
    options.trigger_line = settings.trigger_line;
    options.packet_resend = settings.packet_resend;
    options.packet_size = settings.packet_size;
    options.clock = settings.clock;
    options.packet_socket = settings.packet_socket;
    auto source = AravisSource::Open(options, error);
    if (!source) return false;
    sources->push_back(std::move(source));
    return true;
#else
    if (error) *error = "camera '" + spec + "': built without Aravis (MVCAP_WITH_ARAVIS=OFF)";
    return false;
#endif
  }
#ifdef MVCAP_WITH_V4L2
  V4l2SourceOptions options;
  options.device = address;
  if (!settings.pixel_format.empty()) options.fourcc = settings.pixel_format;
  if (settings.width > 0) options.width = settings.width;
  if (settings.height > 0) options.height = settings.height;
  if (settings.frame_rate > 0) options.frame_rate = settings.frame_rate;
  options.exposure_us = settings.exposure_us;
  if (settings.trigger != TriggerMode::kFree) {
    if (error) *error = "camera '" + spec + "': V4L2 cameras are free-running only";
    return false;
  }
  auto source = V4l2Source::Open(options, error);
  if (!source) return false;
  sources->push_back(std::move(source));
  return true;
#else
  if (error) *error = "camera '" + spec + "': built without V4L2 (MVCAP_WITH_V4L2=OFF)";
  return false;
#endif
}

std::vector<CameraInfo> ListCameras(bool with_modes) {
  std::vector<CameraInfo> all;
#ifdef MVCAP_WITH_V4L2
  for (CameraInfo& info : ListV4l2Cameras(with_modes)) all.push_back(std::move(info));
#endif
#ifdef MVCAP_WITH_ARAVIS
  for (CameraInfo& info : ListAravisCameras(with_modes)) all.push_back(std::move(info));
#endif
  return all;
}

}  // namespace mvcap
