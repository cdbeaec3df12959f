#include "console/live_source.h"

#include <gtest/gtest.h>

#include "capture/take.h"
#include "capture/take_source.h"

namespace mvcap {
namespace {

std::unique_ptr<FrameSource> OpenCamera(const Take& take, int camera) {
  std::string error;
  auto source = TakeSource::Open(take, camera, TakeSourceOptions{false}, &error);
  EXPECT_TRUE(source) << error;
  return source;
}

TEST(LiveSource, LoopsATakeWithContinuousIdsAndTimes) {
  Take take;
  std::string error;
  ASSERT_TRUE(
      ReadTake(std::string(MVCAP_TESTDATA_DIR) + "/performance", ReadTakeOptions{}, &take, &error))
      << error;
  const int64_t n = take.frame_count;
  const int64_t period_ns = static_cast<int64_t>(1e9 / take.cameras[0].fps);
  LiveSource source(OpenCamera(take, 0), /*loop=*/true);
  for (int run = 0; run < 2; ++run) {  // a second Start() begins again at frame 0
    ASSERT_TRUE(source.Start(&error)) << error;
    int64_t previous_ts = -1;
    for (int64_t i = 0; i < 2 * n + 5; ++i) {
      Frame frame;
      ASSERT_EQ(source.Grab(1000, &frame, &error), GrabStatus::kOk)
          << "frame " << i << ": " << error;
      EXPECT_EQ(frame.frame_id, i);
      EXPECT_EQ(frame.trigger_index, i);
      if (previous_ts >= 0) {
        EXPECT_GT(frame.timestamp_ns, previous_ts);
      }
      if (i == n) {
        EXPECT_EQ(frame.timestamp_ns - previous_ts, period_ns);  // the seam
      }
      previous_ts = frame.timestamp_ns;
    }
    EXPECT_EQ(source.stats().delivered, 2 * n + 5);
    EXPECT_FALSE(source.Latest().image.empty());
    source.Stop();
  }
}

TEST(LiveSource, WithoutLoopEndsWithTheTake) {
  Take take;
  std::string error;
  ASSERT_TRUE(
      ReadTake(std::string(MVCAP_TESTDATA_DIR) + "/performance", ReadTakeOptions{}, &take, &error))
      << error;
  LiveSource source(OpenCamera(take, 1), /*loop=*/false);
  ASSERT_TRUE(source.Start(&error));
  Frame frame;
  int64_t delivered = 0;
  while (source.Grab(1000, &frame, &error) == GrabStatus::kOk) ++delivered;
  EXPECT_EQ(delivered, take.frame_count);
}

}  // namespace
}  // namespace mvcap
