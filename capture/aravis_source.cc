#include "capture/aravis_source.h"

#include <arv.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "capture/frame_id_tracker.h"

namespace mvcap {
namespace {

std::string TakeMessage(GError** error) {
  if (error == nullptr || *error == nullptr) return "unknown error";
  std::string message = (*error)->message;
  g_clear_error(error);
  return message;
}

// Our pixel format name and OpenCV type for a GenICam one; false if unsupported.
bool MapPixelFormat(ArvPixelFormat format, std::string* name, int* cv_type) {
  switch (format) {
    case ARV_PIXEL_FORMAT_MONO_8:
      *name = "mono8";
      *cv_type = CV_8UC1;
      return true;
    case ARV_PIXEL_FORMAT_BAYER_RG_8:
      *name = "bayer_rg8";
      *cv_type = CV_8UC1;
      return true;
    case ARV_PIXEL_FORMAT_BAYER_BG_8:
      *name = "bayer_bg8";
      *cv_type = CV_8UC1;
      return true;
    case ARV_PIXEL_FORMAT_BAYER_GR_8:
      *name = "bayer_gr8";
      *cv_type = CV_8UC1;
      return true;
    case ARV_PIXEL_FORMAT_BAYER_GB_8:
      *name = "bayer_gb8";
      *cv_type = CV_8UC1;
      return true;
    case ARV_PIXEL_FORMAT_RGB_8_PACKED:
      *name = "bgr8";
      *cv_type = CV_8UC3;
      return true;
    case ARV_PIXEL_FORMAT_BGR_8_PACKED:
      *name = "bgr8";
      *cv_type = CV_8UC3;
      return true;
    default:
      return false;
  }
}

// Resolves a serial number, device id or address to what arv_camera_new accepts.
std::string ResolveDevice(const std::string& wanted) {
  if (wanted.empty()) return wanted;
  arv_update_device_list();
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i) {
    const char* id = arv_get_device_id(i);
    const char* serial = arv_get_device_serial_nbr(i);
    const char* address = arv_get_device_address(i);
    if ((serial && wanted == serial) || (id && wanted == id) || (address && wanted == address)) {
      return id ? id : wanted;
    }
  }
  return wanted;  // arv_camera_new also accepts an address that discovery did not list
}

uint64_t StreamInfo(ArvStream* stream, const char* name) {
  const unsigned n = arv_stream_get_n_infos(stream);
  for (unsigned i = 0; i < n; ++i) {
    const char* info = arv_stream_get_info_name(stream, i);
    if (info && std::strcmp(info, name) == 0) return arv_stream_get_info_uint64(stream, i);
  }
  return 0;
}

}  // namespace

void AravisSourceOptions::Check() const {
  if (width < 0 || height < 0) throw std::invalid_argument("AravisSourceOptions: width/height < 0");
  if (frame_rate < 0) throw std::invalid_argument("AravisSourceOptions: frame_rate < 0");
  if (exposure_us < 0) throw std::invalid_argument("AravisSourceOptions: exposure_us < 0");
  if (packet_timeout_us <= 0 || frame_retention_us <= 0)
    throw std::invalid_argument("AravisSourceOptions: packet_timeout_us/frame_retention_us <= 0");
  if (packet_size < 0) throw std::invalid_argument("AravisSourceOptions: packet_size < 0");
  if (num_buffers < 2) throw std::invalid_argument("AravisSourceOptions: num_buffers < 2");
  if (clock != "device" && clock != "host-monotonic")
    throw std::invalid_argument("AravisSourceOptions: clock must be device or host-monotonic");
  if (stall_timeout_ms < 0)
    throw std::invalid_argument("AravisSourceOptions: stall_timeout_ms < 0");
  if (trigger == TriggerMode::kHardware && trigger_line.empty())
    throw std::invalid_argument("AravisSourceOptions: hardware trigger needs trigger_line");
}

struct AravisSource::Impl {
  AravisSourceOptions options;
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  gulong control_lost_handler = 0;
  std::atomic<bool> control_lost{false};
  std::string name, serial, device_id, pixel_format;
  int width = 0, height = 0, cv_type = CV_8UC1;
  double fps = 0;
  size_t payload = 0;
  bool started = false;
  bool dead = false;
  bool first_grab = true;  // lost or stalled: no stop command is sent (it would only time out)
  bool is_gv = false;
  FrameIdTracker ids{65536, 1};
  mutable std::mutex stats_mutex;
  SourceStats stats;
  int64_t last_frame_host_ns = 0;
  uint64_t resent_at_start = 0;
  int64_t final_resend_requests = 0, final_resent_packets = 0,
          final_underruns = 0;  // kept from the last stream

