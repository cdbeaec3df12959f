// MakeDynamicFrames on synthetic fused frames: frames made in parallel reach the sink in frame
// order with the colours StaticFusion::Frame gives, and a failing sink stops the run with its
// error.

#include "texture/dynamic_frames.h"

#include <gtest/gtest.h>

#include <random>

namespace mvcap {
namespace {

constexpr int kTexels = 5000, kFrames = 9;  // more frames than threads, not a multiple of 2 or 4

/// A fusion of kFrames random quantised frames (seeded) and a static texture.
struct Frames {
  StaticFusion fusion{kTexels};
  std::vector<Eigen::Vector3f> static_bgr;
  std::vector<int> take_frames;
};

Frames MakeFrames() {
  Frames f;
  std::mt19937 rng(17);
  std::uniform_int_distribution<int> level(0, 255);
  for (int k = 0; k < kFrames; ++k) {
    std::vector<cv::Vec4b> q(kTexels);
    for (cv::Vec4b& t : q)
      for (int ch = 0; ch < 4; ++ch) t[ch] = static_cast<uint8_t>(level(rng));
    f.fusion.AddQuantised(std::move(q));
    f.take_frames.push_back(10 + 3 * k);
  }
  f.static_bgr.resize(kTexels);
  for (Eigen::Vector3f& c : f.static_bgr)
    for (int ch = 0; ch < 3; ++ch) c[ch] = static_cast<float>(level(rng));
  return f;
}

TEST(DynamicFrames, ReachTheSinkInFrameOrderWhateverTheThreadCount) {
  const Frames f = MakeFrames();
  for (int threads : {1, 2, 4}) {
    std::vector<int> order;
    std::vector<std::vector<cv::Vec3b>> got;
    DynamicFramesSummary summary;
    std::string error;
    ASSERT_TRUE(MakeDynamicFrames(
        f.fusion, f.static_bgr, 0.02f, nullptr, f.take_frames, threads,
        [&](int frame, const std::vector<cv::Vec3b>& bgr, std::string*) {
          order.push_back(frame);
          got.push_back(bgr);
          return true;
        },
        &summary, &error))
        << error;
    EXPECT_EQ(order, f.take_frames) << threads << " threads";
    ASSERT_EQ(got.size(), static_cast<size_t>(kFrames));
    for (int k = 0; k < kFrames; ++k) {
      std::vector<cv::Vec3b> expected;
      f.fusion.Frame(k, f.static_bgr, 0.02f, &expected);
      EXPECT_EQ(got[k], expected) << "frame " << k << ", " << threads << " threads";
    }
  }
}

TEST(DynamicFrames, AFailingSinkStopsTheRunWithItsError) {
  const Frames f = MakeFrames();
  std::vector<int> order;
  DynamicFramesSummary summary;
  std::string error;
  EXPECT_FALSE(MakeDynamicFrames(
      f.fusion, f.static_bgr, 0.02f, nullptr, f.take_frames, 2,
      [&](int frame, const std::vector<cv::Vec3b>&, std::string* e) {
        order.push_back(frame);
        if (order.size() < 4) return true;
        *e = "frame " + std::to_string(frame) + ": disk full";
        return false;
      },
      &summary, &error));
  EXPECT_EQ(error, "frame " + std::to_string(f.take_frames[3]) + ": disk full");
  EXPECT_EQ(order, std::vector<int>(f.take_frames.begin(), f.take_frames.begin() + 4));
}

}  // namespace
}  // namespace mvcap
