#include "render/planar_texture.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "tests/render/test_cameras.h"

namespace mvcap {
namespace {

using testing::DistortedCamera;

// A chessboard texture: (cx + 1) x (cy + 1) squares of `px` texels inside a one-square white
// border; inner corner (i, j) lies at the texel boundary ((i + 2) px, (j + 2) px).
cv::Mat ChessboardTexture(int corners_x, int corners_y, int px) {
  const int sx = corners_x + 3, sy = corners_y + 3;  // squares including the border
  cv::Mat tex(sy * px, sx * px, CV_8U, cv::Scalar(255));
  for (int j = 1; j < sy - 1; ++j)
    for (int i = 1; i < sx - 1; ++i)
      if ((i + j) % 2 == 0) tex(cv::Rect(i * px, j * px, px, px)).setTo(0);
  return tex;
}

TEST(RenderPlanarTexture, ChessboardCornersLandWhereCameraProjectsThem) {
  // Detector accuracy on noise-free renderings (measured: findChessboardCornersSB rms 0.02-0.08,
  // max 0.34 px on the most tilted pose; cornerSubPix max 0.12 px). A half-texel convention
  // error would shift every corner by ~0.25 px; TextureEdgesLandAtDocumentedPlanePoints checks
  // the convention itself to 0.02 px.
  constexpr double kMaxCornerErrorPx = 0.4;
  constexpr double kMaxRmsCornerErrorPx = 0.12;
  constexpr double kMaxSubPixCornerErrorPx = 0.2;
  constexpr int kCornersX = 9, kCornersY = 6, kTexelsPerSquare = 40;
  constexpr double kSquareM = 0.05;
  const cv::Mat texture = ChessboardTexture(kCornersX, kCornersY, kTexelsPerSquare);
  const double width_m = (kCornersX + 3) * kSquareM, height_m = (kCornersY + 3) * kSquareM;
  const Camera camera = DistortedCamera();
  const Eigen::Vector3d axes[3] = {{0.3, 0.2, 0.0}, {-0.2, 0.45, 0.1}, {0.1, -0.4, 0.3}};
  const Eigen::Vector3d centres[3] = {{0.05, 0.0, 1.3}, {-0.1, 0.05, 1.2}, {0.1, -0.05, 1.5}};
  double worst = 0;
  for (int pose = 0; pose < 3; ++pose) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(axes[pose].norm(), axes[pose].normalized()).toRotationMatrix();
    // Plane origin placed so the board centre sits at centres[pose].
    const Eigen::Vector3d t = centres[pose] - R * Eigen::Vector3d(width_m / 2, height_m / 2, 0);
    const Rigid3d world_from_plane(R, t);  // camera at the world origin
    cv::Mat image(480, 640, CV_8UC3, cv::Scalar(120, 120, 120));
    const cv::Mat coverage = RenderPlanarTexture(camera, world_from_plane, texture, width_m,
                                                 height_m, PlanarTextureOptions(), &image);
    EXPECT_GT(cv::countNonZero(coverage), 20000);
    cv::Mat grey;
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
    std::vector<cv::Point2f> detected;
    ASSERT_TRUE(cv::findChessboardCornersSB(grey, cv::Size(kCornersX, kCornersY), detected,
                                            cv::CALIB_CB_ACCURACY))
        << "pose " << pose;
    std::vector<Eigen::Vector2d> expected;
    for (int j = 0; j < kCornersY; ++j)
      for (int i = 0; i < kCornersX; ++i) {
        const Eigen::Vector3d x_in_plane((i + 2) * kSquareM, (j + 2) * kSquareM, 0);
        expected.push_back(*camera.Project(world_from_plane * x_in_plane));
      }
    std::vector<cv::Point2f> refined = detected;
    cv::cornerSubPix(grey, refined, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
    double rsum2 = 0, rmax = 0;
    for (const cv::Point2f& d : refined) {
      double best = 1e9;
      for (const auto& e : expected) best = std::min(best, (e - Eigen::Vector2d(d.x, d.y)).norm());
      rsum2 += best * best;
      rmax = std::max(rmax, best);
    }
    std::printf("pose %d: cornerSubPix rms %.4f px, max %.4f px\n", pose,
                std::sqrt(rsum2 / refined.size()), rmax);
    EXPECT_LT(rmax, kMaxSubPixCornerErrorPx) << "pose " << pose;
    double sum2 = 0, max_err = 0;
    for (const cv::Point2f& d : detected) {
      double best = 1e9;
      for (const auto& e : expected) best = std::min(best, (e - Eigen::Vector2d(d.x, d.y)).norm());
      sum2 += best * best;
      max_err = std::max(max_err, best);
    }
    const double rms = std::sqrt(sum2 / detected.size());
    std::printf("pose %d: corner error rms %.4f px, max %.4f px\n", pose, rms, max_err);
    EXPECT_LT(max_err, kMaxCornerErrorPx) << "pose " << pose;
    EXPECT_LT(rms, kMaxRmsCornerErrorPx) << "pose " << pose;
    worst = std::max(worst, max_err);
  }
  RecordProperty("max_corner_error_px", std::to_string(worst));
}

// Edge position along a row or column of a rendered step edge: centroid of the discrete
// derivative, exact for a symmetric blur.
double EdgeCentroid(const std::vector<double>& profile) {
  double sw = 0, swx = 0;
  for (size_t i = 0; i + 1 < profile.size(); ++i) {
    const double d = profile[i + 1] - profile[i];
    sw += d;
    swx += d * (i + 0.5);
  }
  return swx / sw;
}

TEST(RenderPlanarTexture, TextureEdgesLandAtDocumentedPlanePoints) {
  // Texel boundary c lies at plane x = c * width_m / cols (texels cover [c, c + 1]): a black /
  // white step between texel columns 49 and 50 of 100 is at x = width_m / 2.
  constexpr double kEdgeTolPx = 0.02;  // half a texel would be 0.26 px here
  Camera camera = DistortedCamera();
  camera.dist.clear();
  const double z = 1.0, w = 0.2, h = 0.12, x0 = -0.0731, y0 = -0.0513;
  const Rigid3d world_from_plane(Eigen::Matrix3d::Identity(), Eigen::Vector3d(x0, y0, z));
  PlanarTextureOptions options;
  options.supersampling = 16;
  for (int axis = 0; axis < 2; ++axis) {
    cv::Mat tex(100, 100, CV_8U, cv::Scalar(0));
    if (axis == 0)
      tex.colRange(50, 100).setTo(200);
    else
      tex.rowRange(50, 100).setTo(200);
    cv::Mat image(480, 640, CV_32FC3, cv::Scalar::all(0));
    RenderPlanarTexture(camera, world_from_plane, tex, w, h, options, &image);
    const double expected = axis == 0 ? camera.fx() * (x0 + w / 2) / z + camera.cx()
                                      : camera.fy() * (y0 + h / 2) / z + camera.cy();
    // Profile across the edge through the middle of the rectangle, +-8 px around it.
    const int other = axis == 0 ? static_cast<int>(camera.fy() * (y0 + h / 2) / z + camera.cy())
                                : static_cast<int>(camera.fx() * (x0 + w / 2) / z + camera.cx());
    const int start = static_cast<int>(expected) - 8;
    std::vector<double> profile;
    for (int i = start; i <= start + 17; ++i)
      profile.push_back(axis == 0 ? image.at<cv::Vec3f>(other, i)[0]
                                  : image.at<cv::Vec3f>(i, other)[0]);
    const double measured = start + EdgeCentroid(profile);
    std::printf("axis %d: edge at %.4f px, expected %.4f px\n", axis, measured, expected);
    EXPECT_NEAR(measured, expected, kEdgeTolPx) << "axis " << axis;
  }
}

TEST(RenderPlanarTexture, CoverageMatchesProjectedArea) {
  // A fronto-parallel rectangle, no distortion: total coverage equals the analytic area.
  constexpr double kAreaTolPx2 = 0.5;
  Camera camera = DistortedCamera();
  camera.dist.clear();
  const double z = 2.0, w = 0.4137, h = 0.2911;
  const Rigid3d world_from_plane(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-0.1234, -0.0777, z));
  cv::Mat image(480, 640, CV_32FC3, cv::Scalar::all(0));
  const cv::Mat tex(8, 8, CV_8U, cv::Scalar(200));
  PlanarTextureOptions options;
  options.supersampling = 16;
  const cv::Mat coverage =
      RenderPlanarTexture(camera, world_from_plane, tex, w, h, options, &image);
  const double area_px = (w * camera.fx() / z) * (h * camera.fy() / z);
  cv::Mat channels[3];
  cv::split(image, channels);
  const double rendered = cv::sum(channels[0])[0] / 200.0;
  EXPECT_NEAR(rendered, area_px, kAreaTolPx2 + 1e-3 * area_px);
  EXPECT_NEAR(cv::sum(coverage)[0] / 255.0, area_px, 0.002 * area_px + 2.0);
}

TEST(RenderPlanarTexture, BackSideShowsPlainGreyAndRespectsDepth) {
  const Camera camera = DistortedCamera();
  const cv::Mat texture(10, 10, CV_8UC3, cv::Scalar(0, 0, 255));
  // Flipped: the plane's +z side faces the camera.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Rigid3d world_from_plane(R, Eigen::Vector3d(0.2, -0.1, 1.0));
  cv::Mat image(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  PlanarTextureOptions options;
  options.back_grey = 77;
  const cv::Mat coverage =
      RenderPlanarTexture(camera, world_from_plane, texture, 0.3, 0.2, options, &image);
  int full = 0;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x)
      if (coverage.at<uint8_t>(y, x) == 255) {
        ++full;
        ASSERT_EQ(image.at<cv::Vec3b>(y, x), cv::Vec3b(77, 77, 77));
      }
  EXPECT_GT(full, 1000);
  // An occluder nearer than the plane hides it completely.
  cv::Mat depth(480, 640, CV_32F, cv::Scalar(0.5));
  cv::Mat image2(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Mat hidden =
      RenderPlanarTexture(camera, world_from_plane, texture, 0.3, 0.2, options, &image2, &depth);
  EXPECT_EQ(cv::countNonZero(hidden), 0);
}

// A plane whose image lies wholly beyond one side of the image (here 20-120 px beyond it) renders
// nothing and touches no pixel: its box is empty, not a strip of pixels outside the image (which
// the sanitizer build reports as a heap-buffer-overflow at the depth test).
TEST(RenderPlanarTexture, PlaneBeyondAnImageSideTouchesNothing) {
  Camera camera = DistortedCamera();
  camera.dist.clear();  // a pinhole, so the plane's image is where the test puts it
  const double fx = camera.K(0, 0), fy = camera.K(1, 1), cx = camera.K(0, 2), cy = camera.K(1, 2);
  const int W = camera.image_width, H = camera.image_height;
  struct PixelBox {
    const char* side;
    double u0, u1, v0, v1;
  };
  const PixelBox boxes[] = {{"left", -120, -20, 100, 300},
                            {"right", W + 20.0, W + 120.0, 100, 300},
                            {"above", 200, 400, -120, -20},
                            {"below", 200, 400, H + 20.0, H + 120.0}};
  const cv::Mat texture(10, 10, CV_8UC3, cv::Scalar(0, 0, 255));
  for (const PixelBox& b : boxes) {
    SCOPED_TRACE(b.side);
    // Fronto-parallel at 1 m: pixel (u, v) sees the plane point ((u - cx) / fx, (v - cy) / fy).
    const double x0 = (b.u0 - cx) / fx, x1 = (b.u1 - cx) / fx;
    const double y0 = (b.v0 - cy) / fy, y1 = (b.v1 - cy) / fy;
    const Rigid3d world_from_plane(Eigen::Matrix3d::Identity(), Eigen::Vector3d(x0, y0, 1.0));
    cv::Mat image(H, W, CV_8UC3, cv::Scalar(120, 120, 120));
    cv::Mat depth(H, W, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
    const cv::Mat coverage = RenderPlanarTexture(camera, world_from_plane, texture, x1 - x0,
                                                 y1 - y0, PlanarTextureOptions(), &image, &depth);
    EXPECT_EQ(cv::countNonZero(coverage), 0);
    EXPECT_EQ(cv::norm(image, cv::Mat(H, W, CV_8UC3, cv::Scalar(120, 120, 120)), cv::NORM_INF), 0);
    EXPECT_EQ(cv::countNonZero(depth != std::numeric_limits<float>::infinity()), 0);
  }
}

}  // namespace
}  // namespace mvcap