  ~Impl() {
    StopAcquisition();
    if (camera) {
      ArvDevice* device = arv_camera_get_device(camera);
      if (device && control_lost_handler) g_signal_handler_disconnect(device, control_lost_handler);
      g_object_unref(camera);
    }
  }
  void StopAcquisition() {
    if (started) {
      started = false;
      GError* error = nullptr;
      if (!dead) arv_camera_stop_acquisition(camera, &error);
      if (error) {
        spdlog::debug("{}: stop acquisition: {}", name, error->message);
        g_clear_error(&error);
      }
    }
    if (stream) {
      final_underruns = static_cast<int64_t>(StreamInfo(stream, "n_underruns"));
      final_resend_requests = static_cast<int64_t>(StreamInfo(stream, "n_resend_requests"));
      final_resent_packets = static_cast<int64_t>(StreamInfo(stream, "n_resent_packets"));
      arv_stream_set_emit_signals(stream, FALSE);
      g_object_unref(stream);
      stream = nullptr;
    }
  }
};

AravisSource::AravisSource() : impl_(std::make_unique<Impl>()) {}
AravisSource::~AravisSource() = default;

static void OnControlLost(ArvDevice*, gpointer user_data) {
  static_cast<std::atomic<bool>*>(user_data)->store(true);
}

std::unique_ptr<AravisSource> AravisSource::Open(const AravisSourceOptions& options,
                                                 std::string* error) {
  options.Check();
  std::unique_ptr<AravisSource> source(new AravisSource());
  Impl& d = *source->impl_;
  d.options = options;
  const std::string label =
      options.device.empty() ? std::string("first Aravis camera") : "aravis:" + options.device;
  auto fail = [&](const std::string& what, GError** gerror) -> std::unique_ptr<AravisSource> {
    if (error) *error = label + ": " + what + (gerror ? ": " + TakeMessage(gerror) : "");
    return nullptr;
  };
  GError* gerror = nullptr;
  const std::string resolved = ResolveDevice(options.device);
  d.camera = arv_camera_new(resolved.empty() ? nullptr : resolved.c_str(), &gerror);
  if (!d.camera) return fail("cannot open camera", &gerror);
  d.is_gv = arv_camera_is_gv_device(d.camera);
  // Copied at once: Aravis's string features share a buffer that the next read may reallocate
  // (AddressSanitizer: the serial was freed by the device-id read).
  const char* serial = arv_camera_get_device_serial_number(d.camera, nullptr);
  d.serial = serial ? serial : "";
  const char* id = arv_camera_get_device_id(d.camera, nullptr);
  d.device_id = id ? id : resolved;
  d.name = !options.name.empty() ? options.name : (!d.serial.empty() ? d.serial : d.device_id);

  if (!options.pixel_format.empty()) {
    arv_camera_set_pixel_format_from_string(d.camera, options.pixel_format.c_str(), &gerror);
    if (gerror) return fail("PixelFormat " + options.pixel_format, &gerror);
  }
  if (options.width > 0 || options.height > 0) {
    gint x, y, w, h;
    arv_camera_get_region(d.camera, &x, &y, &w, &h, &gerror);
    if (gerror) return fail("get region", &gerror);
    arv_camera_set_region(d.camera, 0, 0, options.width > 0 ? options.width : w,
                          options.height > 0 ? options.height : h, &gerror);
    if (gerror) return fail("set region", &gerror);
  }
  if (options.exposure_us > 0) {
    arv_camera_set_exposure_time(d.camera, options.exposure_us, &gerror);
    if (gerror) return fail("ExposureTime", &gerror);
  }
  if (options.gain >= 0) {
    arv_camera_set_gain(d.camera, options.gain, &gerror);
    if (gerror) return fail("Gain", &gerror);
  }
  // Frame rate first: on some cameras arv_camera_set_frame_rate switches the trigger off.
  if (options.frame_rate > 0) {
    arv_camera_set_frame_rate(d.camera, options.frame_rate, &gerror);
    if (gerror) return fail("AcquisitionFrameRate", &gerror);
  }
  switch (options.trigger) {
    case TriggerMode::kFree:
      arv_camera_clear_triggers(d.camera, &gerror);
      if (gerror) {  // cameras without triggers: nothing to clear
        spdlog::debug("{}: clear triggers: {}", d.name, TakeMessage(&gerror));
      }
      break;
    case TriggerMode::kSoftware:
      arv_camera_set_trigger(d.camera, "Software", &gerror);
      if (gerror) return fail("software trigger", &gerror);
      break;
    case TriggerMode::kHardware:
      arv_camera_set_trigger(d.camera, options.trigger_line.c_str(), &gerror);
      if (gerror) return fail("TriggerSource " + options.trigger_line, &gerror);
      arv_camera_set_string(d.camera, "TriggerActivation", options.trigger_activation.c_str(),
                            &gerror);
      if (gerror) return fail("TriggerActivation " + options.trigger_activation, &gerror);
      break;
  }
  arv_camera_set_acquisition_mode(d.camera, ARV_ACQUISITION_MODE_CONTINUOUS, &gerror);
  if (gerror) return fail("AcquisitionMode", &gerror);
  if (d.is_gv && options.packet_size > 0) {
    arv_camera_gv_set_packet_size(d.camera, options.packet_size, &gerror);
    if (gerror) return fail("GevSCPSPacketSize " + std::to_string(options.packet_size), &gerror);
  }

  const ArvPixelFormat format = arv_camera_get_pixel_format(d.camera, &gerror);
  if (gerror) return fail("PixelFormat", &gerror);
  if (!MapPixelFormat(format, &d.pixel_format, &d.cv_type))
    return fail(std::string("unsupported pixel format ") +
                    (arv_camera_get_pixel_format_as_string(d.camera, nullptr) ?: "?"),
                nullptr);
  gint x, y, w, h;
  arv_camera_get_region(d.camera, &x, &y, &w, &h, &gerror);
  if (gerror) return fail("region", &gerror);
  d.width = w;
  d.height = h;
  d.fps = options.trigger == TriggerMode::kFree ? arv_camera_get_frame_rate(d.camera, &gerror)
                                                : options.frame_rate;
  if (gerror) {
    d.fps = options.frame_rate;
    g_clear_error(&gerror);
  }
  d.payload = arv_camera_get_payload(d.camera, &gerror);
  if (gerror) return fail("PayloadSize", &gerror);

  ArvDevice* device = arv_camera_get_device(d.camera);
  d.control_lost_handler =
      g_signal_connect(device, "control-lost", G_CALLBACK(OnControlLost), &d.control_lost);
  spdlog::debug("{}: opened {} ({}x{} {} {:.2f} fps, trigger {})", d.name, d.device_id, d.width,
                d.height, d.pixel_format, d.fps, TriggerModeName(options.trigger));
  source->set_format({d.name, d.width, d.height, d.fps, d.pixel_format, options.clock});
  return source;
}

