#include "render/rasterizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "render/primitives.h"
#include "tests/render/test_cameras.h"
#include "tests/support/sequenced_draws.h"

namespace mvcap {
namespace {

using testing::DistortedCamera;

// An undistorted camera where world (X, Y) at z = 1 lands on pixel (100 X, 100 Y).
Camera UnitCamera(int width, int height) {
  Camera camera;
  camera.name = "unit";
  camera.image_width = width;
  camera.image_height = height;
  camera.K << 100.0, 0, 0, 0, 100.0, 0, 0, 0, 1;
  return camera;
}

// Rows of V for image points (px, py) on the plane z = 1 of UnitCamera.
Eigen::RowVector3d AtPixel(double px, double py) { return {px / 100.0, py / 100.0, 1.0}; }

TEST(Rasterizer, BoxSilhouetteMatchesProjectedOutlineUnderDistortion) {
  // Reference: each face's boundary (straight 3D edges, densely sampled, projected with
  // Camera::Project) tested against pixel centres at sub-pixel precision; outline distance from
  // the silhouette edges (one adjacent face towards the camera, the other away).
  constexpr double kMaxOutlineDistancePx = 1.0;
  constexpr int kEdgeSamples = 100;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> angle(-0.6, 0.6);
  const Eigen::Vector3d size(0.6, 0.4, 0.8);
  const TriMesh box = MakeBoxMesh(size, 24);
  double worst_px = 0;
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::Vector3d a = DrawVector<3>([&] { return angle(rng); });
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(a.x(), Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(a.y() * 2, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(a.z(), Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
    const Eigen::Vector3d d = DrawVector<3>([&] { return angle(rng); });
    const Eigen::Vector3d t(0.25 * d.x(), 0.2 * d.y(), 2.0 + d.z());
    Eigen::MatrixX3d V = (box.V * R.transpose()).rowwise() + t.transpose();
    const Camera camera = DistortedCamera();
    cv::Mat mask;
    RasterizeSilhouette(camera, V, box.F, RasterOptions(), &mask);

    // Box faces: centre, outward normal, and the 4 corners in order.
    std::vector<std::vector<cv::Point2f>> face_polygons;
    std::vector<Eigen::Vector3d> silhouette_points;
    struct Face {
      Eigen::Vector3d centre, normal, corner[4];
    };
    std::vector<Face> faces;
    for (int k = 0; k < 3; ++k) {
      for (int s = -1; s <= 1; s += 2) {
        Face f;
        Eigen::Vector3d n = Eigen::Vector3d::Zero();
        n[k] = s;
        const int a = (k + 1) % 3, b = (k + 2) % 3;
        const Eigen::Vector3d h = 0.5 * size;
        for (int c = 0; c < 4; ++c) {
          Eigen::Vector3d p = Eigen::Vector3d::Zero();
          p[k] = s * h[k];
          p[a] = (c == 0 || c == 3) ? -h[a] : h[a];
          p[b] = (c < 2) ? -h[b] : h[b];
          f.corner[c] = R * p + t;
        }
        f.centre = R * (n.cwiseProduct(h)) + t;
        f.normal = R * n;
        faces.push_back(f);
      }
    }
    for (const Face& f : faces) {
      std::vector<cv::Point2f> poly;
      for (int e = 0; e < 4; ++e) {
        for (int i = 0; i < kEdgeSamples; ++i) {
          const Eigen::Vector3d x =
              f.corner[e] + (f.corner[(e + 1) % 4] - f.corner[e]) * (double(i) / kEdgeSamples);
          const Eigen::Vector2d px = *camera.Project(x);
          poly.emplace_back(static_cast<float>(px.x()), static_cast<float>(px.y()));
        }
      }
      face_polygons.push_back(poly);
    }
    // Silhouette edges: shared by a face towards the camera and one away from it.
    const Eigen::Vector3d eye = camera.CenterInWorld();
    for (size_t i = 0; i < faces.size(); ++i) {
      for (size_t j = i + 1; j < faces.size(); ++j) {
        const bool fi = faces[i].normal.dot(eye - faces[i].centre) > 0;
        const bool fj = faces[j].normal.dot(eye - faces[j].centre) > 0;
        if (fi == fj) continue;
        std::vector<Eigen::Vector3d> shared;
        for (const auto& ci : faces[i].corner)
          for (const auto& cj : faces[j].corner)
            if ((ci - cj).norm() < 1e-9) shared.push_back(ci);
        if (shared.size() != 2) continue;
        for (int s = 0; s <= 2000; ++s)
          silhouette_points.push_back(shared[0] + (shared[1] - shared[0]) * (s / 2000.0));
      }
    }
    ASSERT_GT(silhouette_points.size(), 0u);
    std::vector<Eigen::Vector2d> outline;
    double perimeter_px = 0;
    for (size_t i = 0; i < silhouette_points.size(); ++i) {
      outline.push_back(*camera.Project(silhouette_points[i]));
      if (i % 2001 != 0) perimeter_px += (outline[i] - outline[i - 1]).norm();
    }
    // Reference pixels are tested inside the outline's bounding box (+ margin); the rasterized
    // mask must be empty outside it.
    double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
    for (const auto& o : outline) {
      min_x = std::min(min_x, o.x()), max_x = std::max(max_x, o.x());
      min_y = std::min(min_y, o.y()), max_y = std::max(max_y, o.y());
    }
    const cv::Rect box_rect(cv::Point(int(min_x) - 2, int(min_y) - 2),
                            cv::Point(int(max_x) + 3, int(max_y) + 3));
    ASSERT_EQ(box_rect & cv::Rect(0, 0, 640, 480), box_rect) << "box must stay in the image";
    cv::Mat outside = mask.clone();
    outside(box_rect).setTo(0);
    EXPECT_EQ(cv::countNonZero(outside), 0);

    int diff = 0, covered = 0;
    double max_dist = 0;
    for (int y = box_rect.y; y < box_rect.y + box_rect.height; ++y) {
      for (int x = box_rect.x; x < box_rect.x + box_rect.width; ++x) {
        bool ref = false;
        for (const auto& poly : face_polygons)
          if (cv::pointPolygonTest(poly, cv::Point2f(x, y), false) >= 0) {
            ref = true;
            break;
          }
        const bool got = mask.at<uint8_t>(y, x) == 255;
        covered += got;
        if (ref == got) continue;
        ++diff;
        double d = 1e9;
        for (const auto& o : outline) d = std::min(d, (o - Eigen::Vector2d(x, y)).norm());
        max_dist = std::max(max_dist, d);
      }
    }
    EXPECT_GT(covered, 10000);
    EXPECT_LE(max_dist, kMaxOutlineDistancePx) << "trial " << trial << ", " << diff << " px differ";
    // Only pixel centres within a hair of the outline may differ: far fewer than one per
    // 10 px of outline.
    EXPECT_LT(diff, 0.1 * perimeter_px) << "trial " << trial;
    std::printf("trial %d: %d of %d px differ, outline %.0f px, max distance %.4f px\n", trial,
                diff, covered, perimeter_px, max_dist);
    worst_px = std::max(worst_px, max_dist);
    RecordProperty("diff_px_trial_" + std::to_string(trial), diff);
  }
  RecordProperty("max_outline_distance_px", std::to_string(worst_px));
  std::printf("box silhouette: worst distance of a differing pixel to the outline = %.4f px\n",
              worst_px);
}

TEST(Rasterizer, FrontoParallelPlaneDepthIsExact) {
  constexpr double kDepthTolM = 1e-4;
  const double z = 2.5;
  TriMesh plane = MakeBoxMesh(Eigen::Vector3d(1.4, 1.0, 1e-9), 20);  // keep the z = +h face
  Eigen::MatrixX3d V = plane.V;
  V.col(2).setConstant(z);  // both faces collapse onto z = 2.5
  const Camera camera = DistortedCamera();
  RasterBuffers buffers;
  Rasterize(camera, V, plane.F, Eigen::VectorXi(), RasterOptions(), &buffers);
  int covered = 0;
  double max_err = 0;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const float d = buffers.depth.at<float>(y, x);
      if (!std::isfinite(d)) {
        EXPECT_EQ(buffers.triangle_id.at<int>(y, x), -1);
        continue;
      }
      ++covered;
      max_err = std::max(max_err, std::abs(d - z));
    }
  EXPECT_GT(covered, 40000);
  EXPECT_LT(max_err, kDepthTolM);
  std::printf("fronto-parallel plane: max depth error %.3g m over %d px\n", max_err, covered);
}

TEST(Rasterizer, TiltedPlaneDepthIsPerspectiveCorrect) {
  constexpr double kDepthTolM = 1e-4;
  Camera camera = DistortedCamera();
  camera.dist.clear();  // perspective-correct interpolation is exact for a pinhole
  const Eigen::Vector3d n = Eigen::Vector3d(0.5, -0.3, -1.0).normalized();
  const Eigen::Vector3d p0(0.05, -0.02, 2.0);
  // Two big triangles of the plane n . (x - p0) = 0.
  const Eigen::Vector3d u = n.cross(Eigen::Vector3d::UnitY()).normalized(), v = n.cross(u);
  Eigen::MatrixX3d V(4, 3);
  V.row(0) = (p0 - 0.7 * u - 0.6 * v).transpose();
  V.row(1) = (p0 + 0.7 * u - 0.6 * v).transpose();
  V.row(2) = (p0 + 0.7 * u + 0.6 * v).transpose();
  V.row(3) = (p0 - 0.7 * u + 0.6 * v).transpose();
  for (int winding = 0; winding < 2; ++winding) {
    Eigen::MatrixX3i F(2, 3);
    if (winding == 0)
      F << 0, 1, 2, 0, 2, 3;
    else
      F << 0, 2, 1, 0, 3, 2;
    RasterBuffers buffers;
    Rasterize(camera, V, F, Eigen::VectorXi(), RasterOptions(), &buffers);
    // Barycentrics reproduce the surface point (and so its depth) for either winding.
    const cv::Mat x_in_world = InterpolateVertexAttribute(buffers, F, V);
    int covered = 0;
    double max_err = 0, max_bary_err = 0;
    for (int y = 0; y < 480; ++y)
      for (int x = 0; x < 640; ++x) {
        const float d = buffers.depth.at<float>(y, x);
        if (!std::isfinite(d)) continue;
        ++covered;
        const Eigen::Vector3d ray((x - camera.cx()) / camera.fx(), (y - camera.cy()) / camera.fy(),
                                  1);
        const double z = n.dot(p0) / n.dot(ray);
        max_err = std::max(max_err, std::abs(d - z));
        const cv::Vec3f p = x_in_world.at<cv::Vec3f>(y, x);
        max_bary_err = std::max(max_bary_err, (Eigen::Vector3d(p[0], p[1], p[2]) - z * ray).norm());
      }
    EXPECT_GT(covered, 50000);
    EXPECT_LT(max_err, kDepthTolM) << "winding " << winding;
    EXPECT_LT(max_bary_err, kDepthTolM) << "winding " << winding;
    std::printf("tilted plane, winding %d: max depth error %.3g m, point error %.3g m\n", winding,
                max_err, max_bary_err);
  }
}

TEST(Rasterizer, SharedDiagonalThroughPixelCentresIsNeitherDoubledNorGapped) {
  // Quad with corners at half-integers: 40 x 40 pixel centres inside; its diagonal y = x passes
  // through pixel centres, which the top-left rule gives to exactly one triangle.
  const Camera camera = UnitCamera(64, 64);
  Eigen::MatrixX3d V(4, 3);
  V.row(0) = AtPixel(10.5, 10.5);
  V.row(1) = AtPixel(50.5, 10.5);
  V.row(2) = AtPixel(50.5, 50.5);
  V.row(3) = AtPixel(10.5, 50.5);
  for (int orientation = 0; orientation < 2; ++orientation) {
    Eigen::MatrixX3i F(2, 3);
    if (orientation == 0)
      F << 0, 1, 2, 0, 2, 3;
    else
      F << 0, 2, 1, 0, 3, 2;
    cv::Mat a, b;
    RasterizeSilhouette(camera, V, F.topRows(1), RasterOptions(), &a);
    RasterizeSilhouette(camera, V, F.bottomRows(1), RasterOptions(), &b);
    EXPECT_EQ(cv::countNonZero(a & b), 0) << "doubled pixels";
    EXPECT_EQ(cv::countNonZero(a | b), 40 * 40) << "gaps";
    RasterBuffers buffers;
    Rasterize(camera, V, F, Eigen::VectorXi(), RasterOptions(), &buffers);
    EXPECT_EQ(cv::countNonZero(buffers.triangle_id == 0), cv::countNonZero(a));
    EXPECT_EQ(cv::countNonZero(buffers.triangle_id == 1), cv::countNonZero(b));
  }
}

TEST(Rasterizer, JitteredTriangulationCoversEveryPixelExactlyOnce) {
  // An 8 x 8 grid over [10.3, 90.3]^2 px with jittered interior vertices, some snapped onto
  // pixel centres; every triangle rasterized alone and counted.
  const Camera camera = UnitCamera(100, 100);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-3.0, 3.0);
  constexpr int n = 8;
  Eigen::MatrixX3d V((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      double x = 10.3 + 10.0 * i, y = 10.3 + 10.0 * j;
      if (i > 0 && i < n && j > 0 && j < n) {
        x += jitter(rng);
        y += jitter(rng);
        if ((i + j) % 3 == 0) {
          x = std::round(x);
          y = std::round(y);
        }
      }
      V.row(j * (n + 1) + i) = AtPixel(x, y);
    }
  std::vector<Eigen::Vector3i> faces;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 2, d = a + n + 1;
      if ((i + j) % 2) {
        faces.emplace_back(a, b, c);
        faces.emplace_back(a, c, d);
      } else {
        faces.emplace_back(a, b, d);
        faces.emplace_back(b, c, d);
      }
    }
  cv::Mat count(100, 100, CV_32S, cv::Scalar(0));
  for (const auto& f : faces) {
    Eigen::MatrixX3i F(1, 3);
    F.row(0) = f.transpose();
    cv::Mat m;
    RasterizeSilhouette(camera, V, F, RasterOptions(), &m);
    cv::Mat m32;
    m.convertTo(m32, CV_32S, 1.0 / 255.0);
    count += m32;
  }
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 100; ++x) {
      const bool inside = x >= 11 && x <= 90 && y >= 11 && y <= 90;
      ASSERT_EQ(count.at<int>(y, x), inside ? 1 : 0) << "pixel (" << x << ", " << y << ")";
    }
}

TEST(Rasterizer, SilhouettePathEqualsFullPathCoverage) {
  const TriMesh body = MakeEllipsoidMesh(Eigen::Vector3d(0.25, 0.15, 0.9), 33, 64, 0.05, 3);
  const Camera camera =
      DistortedCamera(testing::LookAt(Eigen::Vector3d(0.3, -3.2, 1.2), Eigen::Vector3d(0, 0, 0.1)));
  Eigen::MatrixX3d V = body.V;
  V.col(2).array() += 0.9;
  Eigen::VectorXi labels(body.F.rows());
  for (int f = 0; f < labels.size(); ++f) labels[f] = f % 19;
  RasterBuffers buffers;
  Rasterize(camera, V, body.F, labels, RasterOptions(), &buffers);
  cv::Mat mask;
  RasterizeSilhouette(camera, V, body.F, RasterOptions(), &mask);
  EXPECT_GT(cv::countNonZero(mask), 5000);
  EXPECT_EQ(cv::countNonZero(mask != (buffers.triangle_id >= 0)), 0);
  EXPECT_EQ(cv::countNonZero((buffers.label >= 0) != (buffers.triangle_id >= 0)), 0);
  // Labels and barycentrics are consistent with the visible face.
  cv::Mat interpolated = InterpolateVertexAttribute(buffers, body.F, V.cast<double>());
  const Eigen::Vector3d eye = camera.CenterInWorld();
  double max_depth_err = 0;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const int f = buffers.triangle_id.at<int>(y, x);
      if (f < 0) continue;
      ASSERT_EQ(buffers.label.at<int16_t>(y, x), labels[f]);
      const cv::Vec3f p = interpolated.at<cv::Vec3f>(y, x);
      const Eigen::Vector3d x_in_cam = camera.cam_from_world * Eigen::Vector3d(p[0], p[1], p[2]);
      max_depth_err =
          std::max(max_depth_err, std::abs(x_in_cam.z() - buffers.depth.at<float>(y, x)));
    }
  (void)eye;
  EXPECT_LT(max_depth_err, 1e-4);
}

