#include "capture/recorder.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <thread>

#include "capture/take.h"
#include "capture/take_reader.h"
#include "capture/take_repair.h"
#include "capture/take_source.h"
#include "tests/capture/capture_test_util.h"

namespace mvcap {
namespace {

using testing::SyntheticFrame;
using testing::SyntheticImage;
using testing::TempDir;

constexpr int kWidth = 64;
constexpr int kHeight = 48;

std::vector<RecorderCamera> Cameras(int n, bool color) {
  std::vector<RecorderCamera> cameras;
  for (int c = 0; c < n; ++c)
    cameras.push_back(
        {"cam0" + std::to_string(c), kWidth, kHeight, 25.0, color ? "bgr8" : "mono8"});
  return cameras;
}

// Reads every frame of a take back and compares with the synthetic frames (exact for lossless).
void ExpectTakeMatches(const std::string& dir, int cameras, int64_t frames, bool color,
                       double max_mean_abs_diff) {
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake(dir, ReadTakeOptions{}, &take, &error)) << error;
  ASSERT_EQ(static_cast<int>(take.cameras.size()), cameras);
  for (int c = 0; c < cameras; ++c) {
    ASSERT_EQ(take.cameras[c].frames, frames);
    ASSERT_EQ(static_cast<int64_t>(take.cameras[c].timestamps_ns.size()), frames);
    auto source = TakeSource::Open(take, c, TakeSourceOptions{}, &error);
    ASSERT_TRUE(source) << error;
    ASSERT_TRUE(source->Start(&error)) << error;
    for (int64_t i = 0; i < frames; ++i) {
      Frame frame;
      ASSERT_EQ(source->Grab(1000, &frame, &error), GrabStatus::kOk) << error;
      const Frame expected = SyntheticFrame(c, i, kWidth, kHeight, color);
      EXPECT_EQ(frame.timestamp_ns, expected.timestamp_ns) << "camera " << c << " frame " << i;
      ASSERT_EQ(frame.image.type(), expected.image.type());
      const double diff = cv::norm(frame.image, expected.image, cv::NORM_L1) / frame.image.total() /
                          frame.image.channels();
      EXPECT_LE(diff, max_mean_abs_diff) << "camera " << c << " frame " << i;
    }
    Frame frame;
    EXPECT_EQ(source->Grab(100, &frame, &error), GrabStatus::kEnded);
  }
}

void RecordSynthetic(const std::string& dir, int cameras, int frames, bool color,
                     const RecorderOptions& options) {
  std::string error;
  auto recorder = Recorder::Open(dir, Cameras(cameras, color), options, &error);
  ASSERT_TRUE(recorder) << error;
  for (int i = 0; i < frames; ++i)
    for (int c = 0; c < cameras; ++c)
      ASSERT_TRUE(recorder->Push(c, SyntheticFrame(c, i, kWidth, kHeight, color)));
  ASSERT_TRUE(recorder->Close(&error)) << error;
}

RecorderOptions Blocking(VideoCodec codec) {
  RecorderOptions options;
  options.codec = codec;
  options.policy = QueueFullPolicy::kBlock;
  options.block_timeout_ms = 60000;  // never drop in these tests
  return options;
}

}  // namespace

TEST(Recorder, Ffv1MonoTakeReadsBackFrameExact) {
  TempDir dir("rec_ffv1");
  RecordSynthetic(dir.path(), 2, 30, false, Blocking(VideoCodec::kFfv1));
  ExpectTakeMatches(dir.path(), 2, 30, false, 0.0);
}

TEST(Recorder, Ffv1ColorTakeReadsBackFrameExact) {
  TempDir dir("rec_ffv1c");
  RecordSynthetic(dir.path(), 2, 20, true, Blocking(VideoCodec::kFfv1));
  ExpectTakeMatches(dir.path(), 2, 20, true, 0.0);
}

// The console's default codec: lossless through the take reader for grey and colour.
TEST(Recorder, FfvhuffTakeReadsBackFrameExact) {
  TempDir dir("rec_ffvhuff");
  RecordSynthetic(dir.path(), 2, 20, false, Blocking(VideoCodec::kFfvhuff));
  ExpectTakeMatches(dir.path(), 2, 20, false, 0.0);
  TempDir dir_color("rec_ffvhuffc");
  RecordSynthetic(dir_color.path(), 2, 20, true, Blocking(VideoCodec::kFfvhuff));
  ExpectTakeMatches(dir_color.path(), 2, 20, true, 0.0);
}

TEST(Recorder, RawTakeReadsBackFrameExact) {
  TempDir dir("rec_raw");
  RecordSynthetic(dir.path(), 1, 20, false, Blocking(VideoCodec::kRaw));
  ExpectTakeMatches(dir.path(), 1, 20, false, 0.0);
  TempDir dir_color("rec_rawc");
  RecordSynthetic(dir_color.path(), 1, 10, true, Blocking(VideoCodec::kRaw));
  ExpectTakeMatches(dir_color.path(), 1, 10, true, 0.0);
}

TEST(Recorder, MjpegTakeReadsBackClose) {
  // Noise is JPEG's worst case; a smooth image would be far closer. The bound catches a
  // shuffled or black frame (mean difference ~85 grey levels for uniform noise).
  const double kMaxMeanAbsDiff = 40;
  TempDir dir("rec_mjpeg");
  RecorderOptions options = Blocking(VideoCodec::kMjpeg);
  options.mjpeg_quality = 95;
  RecordSynthetic(dir.path(), 1, 10, false, options);
  ExpectTakeMatches(dir.path(), 1, 10, false, kMaxMeanAbsDiff);
}