std::string AravisSource::serial() const { return impl_->serial; }
std::string AravisSource::device_id() const { return impl_->device_id; }

bool AravisSource::Prepare(std::string* error) {
  Impl& d = *impl_;
  if (d.stream) return true;
  GError* gerror = nullptr;
  if (d.is_gv)
    arv_camera_gv_set_stream_options(d.camera, d.options.packet_socket
                                                   ? ARV_GV_STREAM_OPTION_NONE
                                                   : ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
  d.stream = arv_camera_create_stream(d.camera, nullptr, nullptr, &gerror);
  if (!d.stream) {
    if (error) *error = d.name + ": cannot create stream: " + TakeMessage(&gerror);
    return false;
  }
  if (ARV_IS_GV_STREAM(d.stream)) {
    g_object_set(d.stream, "packet-resend",
                 d.options.packet_resend ? ARV_GV_STREAM_PACKET_RESEND_ALWAYS
                                         : ARV_GV_STREAM_PACKET_RESEND_NEVER,
                 "packet-timeout", static_cast<guint>(d.options.packet_timeout_us),
                 "frame-retention", static_cast<guint>(d.options.frame_retention_us), nullptr);
  }
  for (int i = 0; i < d.options.num_buffers; ++i)
    arv_stream_push_buffer(d.stream, arv_buffer_new(d.payload, nullptr));
  return true;
}

bool AravisSource::Start(std::string* error) {
  Impl& d = *impl_;
  if (d.started) return true;
  if (!Prepare(error)) return false;
  GError* gerror = nullptr;
  {
    std::lock_guard<std::mutex> lock(d.stats_mutex);
    d.stats = SourceStats();
    d.ids = FrameIdTracker(65536, 1);
  }
  d.resent_at_start = 0;
  d.final_resend_requests = d.final_resent_packets = d.final_underruns = 0;
  arv_camera_start_acquisition(d.camera, &gerror);
  if (gerror) {
    if (error) *error = d.name + ": cannot start acquisition: " + TakeMessage(&gerror);
    g_object_unref(d.stream);
    d.stream = nullptr;
    return false;
  }
  d.started = true;
  d.first_grab = true;
  d.last_frame_host_ns = MonotonicNowNs();
  return true;
}

GrabStatus AravisSource::Grab(int timeout_ms, Frame* frame, std::string* error) {
  Impl& d = *impl_;
  if (!d.started) return GrabStatus::kEnded;
  const int64_t deadline_ns = MonotonicNowNs() + int64_t{timeout_ms} * 1000000;
  // The stall clock starts at the first Grab(): the caller may start several cameras first.
  if (d.first_grab) {
    d.first_grab = false;
    d.last_frame_host_ns = MonotonicNowNs();
  }
  while (true) {
    // Wait in slices of at most 100 ms so a lost camera is noticed while waiting.
    const int64_t left_ns = deadline_ns - MonotonicNowNs();
    const guint64 wait_us = static_cast<guint64>(std::clamp<int64_t>(left_ns / 1000, 1, 100000));
    ArvBuffer* buffer = arv_stream_timeout_pop_buffer(d.stream, wait_us);
    if (!buffer) {
      if (d.control_lost.load()) {
        d.dead = true;
        if (error) *error = d.name + ": camera stopped responding (control lost)";
        return GrabStatus::kFailed;
      }
      const int64_t now_ns = MonotonicNowNs();
      if (d.options.stall_timeout_ms > 0 && d.options.trigger == TriggerMode::kFree &&
          now_ns - d.last_frame_host_ns > int64_t{d.options.stall_timeout_ms} * 1000000) {
        d.dead = true;
        if (error)
          *error = d.name + ": no frame for " + std::to_string(d.options.stall_timeout_ms) +
                   " ms (camera stopped?)";
        return GrabStatus::kFailed;
      }
      if (now_ns >= deadline_ns) return GrabStatus::kTimeout;
      continue;
    }
    const ArvBufferStatus status = arv_buffer_get_status(buffer);
    const int64_t id = static_cast<int64_t>(arv_buffer_get_frame_id(buffer));
    d.last_frame_host_ns = MonotonicNowNs();
    int64_t skipped;
    {
      std::lock_guard<std::mutex> lock(d.stats_mutex);
      skipped = d.ids.Observe(id);
      if (skipped > 0) d.stats.dropped += skipped;
      if (skipped >= 0) {
        d.stats.first_frame_id = d.ids.first_raw_id();
        d.stats.last_frame_id = d.ids.last_raw_id();
      }
      if (status != ARV_BUFFER_STATUS_SUCCESS && skipped >= 0) {
        d.stats.dropped += 1;
        d.stats.incomplete += 1;
      }
    }
    if (skipped > 0) spdlog::debug("{}: {} frame(s) missing before id {}", d.name, skipped, id);
    if (status != ARV_BUFFER_STATUS_SUCCESS || skipped < 0) {
      spdlog::debug("{}: frame {} {} (dropped)", d.name, id,
                    skipped < 0 ? "duplicate id" : "incomplete");
      arv_stream_push_buffer(d.stream, buffer);
      continue;
    }
    size_t size = 0;
    const void* data = arv_buffer_get_data(buffer, &size);
    const int w = arv_buffer_get_image_width(buffer);
    const int h = arv_buffer_get_image_height(buffer);
    const int channels = CV_MAT_CN(d.cv_type);
    if (w != d.width || h != d.height || size < size_t(w) * h * channels) {
      arv_stream_push_buffer(d.stream, buffer);
      std::lock_guard<std::mutex> lock(d.stats_mutex);
      d.stats.dropped += 1;
      continue;
    }
    cv::Mat view(h, w, d.cv_type, const_cast<void*>(data));
    frame->image.release();  // never write into a buffer an earlier Frame may still share
    if (arv_buffer_get_image_pixel_format(buffer) == ARV_PIXEL_FORMAT_RGB_8_PACKED) {
      cv::cvtColor(view, frame->image, cv::COLOR_RGB2BGR);
    } else {
      frame->image = view.clone();
    }
    frame->host_timestamp_ns = MonotonicNowNs();
    frame->timestamp_ns = d.options.clock == "device"
                              ? static_cast<int64_t>(arv_buffer_get_timestamp(buffer))
                              : frame->host_timestamp_ns;
    frame->pixel_format = d.pixel_format;
    arv_stream_push_buffer(d.stream, buffer);
    std::lock_guard<std::mutex> lock(d.stats_mutex);
    frame->frame_id = id;
    frame->trigger_index = d.ids.last_sequence();
    d.stats.delivered += 1;
    return GrabStatus::kOk;
  }
}

void AravisSource::Stop() { impl_->StopAcquisition(); }

bool AravisSource::SoftwareTrigger(std::string* error) {
  GError* gerror = nullptr;
  arv_camera_software_trigger(impl_->camera, &gerror);
  if (gerror) {
    if (error) *error = impl_->name + ": software trigger: " + TakeMessage(&gerror);
    return false;
  }
  return true;
}

SourceStats AravisSource::stats() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  SourceStats s = impl_->stats;
  s.underruns = impl_->final_underruns;
  s.resend_requests = impl_->final_resend_requests;
  s.resent_packets = impl_->final_resent_packets;
  if (impl_->stream) {
    s.underruns = static_cast<int64_t>(StreamInfo(impl_->stream, "n_underruns"));
    s.resend_requests = static_cast<int64_t>(StreamInfo(impl_->stream, "n_resend_requests"));
    s.resent_packets = static_cast<int64_t>(StreamInfo(impl_->stream, "n_resent_packets"));
  }
  return s;
}

