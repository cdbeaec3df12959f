// Global seam levelling on a ridge of two charts: a colour step between the charts is levelled
// away, a texture that is continuous across the seam is left as it is.

#include "texture/seam_levelling.h"

#include <gtest/gtest.h>

#include <cmath>

#include "texture/atlas.h"
#include "texture/seam_metrics.h"
#include "texture/static_fusion.h"
#include "texture/texel_map.h"

namespace mvcap {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// A roof: an n x n grid over x, y in [-0.5, 0.5] m with z = -|x| (slopes at 45 degrees), so the
/// faces of each slope pick their own chart direction and the ridge x = 0 is the only seam.
TriMesh Roof(int n) {
  TriMesh m;
  m.V.resize((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = -0.5 + double(i) / n, y = -0.5 + double(j) / n;
      m.V.row(j * (n + 1) + i) << x, y, -std::abs(x);
    }
  m.F.resize(2 * n * n, 3);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      m.F.row(2 * (j * n + i)) << a, b, d;
      m.F.row(2 * (j * n + i) + 1) << a, d, c;
    }
  return m;
}

struct RoofTexture {
  TriMesh mesh;
  Atlas atlas;
  TexelMap map;
  PaddingPlan padding;
};

RoofTexture MakeRoof() {
  RoofTexture r;
  r.mesh = Roof(10);
  AtlasOptions o;
  o.size_texels = 256;
  o.min_chart_faces = 1;
  const double c = std::cos(kPi / 4);
  r.atlas = BuildAtlas(r.mesh, {Eigen::Vector3d(-c, 0, c), Eigen::Vector3d(c, 0, c)}, o);
  r.map = BuildTexelMap(r.atlas, r.mesh.F.rows());
  r.padding = BuildPaddingPlan(r.map, o.padding_texels + 1.0);
  return r;
}

/// The surface point of mapped texel i (world metres).
Eigen::Vector3d TexelPoint(const RoofTexture& r, int i) {
  const int f = r.map.face[i];
  const double b1 = r.map.b1[i], b2 = r.map.b2[i];
  return (1 - b1 - b2) * r.mesh.V.row(r.mesh.F(f, 0)).transpose() +
         b1 * r.mesh.V.row(r.mesh.F(f, 1)).transpose() +
         b2 * r.mesh.V.row(r.mesh.F(f, 2)).transpose();
}

SeamJumps Measure(const RoofTexture& r, const std::vector<Eigen::Vector3f>& bgr) {
  std::vector<cv::Vec3b> bytes(bgr.size());
  for (size_t i = 0; i < bgr.size(); ++i) bytes[i] = ToBgr8(bgr[i]);
  cv::Mat image;
  PaintAtlas(r.map, r.padding, bytes, cv::Vec3b(0, 0, 0), &image);
  return MeasureSeams(r.mesh.F, r.atlas, image);
}

TEST(SeamLeveller, LevelsAStepBetweenCharts) {
  const RoofTexture r = MakeRoof();
  ASSERT_EQ(r.atlas.num_charts, 2);
  // A smooth gradient along the ridge, plus a 20-grey-level step from one chart to the other
  // (what two cameras with different exposure leave after view selection).
  constexpr float kStep = 20;
  std::vector<Eigen::Vector3f> bgr(r.map.size());
  for (int i = 0; i < r.map.size(); ++i) {
    const double y = TexelPoint(r, i).y();
    const float base = static_cast<float>(100 + 60 * y);
    bgr[i] =
        Eigen::Vector3f::Constant(base + (r.atlas.face_chart[r.map.face[i]] == 0 ? 0.0f : kStep));
  }
  const SeamJumps before = Measure(r, bgr);
  ASSERT_GT(before.seam_mean, 0.8 * kStep);
  const SeamLeveller leveller(r.mesh.F, r.atlas, r.map);
  const SeamLevellingSummary s = leveller.Level(&bgr, {}, 2);
  const SeamJumps after = Measure(r, bgr);
  // The step is a constant per chart, which the smoothness term does not penalise: only the
  // ridge term (1e-3 per unknown against about 1 per seam edge) keeps a residual, below 1% of
  // the step; rounding to 8 bits adds up to 1 grey level.
  constexpr double kResidualGrey = 0.01 * kStep + 1.0;
  EXPECT_LT(after.seam_mean, after.in_chart_mean + kResidualGrey) << s.BriefReport();
  EXPECT_LT(s.seam_jump_after, 0.01 * kStep) << s.BriefReport();
  EXPECT_NEAR(s.seam_jump_before, kStep, 1.0) << s.BriefReport();
  // The correction splits the step between the two sides.
  EXPECT_NEAR(s.max_abs_correction, kStep / 2, 0.05 * kStep) << s.BriefReport();
  EXPECT_NEAR(after.in_chart_mean, before.in_chart_mean, 0.5)
      << "the gradient inside the charts is kept";
}

TEST(SeamLeveller, LeavesAContinuousTextureAlone) {
  const RoofTexture r = MakeRoof();
  std::vector<cv::Vec3b> bgr(r.map.size());
  for (int i = 0; i < r.map.size(); ++i) {
    const Eigen::Vector3d p = TexelPoint(r, i);
    bgr[i] = cv::Vec3b(cv::saturate_cast<uint8_t>(100 + 80 * p.y()),
                       cv::saturate_cast<uint8_t>(120 + 60 * p.x()),
                       cv::saturate_cast<uint8_t>(90 - 50 * p.y()));
  }
  const std::vector<cv::Vec3b> original = bgr;
  const SeamLeveller leveller(r.mesh.F, r.atlas, r.map);
  const SeamLevellingSummary s = leveller.Level(&bgr, 1);
  // Across the seam the colours differ only by the texel grid and 8-bit rounding: the gradient
  // is at most 80 grey levels per metre over 10 faces of 0.1 m mapped to about 25 texels, so
  // about 1 grey level between a seam point's two sides.
  constexpr double kGridGrey = 1.5;
  EXPECT_LT(s.seam_jump_before, kGridGrey) << s.BriefReport();
  EXPECT_LT(s.max_abs_correction, kGridGrey) << s.BriefReport();
  int changed_by_more_than_one = 0;
  for (size_t i = 0; i < bgr.size(); ++i)
    for (int ch = 0; ch < 3; ++ch)
      changed_by_more_than_one += std::abs(int(bgr[i][ch]) - int(original[i][ch])) > 1;
  EXPECT_EQ(changed_by_more_than_one, 0);
}

TEST(SeamLeveller, RejectsAMismatchedMap) {
  const RoofTexture r = MakeRoof();
  const SeamLeveller leveller(r.mesh.F, r.atlas, r.map);
  std::vector<Eigen::Vector3f> wrong(r.map.size() + 1);
  EXPECT_THROW(leveller.Level(&wrong, {}, 1), std::invalid_argument);
  SeamLevellingOptions bad;
  bad.smoothness = 0;
  EXPECT_THROW(SeamLeveller(r.mesh.F, r.atlas, r.map, bad), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
