#include "capture/synchronizer.h"

#include <gtest/gtest.h>

#include <random>

namespace mvcap {
namespace {

Frame Meta(int64_t t_ns, int64_t trigger = 0) {
  Frame f;
  f.timestamp_ns = t_ns;
  f.trigger_index = trigger;
  return f;
}

constexpr int64_t kPeriodNs = 40000000;  // 25 fps

}  // namespace

TEST(Synchronizer, GroupsJitteredFramesAndCountsDrops) {
  const int kCameras = 3;
  const int kFrames = 200;
  const int64_t kJitterNs = 2000000;  // +-2 ms, well inside the 20 ms tolerance
  std::mt19937 rng(7);
  std::uniform_int_distribution<int64_t> jitter(-kJitterNs, kJitterNs);
  SynchronizerOptions options;
  Synchronizer sync(kCameras, options);
  int64_t dropped_by_camera1 = 0;
  for (int i = 0; i < kFrames; ++i) {
    for (int c = 0; c < kCameras; ++c) {
      if (c == 1 && i % 10 == 3) {  // camera 1 loses every tenth frame
        ++dropped_by_camera1;
        continue;
      }
      sync.Push(c, Meta(i * kPeriodNs + c * 1000000 + jitter(rng)));
    }
  }
  sync.Flush();
  std::vector<FrameSet> sets;
  FrameSet set;
  while (sync.Pop(&set)) sets.push_back(set);
  ASSERT_EQ(static_cast<int>(sets.size()), kFrames);
  for (const FrameSet& s : sets) {
    EXPECT_TRUE(s.present[0]);
    EXPECT_TRUE(s.present[2]);
    EXPECT_LE(s.skew_ns, 2 * 1000000 + 2 * kJitterNs);
  }
  const SyncStats& stats = sync.stats();
  EXPECT_EQ(stats.cameras[1].dropped, dropped_by_camera1);
  EXPECT_EQ(stats.cameras[0].dropped, 0);
  EXPECT_EQ(stats.cameras[2].dropped, 0);
  EXPECT_EQ(stats.complete_framesets, kFrames - dropped_by_camera1);
  for (const auto& c : stats.cameras) EXPECT_EQ(c.duplicated, 0);
}

TEST(Synchronizer, CountsDuplicatesAndMeasuresDrift) {
  // Camera 1's clock runs 100 ppm fast: its offset grows by 100 us per second.
  const double kPpm = 100;
  SynchronizerOptions options;
  Synchronizer sync(2, options);
  const int kFrames = 250;  // 10 s
  for (int i = 0; i < kFrames; ++i) {
    const int64_t t = i * kPeriodNs;
    sync.Push(0, Meta(t));
    sync.Push(1, Meta(t + static_cast<int64_t>(t * kPpm * 1e-6)));
    if (i == 50) sync.Push(1, Meta(t + 1000000));  // a second frame for the same moment
  }
  sync.Flush();
  const SyncStats& stats = sync.stats();
  EXPECT_EQ(stats.framesets, kFrames);
  EXPECT_EQ(stats.cameras[1].duplicated, 1);
  // Offsets are taken from the frameset mean: each camera drifts by half the relative rate.
  const double kDriftTolNsPerS = 1000;  // 1 us/s against 50 us/s
  EXPECT_NEAR(stats.cameras[1].drift_ns_per_s, kPpm * 1e3 / 2, kDriftTolNsPerS);
  EXPECT_NEAR(stats.cameras[0].drift_ns_per_s, -kPpm * 1e3 / 2, kDriftTolNsPerS);
  EXPECT_GT(stats.cameras[1].drift_ns, 0);
}

TEST(Synchronizer, EmitsIncompleteSetWhenOtherCamerasMovedOn) {
  SynchronizerOptions options;
  Synchronizer sync(2, options);
  sync.Push(0, Meta(0));
  FrameSet set;
  EXPECT_FALSE(sync.Pop(&set));   // camera 1 may still deliver t = 0
  sync.Push(1, Meta(kPeriodNs));  // camera 1 is past t = 0: its frame for t = 0 is lost
  ASSERT_TRUE(sync.Pop(&set));
  EXPECT_TRUE(set.present[0]);
  EXPECT_FALSE(set.present[1]);
  EXPECT_EQ(sync.stats().cameras[1].dropped, 1);
}

TEST(Synchronizer, GroupsByTriggerIndex) {
  SynchronizerOptions options;
  options.mode = SynchronizerOptions::Mode::kTrigger;
  Synchronizer sync(2, options);
  // Timestamps far apart (unsynchronized clocks) but the same triggers.
  for (int i = 0; i < 10; ++i) {
    sync.Push(0, Meta(i * kPeriodNs, i));
    if (i != 4) sync.Push(1, Meta(5000000000 + i * kPeriodNs, i));
  }
  sync.Flush();
  FrameSet set;
  int n = 0;
  while (sync.Pop(&set)) {
    EXPECT_EQ(set.trigger_index, n);
    EXPECT_EQ(set.present[1], n != 4);
    ++n;
  }
  EXPECT_EQ(n, 10);
  EXPECT_EQ(sync.stats().cameras[1].dropped, 1);
}

TEST(Synchronizer, RejectsBadArguments) {
  EXPECT_THROW(Synchronizer(0, SynchronizerOptions{}), std::invalid_argument);
  SynchronizerOptions bad;
  bad.tolerance_ns = 0;
  EXPECT_THROW(Synchronizer(2, bad), std::invalid_argument);
  Synchronizer sync(2, SynchronizerOptions{});
  EXPECT_THROW(sync.Push(2, Meta(0)), std::invalid_argument);
}

}  // namespace mvcap
