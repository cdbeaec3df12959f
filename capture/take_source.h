#pragma once
/// One camera of a recorded take, replayed as a FrameSource.

#include <memory>
#include <string>

#include "capture/frame_source.h"
#include "capture/take.h"

namespace mvcap {

struct TakeSourceOptions {
  /// Deliver frames at their recorded pace (timestamp differences); false returns them as fast
  /// as they decode.
  bool pace = false;
  void Check() const {}
};

class TakeSource : public FrameSource {
 public:
  /// Opens camera `camera` (index into take.cameras; out of range throws) of a take read by
  /// ReadTake. Returns nullptr with one line naming the video on failure.
  static std::unique_ptr<TakeSource> Open(const Take& take, int camera,
                                          const TakeSourceOptions& options, std::string* error);
  ~TakeSource() override;

  bool Start(std::string* error) override;
  /// Frame i of the take: its recorded timestamp, frame_id = trigger_index = i. Mono and Bayer
  /// takes come back CV_8UC1, others BGR. kEnded after the last frame; kFailed on a decode error.
  GrabStatus Grab(int timeout_ms, Frame* frame, std::string* error) override;
  void Stop() override;
  SourceStats stats() const override;

 private:
  TakeSource();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mvcap