TEST(Recorder, FullQueueDropsAreCountedNotSilent) {
  TempDir dir("rec_drop");
  RecorderOptions options;
  options.queue_capacity = 1;
  options.policy = QueueFullPolicy::kDropNewest;
  std::string error;
  auto recorder = Recorder::Open(dir.path(), Cameras(1, true), options, &error);
  ASSERT_TRUE(recorder) << error;
  const int kPushed = 100;
  int refused = 0;
  for (int i = 0; i < kPushed; ++i)
    if (!recorder->Push(0, SyntheticFrame(0, i, kWidth, kHeight, true))) ++refused;
  recorder->CountDropped(0, 5);  // the source lost five more
  ASSERT_TRUE(recorder->Close(&error)) << error;
  const RecorderCameraStats s = recorder->stats()[0];
  EXPECT_EQ(s.dropped_queue, refused);
  EXPECT_EQ(s.written + s.dropped_queue, kPushed);
  Take take;
  ASSERT_TRUE(ReadTake(dir.path(), ReadTakeOptions{}, &take, &error)) << error;
  EXPECT_EQ(take.cameras[0].frames, s.written);
  EXPECT_EQ(take.cameras[0].dropped, refused + 5);
  EXPECT_EQ(take.frame_count, kPushed + 5);
}

TEST(Recorder, RefusesFolderWithTake) {
  TempDir dir("rec_exists");
  RecordSynthetic(dir.path(), 1, 2, false, Blocking(VideoCodec::kFfv1));
  std::string error;
  EXPECT_FALSE(Recorder::Open(dir.path(), Cameras(1, false), RecorderOptions{}, &error));
  EXPECT_NE(error.find("already holds a take"), std::string::npos) << error;
}

TEST(Recorder, StoppedCameraKeepsTakeConsistent) {
  TempDir dir("rec_stop");
  std::string error;
  auto recorder =
      Recorder::Open(dir.path(), Cameras(2, false), Blocking(VideoCodec::kFfv1), &error);
  ASSERT_TRUE(recorder) << error;
  for (int i = 0; i < 20; ++i) {
    recorder->Push(0, SyntheticFrame(0, i, kWidth, kHeight, false));
    if (i < 8) recorder->Push(1, SyntheticFrame(1, i, kWidth, kHeight, false));
  }
  recorder->MarkStopped(1);
  ASSERT_TRUE(recorder->Close(&error)) << error;
  Take take;
  ASSERT_TRUE(ReadTake(dir.path(), ReadTakeOptions{}, &take, &error)) << error;
  EXPECT_EQ(take.frame_count, 20);
  EXPECT_EQ(take.cameras[1].frames, 8);
  EXPECT_TRUE(take.cameras[1].stopped);
  EXPECT_FALSE(take.cameras[0].stopped);
}

// A child process records synthetic frames forever; the test kills it with SIGKILL mid-take and
// checks that the take reads back (after RepairTake) with every frame up to the cut, exactly.
TEST(Recorder, TakeCutByKill9ReadsBackToLastCompleteFrame) {
  TempDir dir("rec_kill9");
  const int kCameras = 2;
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    RecorderOptions options = Blocking(VideoCodec::kFfv1);
    options.metadata_interval_ms = 100;
    std::string error;
    auto recorder = Recorder::Open(dir.path(), Cameras(kCameras, false), options, &error);
    if (!recorder) _exit(3);
    for (int64_t i = 0;; ++i) {
      for (int c = 0; c < kCameras; ++c)
        recorder->Push(c, SyntheticFrame(c, i, kWidth, kHeight, false));
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  // Wait until take.json says at least 40 frames were written, then kill.
  int64_t listed = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (listed < 40 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::ifstream in(dir / "take.json");
    try {
      const auto j = nlohmann::json::parse(in);  // always parseable: written atomically
      listed = j["cameras"][0]["frames"].get<int64_t>();
    } catch (const nlohmann::json::exception& e) {
      if (std::ifstream(dir / "take.json").good())
        ADD_FAILURE() << "unparseable take.json: " << e.what();
    }
  }
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "child exited on its own, status " << status;
  ASSERT_GE(listed, 40) << "recording child did not get going";

  RepairSummary summary;
  std::string error;
  ASSERT_TRUE(RepairTake(dir.path(), &summary, &error)) << error;
  ASSERT_EQ(static_cast<int>(summary.frames.size()), kCameras);
  Take take;
  ASSERT_TRUE(ReadTake(dir.path(), ReadTakeOptions{}, &take, &error)) << error;
  for (int c = 0; c < kCameras; ++c) {
    EXPECT_GE(take.cameras[c].frames, listed) << "frames listed before the kill were lost";
    auto source = TakeSource::Open(take, c, TakeSourceOptions{}, &error);
    ASSERT_TRUE(source) << error;
    ASSERT_TRUE(source->Start(&error)) << error;
    for (int64_t i = 0; i < take.cameras[c].frames; ++i) {
      Frame frame;
      ASSERT_EQ(source->Grab(1000, &frame, &error), GrabStatus::kOk) << error;
      const Frame expected = SyntheticFrame(c, i, kWidth, kHeight, false);
      EXPECT_EQ(frame.timestamp_ns, expected.timestamp_ns);
      EXPECT_EQ(cv::norm(frame.image, expected.image, cv::NORM_INF), 0) << "frame " << i;
    }
  }
}

}  // namespace mvcap
