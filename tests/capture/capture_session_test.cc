// RunCapture without cameras: replaying recorded takes (TakeSource) through the capture loop into
// a new take reproduces it frame-exactly, and a source that fails mid-take is named and counted.

#include "capture/capture_session.h"

#include <gtest/gtest.h>

#include "capture/recorder.h"
#include "capture/take.h"
#include "capture/take_source.h"
#include "tests/capture/capture_test_util.h"

namespace mvcap {
namespace {

using testing::SyntheticFrame;
using testing::TempDir;

constexpr int kWidth = 64;
constexpr int kHeight = 48;

// Records `frames` synthetic frames per camera; camera c skips the indices in `gaps[c]` (they are
// counted as dropped by the "source").
void MakeTake(const std::string& dir, int cameras, int frames) {
  std::vector<RecorderCamera> list;
  for (int c = 0; c < cameras; ++c)
    list.push_back({"cam0" + std::to_string(c), kWidth, kHeight, 25.0, "mono8"});
  RecorderOptions options;
  options.policy = QueueFullPolicy::kBlock;
  options.block_timeout_ms = 60000;
  std::string error;
  auto recorder = Recorder::Open(dir, list, options, &error);
  ASSERT_TRUE(recorder) << error;
  for (int i = 0; i < frames; ++i)
    for (int c = 0; c < cameras; ++c)
      recorder->Push(c, SyntheticFrame(c, i, kWidth, kHeight, false));
  ASSERT_TRUE(recorder->Close(&error)) << error;
}

// A source that delivers `fail_after` frames of a take and then reports the camera gone.
class FailingSource : public ForwardingSource {
 public:
  FailingSource(std::unique_ptr<FrameSource> inner, int fail_after)
      : ForwardingSource(std::move(inner)), fail_after_(fail_after) {}
  GrabStatus Grab(int timeout_ms, Frame* frame, std::string* error) override {
    if (delivered_ >= fail_after_) {
      *error = name() + ": unplugged";
      return GrabStatus::kFailed;
    }
    const GrabStatus s = ForwardingSource::Grab(timeout_ms, frame, error);
    if (s == GrabStatus::kOk) ++delivered_;
    return s;
  }

 private:
  int fail_after_;
  int delivered_ = 0;
};

}  // namespace

TEST(RunCapture, ReplayedTakeIsRecordedFrameExact) {
  TempDir original("cs_orig"), copy("cs_copy");
  MakeTake(original.path(), 2, 40);
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake(original.path(), ReadTakeOptions{}, &take, &error)) << error;
  std::vector<std::unique_ptr<FrameSource>> sources;
  std::vector<FrameSource*> raw;
  std::vector<RecorderCamera> cameras;
  // Paced at the recorded 25 frames/s, as cameras deliver: unpaced, one replay thread can run
  // more than SynchronizerOptions::max_latency_ns (1 s) ahead of the other on a loaded machine,
  // and the synchronizer then rightly emits incomplete framesets.
  TakeSourceOptions paced;
  paced.pace = true;
  for (int c = 0; c < 2; ++c) {
    sources.push_back(TakeSource::Open(take, c, paced, &error));
    ASSERT_TRUE(sources.back()) << error;
    raw.push_back(sources.back().get());
    cameras.push_back({take.cameras[c].name, kWidth, kHeight, 25.0, "mono8"});
  }
  RecorderOptions recorder_options;
  recorder_options.policy = QueueFullPolicy::kBlock;
  recorder_options.block_timeout_ms = 60000;
  recorder_options.clock = take.clock;
  auto recorder = Recorder::Open(copy.path(), cameras, recorder_options, &error);
  ASSERT_TRUE(recorder) << error;
  CaptureOptions options;
  options.frames = 40;
  int status_calls = 0;
  options.status_interval_ms = 10;
  const CaptureSummary summary = RunCapture(
      raw, recorder.get(), options,
      [&](const std::vector<CaptureCameraStatus>&) { ++status_calls; }, nullptr);
  EXPECT_TRUE(summary.ok) << summary.BriefReport();
  EXPECT_EQ(summary.sync.complete_framesets, 40);
  Take replay;
  ASSERT_TRUE(ReadTake(copy.path(), ReadTakeOptions{}, &replay, &error)) << error;
  for (int c = 0; c < 2; ++c) {
    EXPECT_EQ(replay.cameras[c].frames, 40);
    EXPECT_EQ(replay.cameras[c].dropped, 0);
    EXPECT_EQ(replay.cameras[c].timestamps_ns, take.cameras[c].timestamps_ns);
    auto a = TakeSource::Open(take, c, TakeSourceOptions{}, &error);
    auto b = TakeSource::Open(replay, c, TakeSourceOptions{}, &error);
    ASSERT_TRUE(a && b) << error;
    ASSERT_TRUE(a->Start(&error) && b->Start(&error)) << error;
    Frame fa, fb;
    while (a->Grab(100, &fa, &error) == GrabStatus::kOk) {
      ASSERT_EQ(b->Grab(100, &fb, &error), GrabStatus::kOk) << error;
      EXPECT_EQ(cv::norm(fa.image, fb.image, cv::NORM_INF), 0);
    }
  }
}

TEST(RunCapture, FailedCameraIsNamedAndOthersRecordToTheEnd) {
  TempDir original("cs_fail_in"), out("cs_fail_out");
  MakeTake(original.path(), 2, 30);
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake(original.path(), ReadTakeOptions{}, &take, &error)) << error;
  std::vector<std::unique_ptr<FrameSource>> sources;
  sources.push_back(TakeSource::Open(take, 0, TakeSourceOptions{}, &error));
  sources.push_back(
      std::make_unique<FailingSource>(TakeSource::Open(take, 1, TakeSourceOptions{}, &error), 12));
  std::vector<FrameSource*> raw = {sources[0].get(), sources[1].get()};
  std::vector<RecorderCamera> cameras = {{"cam00", kWidth, kHeight, 25.0, "mono8"},
                                         {"cam01", kWidth, kHeight, 25.0, "mono8"}};
  RecorderOptions recorder_options;
  recorder_options.policy = QueueFullPolicy::kBlock;
  recorder_options.block_timeout_ms = 60000;
  auto recorder = Recorder::Open(out.path(), cameras, recorder_options, &error);
  ASSERT_TRUE(recorder) << error;
  CaptureOptions options;
  options.frames = 30;
  const CaptureSummary summary = RunCapture(raw, recorder.get(), options, {}, nullptr);
  EXPECT_FALSE(summary.ok);
  EXPECT_EQ(summary.termination, CaptureTermination::kCameraLost);
  EXPECT_NE(summary.error.find("cam01: unplugged"), std::string::npos) << summary.error;
  EXPECT_EQ(summary.cameras[0].written, 30);
  EXPECT_EQ(summary.cameras[1].written, 12);
  Take result;
  ASSERT_TRUE(ReadTake(out.path(), ReadTakeOptions{}, &result, &error)) << error;
  EXPECT_EQ(result.frame_count, 30);
  EXPECT_TRUE(result.cameras[1].stopped);
  EXPECT_EQ(result.cameras[1].frames, 12);
}

}  // namespace mvcap