bool AravisSource::GetFeature(const std::string& feature, std::string* value,
                              std::string* error) const {
  ArvDevice* device = arv_camera_get_device(impl_->camera);
  ArvGcNode* node = arv_device_get_feature(device, feature.c_str());
  if (!node || !ARV_IS_GC_FEATURE_NODE(node)) {
    if (error) *error = impl_->name + ": no feature " + feature;
    return false;
  }
  GError* gerror = nullptr;
  const char* text = arv_gc_feature_node_get_value_as_string(ARV_GC_FEATURE_NODE(node), &gerror);
  if (gerror || !text) {
    if (error) *error = impl_->name + ": " + feature + ": " + TakeMessage(&gerror);
    return false;
  }
  *value = text;
  return true;
}

std::vector<CameraInfo> ListAravisCameras(bool with_modes) {
  std::vector<CameraInfo> cameras;
  arv_update_device_list();
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i) {
    CameraInfo info;
    info.kind = "aravis";
    const char* address = arv_get_device_address(i);
    const char* serial = arv_get_device_serial_nbr(i);
    const char* id = arv_get_device_id(i);
    info.serial = serial ? serial : "";
    info.id = address && *address ? address : (serial ? serial : (id ? id : ""));
    info.model =
        std::string(arv_get_device_vendor(i) ?: "") + " " + (arv_get_device_model(i) ?: "");
    info.protocol = arv_get_device_protocol(i) ?: "";
    if (with_modes && id) {
      GError* gerror = nullptr;
      ArvCamera* camera = arv_camera_new(id, &gerror);
      if (!camera) {
        info.modes.push_back(std::string("cannot open: ") + TakeMessage(&gerror));
      } else {
        gint wmin = 0, wmax = 0, hmin = 0, hmax = 0;
        arv_camera_get_width_bounds(camera, &wmin, &wmax, nullptr);
        arv_camera_get_height_bounds(camera, &hmin, &hmax, nullptr);
        gint x, y, w, h;
        arv_camera_get_region(camera, &x, &y, &w, &h, nullptr);
        double fmin = 0, fmax = 0;
        arv_camera_get_frame_rate_bounds(camera, &fmin, &fmax, nullptr);
        const double fps = arv_camera_get_frame_rate(camera, nullptr);
        guint n_formats = 0;
        const char** formats =
            arv_camera_dup_available_pixel_formats_as_strings(camera, &n_formats, nullptr);
        std::string format_list;
        for (guint k = 0; k < n_formats; ++k)
          format_list += (k ? "," : "") + std::string(formats[k]);
        g_free(formats);
        char line[512];
        std::snprintf(line, sizeof(line), "%s %dx%d (max %dx%d) @ %.2f fps (%.2f-%.2f)",
                      format_list.c_str(), w, h, wmax, hmax, fps, fmin, fmax);
        info.modes.push_back(line);
        guint n_sources = 0;
        const char** sources =
            arv_camera_dup_available_trigger_sources(camera, &n_sources, nullptr);
        std::string source_list;
        for (guint k = 0; k < n_sources; ++k)
          source_list += (k ? "," : "") + std::string(sources[k]);
        g_free(sources);
        if (!source_list.empty()) info.modes.push_back("trigger sources: " + source_list);
        g_object_unref(camera);
      }
    }
    cameras.push_back(std::move(info));
  }
  return cameras;
}

}  // namespace mvcap
