#include "render/scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>

#include "render/primitives.h"
#include "render/sensor_noise.h"
#include "tests/render/test_cameras.h"

namespace mvcap {
namespace {

using testing::DistortedCamera;
using testing::LookAt;

struct Fixture {
  Camera camera =
      DistortedCamera(LookAt(Eigen::Vector3d(0.8, -3.8, 1.6), Eigen::Vector3d(0, 0, 0.8)));
  TriMesh body = MakeEllipsoidMesh(Eigen::Vector3d(0.25, 0.15, 0.88), 33, 64, 0.03, 5);
  Eigen::VectorXi labels;
  Fixture() {
    body.V.col(2).array() += 0.9;
    labels.resize(body.F.rows());
    for (int f = 0; f < labels.size(); ++f) labels[f] = (f / 200) % 19;
  }
};

// The default-options renderer of the fixture camera, built once (its precompute is the slow
// part).
const SceneRenderer& DefaultRenderer() {
  static const SceneRenderer* renderer =
      new SceneRenderer(Fixture().camera, SceneRenderer::Options());
  return *renderer;
}

// Options for tests that do not need the anti-aliased room (4x faster precompute).
SceneRenderer::Options FastOptions() {
  SceneRenderer::Options options;
  options.room_supersampling = 1;
  return options;
}

double StdDev(const cv::Mat& m, const cv::Mat& mask = cv::Mat()) {
  cv::Scalar mean, stddev;
  cv::meanStdDev(m, mean, stddev, mask);
  return stddev[0];
}

TEST(SceneRenderer, SameSeedIsBitIdenticalAndSeedsChangeOnlyTheNoise) {
  const Fixture fx;
  const SceneRenderer& renderer = DefaultRenderer();
  cv::Mat a, b, c, sil_a, sil_c;
  renderer.RenderFrame(fx.body.V, fx.body.F, fx.labels, Eigen::MatrixX3d(), 5, &a, &sil_a);
  renderer.RenderFrame(fx.body.V, fx.body.F, fx.labels, Eigen::MatrixX3d(), 5, &b, nullptr);
  renderer.RenderFrame(fx.body.V, fx.body.F, fx.labels, Eigen::MatrixX3d(), 6, &c, &sil_c);
  ASSERT_EQ(a.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1), 0.0);
  EXPECT_EQ(cv::countNonZero(sil_a != sil_c), 0);
  // A second renderer (fresh precompute) gives the same image.
  const SceneRenderer again(fx.camera, SceneRenderer::Options());
  cv::Mat d;
  again.RenderFrame(fx.body.V, fx.body.F, fx.labels, Eigen::MatrixX3d(), 5, &d, nullptr);
  EXPECT_EQ(cv::norm(a, d, cv::NORM_INF), 0.0);
  // The silhouette is the rasterizer's, exactly.
  cv::Mat mask;
  RasterizeSilhouette(fx.camera, fx.body.V, fx.body.F, RasterOptions(), &mask);
  EXPECT_EQ(cv::countNonZero(mask != sil_a), 0);
  EXPECT_GT(cv::countNonZero(mask), 5000);
}

TEST(SceneRenderer, NoiseSigmaMatchesRequest) {
  constexpr double kRelTol = 0.10;
  const Fixture fx;
  for (double sigma : {1.0, 2.0, 5.0}) {
    SceneRenderer::Options options = FastOptions();
    options.noise_sigma = sigma;
    const SceneRenderer renderer(fx.camera, options);
    // Flat region: a constant radiance.
    const cv::Mat flat(200, 200, CV_32FC3, cv::Scalar(100.3, 100.3, 100.3));
    cv::Mat noisy = ApplySensorNoise(flat, sigma, 9);
    cv::Mat noisy_f;
    noisy.reshape(1).convertTo(noisy_f, CV_64F);
    EXPECT_NEAR(StdDev(noisy_f), sigma, kRelTol * sigma) << "flat, sigma " << sigma;
    // The textured room: two clean plates differ by noise only (std of difference / sqrt 2).
    cv::Mat p1, p2, diff;
    renderer.RenderCleanPlate(1).reshape(1).convertTo(p1, CV_64F);
    renderer.RenderCleanPlate(2).reshape(1).convertTo(p2, CV_64F);
    diff = p1 - p2;
    EXPECT_NEAR(StdDev(diff) / std::sqrt(2.0), sigma, kRelTol * sigma) << "plates, sigma " << sigma;
  }
}

TEST(SceneRenderer, CleanPlateAndFrameUseDifferentNoise) {
  const Fixture fx;
  const SceneRenderer& renderer = DefaultRenderer();
  // Same seed number: the plate stream must differ from the frame stream.
  const cv::Mat plate = renderer.RenderCleanPlate(5);
  const cv::Mat exposed_room = renderer.Expose(renderer.RoomRadiance(), 5);
  EXPECT_GT(cv::norm(plate, exposed_room, cv::NORM_L1), 0.0);
  // Noise-free plate is the rounded room radiance.
  SceneRenderer::Options quiet = FastOptions();
  quiet.noise_sigma = 0;
  const SceneRenderer q(fx.camera, quiet);
  cv::Mat rounded;
  q.RoomRadiance().convertTo(rounded, CV_8UC3);
  EXPECT_EQ(cv::norm(q.RenderCleanPlate(3), rounded, cv::NORM_INF), 0.0);
}

TEST(SceneRenderer, BodyCastsSoftShadowOnFloorOnly) {
  const Fixture fx;
  const SceneRenderer& renderer = DefaultRenderer();
  cv::Mat radiance, silhouette;
  renderer.RenderRadiance(fx.body.V, fx.body.F, fx.labels, Eigen::MatrixX3d(), &radiance,
                          &silhouette);
  const cv::Mat& room = renderer.RoomRadiance();
  int darker = 0, brighter = 0, strongly_darker = 0;
  double min_ratio = 1.0;
  for (int y = 0; y < room.rows; ++y)
    for (int x = 0; x < room.cols; ++x) {
      if (silhouette.at<uint8_t>(y, x)) continue;
      const float r0 = room.at<cv::Vec3f>(y, x)[1], r1 = radiance.at<cv::Vec3f>(y, x)[1];
      if (r1 > r0) ++brighter;
      if (r1 < r0) ++darker;
      if (r1 < 0.8 * r0) ++strongly_darker;
      min_ratio = std::min(min_ratio, double(r1 / r0));
    }
  EXPECT_EQ(brighter, 0);
  EXPECT_GT(strongly_darker, 200);  // a visible shadow
  EXPECT_GT(min_ratio, 1.0 - SceneRenderer::Options().lighting.shadow_strength - 1e-4);
  EXPECT_LT(darker, room.rows * room.cols / 4);  // it stays under the body
}

TEST(SceneRenderer, ClothingColoursFollowLabels) {
  const Fixture fx;
  SceneRenderer::Options options = FastOptions();
  options.body.texture_amplitude = 0;
  options.body.label_albedo_bgr = {Eigen::Vector3d(0.9, 0.1, 0.1), Eigen::Vector3d(0.1, 0.1, 0.9)};
  const SceneRenderer renderer(fx.camera, options);
  Eigen::VectorXi labels(fx.body.F.rows());
  for (int f = 0; f < labels.size(); ++f) labels[f] = fx.body.V(fx.body.F(f, 0), 2) > 0.9 ? 0 : 1;
  cv::Mat radiance, silhouette;
  RasterBuffers buffers;
  renderer.RenderRadiance(fx.body.V, fx.body.F, labels, Eigen::MatrixX3d(), &radiance, &silhouette,
                          &buffers);
  int checked = 0;
  for (int y = 0; y < radiance.rows; ++y)
    for (int x = 0; x < radiance.cols; ++x) {
      const int16_t l = buffers.label.at<int16_t>(y, x);
      if (l < 0) continue;
      const cv::Vec3f p = radiance.at<cv::Vec3f>(y, x);
      if (l == 0) {
        EXPECT_GT(p[0], 4 * p[2]);
      }
      if (l == 1) {
        EXPECT_GT(p[2], 4 * p[0]);
      }
      ++checked;
    }
  EXPECT_GT(checked, 5000);
}

TEST(SceneRenderer, EmptyMeshGivesTheExposedRoom) {
  const SceneRenderer& renderer = DefaultRenderer();
  cv::Mat bgr, silhouette;
  renderer.RenderFrame(Eigen::MatrixX3d(), Eigen::MatrixX3i(), Eigen::VectorXi(),
                       Eigen::MatrixX3d(), 4, &bgr, &silhouette);
  EXPECT_EQ(cv::norm(bgr, renderer.Expose(renderer.RoomRadiance(), 4), cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::countNonZero(silhouette), 0);
}

TEST(SceneRenderer, RejectsCameraOutsideRoom) {
  const Camera outside =
      DistortedCamera(LookAt(Eigen::Vector3d(0, -7, 1.5), Eigen::Vector3d(0, 0, 1)));
  EXPECT_THROW(SceneRenderer(outside, SceneRenderer::Options()), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
