#pragma once
/// A GigE Vision or USB3 Vision camera through Aravis 0.8, as a FrameSource.

#include <memory>
#include <string>
#include <vector>

#include "capture/camera_info.h"
#include "capture/frame_source.h"
#include "capture/trigger_mode.h"

namespace mvcap {

struct AravisSourceOptions {
  /// Which camera: its serial number, Aravis device id ("Aravis-Fake-GV01"), or IP address
  /// ("127.0.0.2"). "" opens the first camera found.
  std::string device;
  /// Name in logs and take.json; "" uses the serial number.
  std::string name;
  /// GenICam PixelFormat ("Mono8", "RGB8", "BayerRG8", ...); "" keeps the camera's.
  /// Mono8 and Bayer*8 frames are CV_8UC1, RGB8/BGR8 are converted to BGR CV_8UC3.
  std::string pixel_format = "Mono8";
  int width = 0;           ///< pixels, 0 keeps the camera's
  int height = 0;          ///< pixels, 0 keeps the camera's
  double frame_rate = 0;   ///< frames per second, 0 keeps the camera's (free-running only)
  double exposure_us = 0;  ///< exposure time, microseconds; 0 keeps the camera's
  double gain = -1;        ///< gain in the camera's unit (usually dB); < 0 keeps the camera's
  TriggerMode trigger = TriggerMode::kFree;
  /// Hardware trigger input (GenICam TriggerSource), e.g. "Line0", "Line1".
  std::string trigger_line = "Line0";
  /// GenICam TriggerActivation for hardware trigger: "RisingEdge", "FallingEdge", ...
  std::string trigger_activation = "RisingEdge";
  /// GigE Vision: ask the camera to resend lost packets.
  bool packet_resend = true;
  /// GigE Vision: time to wait for a missing packet before asking for a resend, microseconds.
  int packet_timeout_us = 20000;
  /// GigE Vision: time an incomplete frame is kept waiting for resent packets, microseconds.
  int frame_retention_us = 200000;
  /// GigE Vision stream packet size, bytes; 0 keeps the camera's (1400 on the fake camera).
  int packet_size = 0;
  /// Buffers queued to the stream (2 s at 25 fps); frames arriving while all are full are
  /// dropped (counted as underruns and frame-id gaps).
  int num_buffers = 50;
  /// GigE Vision: receive the stream through Aravis's packet socket (AF_PACKET ring; Aravis's
  /// choice when running as root) rather than a UDP socket. Measured with fake cameras under a
  /// load average of 16-37 (capture/README.md, "Capture under load"): with the packet socket, 8
  /// cameras took 3.4-6.2 s to start and in 7 of 9 takes one or two of them ignored every packet
  /// until the stall timeout (no frame at all); with UDP sockets 0 of 32 cameras failed and the 8
  /// started in 24-252 ms, but a single RGB8 camera lost frames (its 786 KB frames overflow the
  /// default socket buffer) and a software-triggered one missed its first trigger in 2 of 5 runs.
  /// Neither is right for every rig, so this stays Aravis's default (true); false for many
  /// free-running cameras on a loaded host. The cause: Aravis attaches a packet-socket stream's
  /// filter only after its ring is up, and a packet of a camera already streaming that lands in
  /// between makes the stream discard its own first frames (up to 99) as late; so every stream
  /// is prepared (Prepare) before any camera starts (capture/README.md, "The cause").
  bool packet_socket = true;
  /// Timestamps: "device" (the camera's clock, Aravis buffer timestamp) or "host-monotonic"
  /// (CLOCK_MONOTONIC when Grab() returns the frame).
  std::string clock = "device";
  /// A free-running camera that delivers nothing for this long is reported as failed, ms;
  /// 0 disables (triggered cameras never time out this way).
  int stall_timeout_ms = 5000;

  /// Throws std::invalid_argument naming the field when an option is out of range.
  void Check() const;
};

class AravisSource : public FrameSource {
 public:
  /// Finds and configures the camera (pixel format, size, rate, exposure, gain, trigger, stream
  /// and resend settings). Returns nullptr with one line naming the camera on failure.
  static std::unique_ptr<AravisSource> Open(const AravisSourceOptions& options, std::string* error);
  ~AravisSource() override;

  /// Creates the stream (receive socket and thread, num_buffers buffers) without starting
  /// acquisition; returns true at once when already prepared. Creating every camera's stream
  /// before any camera streams was measured to keep the cameras' first frames (capture/README.md,
  /// "Inside Aravis 0.8.26").
  bool Prepare(std::string* error) override;
  bool Start(std::string* error) override;
  /// Pops the next buffer. Incomplete buffers and frame-id gaps are counted in stats().dropped
  /// and skipped (Grab keeps waiting until `timeout_ms`). kFailed when the device lost control
  /// (heartbeat failed: unplugged or dead) or stalled for stall_timeout_ms.
  GrabStatus Grab(int timeout_ms, Frame* frame, std::string* error) override;
  void Stop() override;
  /// Executes TriggerSoftware on the camera (needs trigger = kSoftware).
  bool SoftwareTrigger(std::string* error) override;
  SourceStats stats() const override;

  /// Serial number and Aravis device id of the opened camera.
  std::string serial() const;
  std::string device_id() const;
  /// Reads a GenICam feature as a string (enumerations, strings, integers, floats).
  bool GetFeature(const std::string& feature, std::string* value, std::string* error) const;

 private:
  AravisSource();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Lists the Aravis cameras reachable now (GigE Vision discovery on every interface, USB3
/// Vision). `with_modes` opens each camera to read its pixel formats, size and frame rate.
std::vector<CameraInfo> ListAravisCameras(bool with_modes);

}  // namespace mvcap
