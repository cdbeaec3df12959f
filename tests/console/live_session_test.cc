#include "console/live_session.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "tests/console/faulty_take.h"

namespace mvcap {
namespace {
namespace fs = std::filesystem;

// Offsets are differences of the replayed integer timestamps and their rounded frameset mean:
// exact to 1 ns, so 1 us is only rounding room.
constexpr double kOffsetTolerance_ms = 1e-3;
// A loaded 2-core machine can delay the replay by seconds; the status must come well within.
constexpr double kStatusTimeout_s = 60;

// Polls Status() until `done` holds (or the timeout); returns the last status.
template <typename Pred>
nlohmann::json WaitForStatus(const LiveSession& session, Pred done) {
  const auto start = std::chrono::steady_clock::now();
  nlohmann::json status = session.Status();
  auto elapsed_s = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  while (!done(status) && elapsed_s() < kStatusTimeout_s) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    status = session.Status();
  }
  return status;
}

std::unique_ptr<LiveSession> OpenReplay(const fs::path& take, std::string* error) {
  LiveSessionOptions options;
  options.camera_specs = {"take:" + take.string()};
  options.record_dir = (take / "records").string();
  options.status_interval_ms = 200;
  return LiveSession::Open(options, error);
}

TEST(LiveSession, ReportsSkewFromTheReplayedTimestamps) {
  const fs::path take = testing::CopyPerformanceTake("skew");
  testing::DelayTimestamps(take, "cam05", testing::kLateCameraDelayNs);
  std::string error;
  auto session = OpenReplay(take, &error);
  ASSERT_TRUE(session) << error;
  // The frameset time is the mean of the 8 timestamps: cam05 is 7/8 of the delay after it, the
  // others 1/8 before. A loaded machine emits some framesets without a late camera (fewer in
  // the mean), so wait for the status of complete ones.
  const double delay_ms = testing::kLateCameraDelayNs / 1e6;
  const nlohmann::json status = WaitForStatus(*session, [&](const nlohmann::json& s) {
    for (int c = 0; c < 8; ++c) {
      const double expected = c == 5 ? delay_ms * 7 / 8 : -delay_ms / 8;
      if (std::abs(s["cameras"][c]["offset_ms"].get<double>() - expected) > kOffsetTolerance_ms)
        return false;
    }
    return true;
  });
  for (int c = 0; c < 8; ++c) {
    const double expected = c == 5 ? delay_ms * 7 / 8 : -delay_ms / 8;
    EXPECT_NEAR(status["cameras"][c]["offset_ms"].get<double>(), expected, kOffsetTolerance_ms)
        << status["cameras"][c].dump();
  }
  EXPECT_NEAR(status["skew_ms"].get<double>(), delay_ms, kOffsetTolerance_ms) << status.dump();
  session.reset();
  fs::remove_all(take);
}

TEST(LiveSession, ReportsACameraThatStops) {
  const fs::path take = testing::CopyPerformanceTake("stop");
  std::string error;
  auto session = OpenReplay(take, &error);
  ASSERT_TRUE(session) << error;
  WaitForStatus(*session, [](const nlohmann::json& s) {
    return s["cameras"][3]["delivered"].get<int>() > 0;
  });
  testing::RemoveVideo(take, "cam03");
  const nlohmann::json status = WaitForStatus(*session, [](const nlohmann::json& s) {
    return s["cameras"][3]["stopped"].get<bool>() && s["cameras"][0]["delivered"].get<int>() > 0;
  });
  for (int c = 0; c < 8; ++c) {
    const nlohmann::json& cam = status["cameras"][c];
    EXPECT_EQ(cam["stopped"].get<bool>(), c == 3) << cam.dump();
    if (c == 3) {
      EXPECT_NE(cam["error"].get<std::string>().find("cam03"), std::string::npos) << cam.dump();
    }
  }
  // The others go on past the stopped camera's last frame (the replay loops).
  const int stopped_at = status["cameras"][3]["delivered"].get<int>();
  const nlohmann::json later = WaitForStatus(*session, [&](const nlohmann::json& s) {
    return s["cameras"][0]["delivered"].get<int>() > stopped_at + 25;
  });
  EXPECT_GT(later["cameras"][0]["delivered"].get<int>(), stopped_at + 25) << later.dump();
  EXPECT_EQ(later["cameras"][3]["delivered"].get<int>(), stopped_at);
  session.reset();
  fs::remove_all(take);
}

// The recorder's queues hold what the memory budget allows, between the recorder's own floor
// and max_queue_seconds of frames, sized by the largest camera.
TEST(RecorderQueueCapacity, SplitsTheMemoryBudgetBetweenFloorAndCeiling) {
  LiveSessionOptions options;
  options.recorder.queue_capacity = 50;
  options.max_queue_seconds = 10;
  const int64_t kFrameBytes = 480 * 360 * 3;
  const std::vector<RecorderCamera> eight(8, RecorderCamera{"c", 480, 360, 25.0, "bgr8"});
  options.queue_budget_bytes = 8 * 100 * kFrameBytes;  // room for 100 frames per camera
  EXPECT_EQ(RecorderQueueCapacity(eight, options), 100);
  options.queue_budget_bytes = int64_t{1} << 40;  // plenty: the 10 s ceiling
  EXPECT_EQ(RecorderQueueCapacity(eight, options), 250);
  options.queue_budget_bytes = 8 * 10 * kFrameBytes;  // too little: the floor
  EXPECT_EQ(RecorderQueueCapacity(eight, options), 50);
  // A 2 MP colour camera beside small grey ones sets every camera's queue.
  std::vector<RecorderCamera> mixed(3, RecorderCamera{"g", 640, 480, 25.0, "mono8"});
  mixed.push_back({"big", 1920, 1080, 25.0, "bgr8"});
  options.queue_budget_bytes = int64_t{4} * 120 * 1920 * 1080 * 3;
  EXPECT_EQ(RecorderQueueCapacity(mixed, options), 120);
}

}  // namespace
}  // namespace mvcap
