#pragma once
/// The one interface every camera and recorded take is read through.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include "capture/frame.h"

namespace mvcap {

/// Outcome of FrameSource::Grab(). Only kOk fills the frame.
enum class GrabStatus {
  kOk,       ///< a frame was returned
  kTimeout,  ///< no frame within the timeout; the source may still deliver later
  kEnded,    ///< the source has no more frames (end of a take, acquisition stopped)
  kFailed,   ///< the source stopped working (camera unplugged or dead); `error` says why
};

/// Name of a status ("ok", "timeout", "ended", "failed").
const char* GrabStatusName(GrabStatus status);

/// Counters a source keeps from Start() on.
struct SourceStats {
  int64_t delivered = 0;  ///< frames returned by Grab() as kOk
  /// Frames the camera sent that never reached the caller: frame-id gaps plus incomplete buffers
  /// (missing packets after resends), plus frames the driver overwrote. Counted, never silent.
  int64_t dropped = 0;
  int64_t incomplete = 0;  ///< of `dropped`: buffers that arrived with packets missing
  /// Frames the driver had no free buffer for (the caller did not Grab() fast enough).
  int64_t underruns = 0;
  int64_t resend_requests = 0;  ///< packet resend requests sent (GigE Vision only)
  int64_t resent_packets = 0;   ///< packets recovered by resend requests (GigE Vision only)
  int64_t first_frame_id = -1;  ///< id of the first frame seen, -1 before any
  int64_t last_frame_id = -1;   ///< id of the last frame seen (delivered or counted dropped)
};

/// What a source delivers, fixed when it is opened.
struct SourceFormat {
  std::string name;  ///< short name used in logs and take.json ("cam00", the camera serial, ...)
  int width = 0, height = 0;  ///< image size of the frames Grab() returns, pixels
  double fps = 0;  ///< nominal frames per second (the configured rate; 0 when triggered, no rate)
  std::string pixel_format;  ///< of Frame::image: "mono8", "bgr8", "bayer_rg8", ...
  std::string clock;  ///< of Frame::timestamp_ns: "device", "host-monotonic" or a take's clock
};

/// A camera or a recorded take seen as a stream of frames. Not thread-safe: one thread calls
/// Start/Grab/Stop; SoftwareTrigger() may be called from another thread.
class FrameSource {
 public:
  virtual ~FrameSource() = default;

  /// What the source delivers (SourceFormat), set by the source when it is opened.
  const SourceFormat& format() const { return format_; }
  const std::string& name() const { return format_.name; }
  int width() const { return format_.width; }
  int height() const { return format_.height; }
  double fps() const { return format_.fps; }
  const std::string& pixel_format() const { return format_.pixel_format; }
  const std::string& clock() const { return format_.clock; }

  /// Gets ready to start without sending frames yet (a GigE Vision camera's stream socket and
  /// buffers), so that a run can prepare every camera before any of them streams. Start()
  /// prepares a source not prepared yet; Stop() releases what Prepare() made. Returns false
  /// with one line naming the camera on failure. Sources with nothing to prepare return true.
  virtual bool Prepare(std::string* error) {
    (void)error;
    return true;
  }
  /// Starts acquisition (after Prepare(), which it calls when not done yet). Returns false with
  /// one line naming the camera on failure.
  virtual bool Start(std::string* error) = 0;
  /// Waits up to `timeout_ms` for the next frame. The returned image is a new buffer (never one
  /// an earlier Frame still shares), so frames can be queued without copying. Never throws on
  /// expected failures: a timeout, an unplugged camera or the end of a take come back as a status;
  /// kFailed fills `error`.
  virtual GrabStatus Grab(int timeout_ms, Frame* frame, std::string* error) = 0;
  /// Stops acquisition; safe to call twice or without Start().
  virtual void Stop() = 0;
  /// Fires one software trigger (a source configured for software trigger makes one frame).
  /// Returns false with a message when the source cannot be triggered.
  virtual bool SoftwareTrigger(std::string* error) {
    if (error) *error = name() + ": software trigger not supported";
    return false;
  }
  /// Counters since Start().
  virtual SourceStats stats() const = 0;

 protected:
  /// Called by a source once it knows what it delivers (in its Open), before any caller sees it.
  void set_format(SourceFormat format) { format_ = std::move(format); }

 private:
  SourceFormat format_;
};

/// A source that wraps another and forwards every call to it: the base of sources that change
/// only some of the calls (a looping replay, a camera made to fail in a test). `inner` must not
/// be null.
class ForwardingSource : public FrameSource {
 public:
  explicit ForwardingSource(std::unique_ptr<FrameSource> inner) : inner_(std::move(inner)) {
    set_format(inner_->format());
  }

  bool Prepare(std::string* error) override { return inner_->Prepare(error); }
  bool Start(std::string* error) override { return inner_->Start(error); }
  GrabStatus Grab(int timeout_ms, Frame* frame, std::string* error) override {
    return inner_->Grab(timeout_ms, frame, error);
  }
  void Stop() override { inner_->Stop(); }
  bool SoftwareTrigger(std::string* error) override { return inner_->SoftwareTrigger(error); }
  SourceStats stats() const override { return inner_->stats(); }

 protected:
  FrameSource& inner() { return *inner_; }
  const FrameSource& inner() const { return *inner_; }

 private:
  std::unique_ptr<FrameSource> inner_;
};

}  // namespace mvcap