TEST(Rasterizer, BackFaceCullingDropsClockwiseProjections) {
  const Camera camera = UnitCamera(64, 64);
  Eigen::MatrixX3d V(3, 3);
  V.row(0) = AtPixel(10, 10);
  V.row(1) = AtPixel(10, 50);  // counter-clockwise as seen by the camera (faces it)
  V.row(2) = AtPixel(50, 10);
  Eigen::MatrixX3i front(1, 3), back(1, 3);
  front << 0, 1, 2;
  back << 0, 2, 1;
  RasterOptions cull;
  cull.cull_back_faces = true;
  cv::Mat m;
  RasterizeSilhouette(camera, V, front, cull, &m);
  EXPECT_GT(cv::countNonZero(m), 700);
  RasterizeSilhouette(camera, V, back, cull, &m);
  EXPECT_EQ(cv::countNonZero(m), 0);
  RasterizeSilhouette(camera, V, back, RasterOptions(), &m);
  EXPECT_GT(cv::countNonZero(m), 700);
}

TEST(Rasterizer, TrianglesCrossingTheNearPlaneAreSkipped) {
  const Camera camera = UnitCamera(64, 64);
  Eigen::MatrixX3d V(3, 3);
  V.row(0) = AtPixel(10, 10);
  V.row(1) = AtPixel(10, 50);
  V.row(2) = AtPixel(50, 10);
  V(2, 2) = 0.005;  // nearer than the default near plane (0.01 m)
  Eigen::MatrixX3i F(1, 3);
  F << 0, 1, 2;
  cv::Mat m;
  RasterizeSilhouette(camera, V, F, RasterOptions(), &m);
  EXPECT_EQ(cv::countNonZero(m), 0);
  RasterOptions near;
  near.near_m = 0.001;
  RasterizeSilhouette(camera, V, F, near, &m);
  EXPECT_GT(cv::countNonZero(m), 0);
}

TEST(Rasterizer, RejectsBadInput) {
  const Camera camera = UnitCamera(64, 64);
  Eigen::MatrixX3d V = Eigen::MatrixX3d::Zero(3, 3);
  Eigen::MatrixX3i F(1, 3);
  F << 0, 1, 3;
  cv::Mat m;
  EXPECT_THROW(RasterizeSilhouette(camera, V, F, RasterOptions(), &m), std::invalid_argument);
  RasterOptions bad;
  bad.near_m = 0;
  F << 0, 1, 2;
  EXPECT_THROW(RasterizeSilhouette(camera, V, F, bad, &m), std::invalid_argument);
  RasterBuffers buffers;
  EXPECT_THROW(Rasterize(camera, V, F, Eigen::VectorXi::Zero(2), RasterOptions(), &buffers),
               std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
