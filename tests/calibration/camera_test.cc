#include "calibration/camera.h"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <random>

namespace mvcap {
namespace {

Camera MakeCamera(int num_dist) {
  Camera cam;
  cam.name = "cam";
  cam.image_width = 640;
  cam.image_height = 480;
  cam.K << 612.5, 0, 331.2, 0, 608.9, 244.7, 0, 0, 1;
  const std::vector<double> all = {-0.21, 0.065, 0.0012, -0.0008, -0.011, 0.02, -0.004, 0.001};
  cam.dist.assign(all.begin(), all.begin() + num_dist);
  cam.cam_from_world = Rigid3d(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, -1, 0.4).normalized())),
      Eigen::Vector3d(0.1, -0.2, 3.0));
  return cam;
}

// cv::projectPoints evaluates the same polynomial in double precision; differences come only
// from the order of floating-point operations, far below 1e-6 px.
constexpr double kProjectionTolerancePx = 1e-6;

class CameraDistortion : public ::testing::TestWithParam<int> {};

TEST_P(CameraDistortion, MatchesOpenCvProjectPoints) {
  const Camera cam = MakeCamera(GetParam());
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<cv::Point3d> pts;
  std::vector<Eigen::Vector3d> pts_e;
  const Rigid3d world_from_cam = cam.cam_from_world.Inverse();
  for (int i = 0; i < 500; ++i) {
    // Points in front of the camera spread over the field of view, 1-6 m away.
    const double z = 1.0 + 5.0 * (u(rng) + 1) / 2;
    const double x_over_z = 0.5 * u(rng);
    const Eigen::Vector3d x_in_cam(x_over_z * z, 0.4 * u(rng) * z, z);
    const Eigen::Vector3d x_in_world = world_from_cam * x_in_cam;
    pts_e.push_back(x_in_world);
    pts.emplace_back(x_in_world.x(), x_in_world.y(), x_in_world.z());
  }
  cv::Mat K, R, rvec, tvec;
  cv::eigen2cv(cam.K, K);
  cv::eigen2cv(Eigen::Matrix3d(cam.cam_from_world.rotation.toRotationMatrix()), R);
  cv::Rodrigues(R, rvec);
  cv::eigen2cv(cam.cam_from_world.translation, tvec);
  std::vector<cv::Point2d> ref;
  cv::projectPoints(pts, rvec, tvec, K, cam.dist, ref);
  double max_err = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    const auto px = cam.Project(pts_e[i]);
    ASSERT_TRUE(px.has_value());
    max_err = std::max(max_err, (*px - Eigen::Vector2d(ref[i].x, ref[i].y)).norm());
  }
  EXPECT_LT(max_err, kProjectionTolerancePx) << "dist coefficients: " << GetParam();
}

INSTANTIATE_TEST_SUITE_P(AllModels, CameraDistortion, ::testing::Values(0, 4, 5, 8));

TEST(Camera, PointBehindDoesNotProject) {
  const Camera cam = MakeCamera(5);
  const Eigen::Vector3d behind = cam.cam_from_world.Inverse() * Eigen::Vector3d(0.1, 0.1, -1.0);
  EXPECT_FALSE(cam.Project(behind).has_value());
  const Eigen::MatrixX2d many = cam.ProjectMany(behind.transpose());
  EXPECT_TRUE(std::isnan(many(0, 0)));
}

TEST(Camera, RayInvertsProjection) {
  for (int n : {0, 5, 8}) {
    const Camera cam = MakeCamera(n);
    for (double x = 0; x < 640; x += 80) {
      for (double y = 0; y < 480; y += 60) {
        const Eigen::Vector3d ray = cam.RayInWorld(Eigen::Vector2d(x, y));
        const auto px = cam.Project(cam.CenterInWorld() + 2.5 * ray);
        ASSERT_TRUE(px.has_value());
        // The undistortion iterates to 1e-15 in normalized coordinates: far below 1e-6 px.
        EXPECT_NEAR(px->x(), x, 1e-6);
        EXPECT_NEAR(px->y(), y, 1e-6);
      }
    }
  }
}

TEST(Camera, CheckRejectsMalformed) {
  Camera cam = MakeCamera(5);
  cam.dist.resize(3);
  EXPECT_THROW(cam.Check(), std::invalid_argument);
  cam = MakeCamera(5);
  cam.K(0, 1) = 0.5;  // skew is not modelled
  EXPECT_THROW(cam.Check(), std::invalid_argument);
  cam = MakeCamera(5);
  cam.image_width = 0;
  EXPECT_THROW(cam.Check(), std::invalid_argument);
}

TEST(Rigid3d, ComposeAndInverse) {
  const Rigid3d b_from_a(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())),
                         Eigen::Vector3d(1, 2, 3));
  const Rigid3d c_from_b(Eigen::Quaterniond(Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX())),
                         Eigen::Vector3d(-1, 0.5, 0));
  const Eigen::Vector3d x_in_a(0.3, -0.4, 2.0);
  const Eigen::Vector3d x_in_c = (c_from_b * b_from_a) * x_in_a;
  EXPECT_LT((x_in_c - c_from_b * (b_from_a * x_in_a)).norm(), 1e-12);
  EXPECT_LT(((b_from_a.Inverse() * b_from_a) * x_in_a - x_in_a).norm(), 1e-12);
  EXPECT_NEAR(RotationDifferenceDeg(b_from_a, b_from_a.Inverse().Inverse()), 0.0, 1e-6);
}

}  // namespace
}  // namespace mvcap
