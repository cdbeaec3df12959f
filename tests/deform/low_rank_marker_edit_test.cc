#include "deform/low_rank_marker_edit.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "deform/guided_deformation.h"
#include "tests/deform/test_meshes.h"

namespace mvcap {
namespace {

constexpr int kSegments = 24;
constexpr int kRings = 61;
constexpr double kLength = 0.6, kRadius = 0.05;

// Both paths solve the same systems in double and differ only by rounding (of the base solves
// and the small dense systems): measured 1.4e-15 in the basis and 1.5e-14 m in positions on
// this 1466-vertex arm bent up to 69 degrees. The bounds leave about 1000x room for other
// compilers' rounding; a wrong correction (a missing term) is off by 1e-3 or more.
constexpr double kBasisTolerance = 1e-12;
constexpr double kPositionTolerance_m = 1e-11;
// With the float per-frame basis the two bases can round to neighbouring floats (6e-8
// relative) where they differ in the last double bits; the rotated differential coordinates
// (|d| about 1e-3 m here) carry that into the positions (measured: no such case, 1.4e-14 m).
constexpr double kFloatBasisPositionTolerance_m = 1e-7;

struct Scan {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
};

Scan MakeArmScan() {
  Scan s;
  testing::MakeCylinder(kLength, kRadius, kRings, kSegments, &s.V, &s.F);
  return s;
}

Eigen::MatrixX3d Positions(const Scan& scan, const std::vector<int>& markers) {
  Eigen::MatrixX3d P(static_cast<Eigen::Index>(markers.size()), 3);
  for (size_t k = 0; k < markers.size(); ++k) P.row(k) = scan.V.row(markers[k]);
  return P;
}

// The marker positions bent at the elbow (x = 0.3) by angle, radians.
Eigen::MatrixX3d Bent(const Eigen::MatrixX3d& P, double angle) {
  Eigen::MatrixX3d out(P.rows(), 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    out.row(i) = testing::BendAboutElbow(P.row(i).transpose(), 0.3, angle).transpose();
  return out;
}

// The edits the console makes: two pairs added, one deleted, one moved to another scan vertex.
std::vector<int> EditedMarkers(const std::vector<int>& base) {
  std::vector<int> edited = base;
  edited.push_back(15 * kSegments + 3);
  edited.push_back(45 * kSegments + 17);
  edited.erase(edited.begin() + 5);
  edited[2] = edited[2] + kSegments / 2 + 1;
  return edited;
}

GuidedDeformation::Options EditableOptions(bool float_basis) {
  GuidedDeformation::Options o;
  o.editable = true;
  o.float_basis = float_basis;
  return o;
}

void ExpectEditEqualsPrecompute(bool float_basis, double position_tolerance_m) {
  const Scan scan = MakeArmScan();
  const std::vector<int> base = testing::RingMarkers(kSegments, {0, 10, 20, 30, 40, 50, 60}, 4);
  const std::vector<int> edited = EditedMarkers(base);
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(edited.size()));
  weights[3] = 2.0;  // a weight change alone is a rank-one change of the position system
  std::string error;
  GuidedDeformation incremental, full;
  ASSERT_TRUE(incremental.Precompute(scan.V, scan.F, base, {}, Positions(scan, base),
                                     EditableOptions(float_basis), nullptr, &error))
      << error;
  GuidedDeformation::MarkerEditSummary es;
  ASSERT_TRUE(incremental.EditMarkers(edited, weights, Positions(scan, edited), &es, &error))
      << error;
  EXPECT_EQ(es.changed_vertices, 6) << es.BriefReport();  // 2 added, 1 gone, 1 moved (2), 1 weight
  ASSERT_TRUE(full.Precompute(scan.V, scan.F, edited, weights, Positions(scan, edited),
                              EditableOptions(float_basis), nullptr, &error))
      << error;
  EXPECT_LT((incremental.harmonic_basis() - full.harmonic_basis()).cwiseAbs().maxCoeff(),
            kBasisTolerance);
  ASSERT_EQ(incremental.marker_tree(), full.marker_tree());
  for (double angle : {0.0, 0.6, 1.2}) {
    const Eigen::MatrixX3d T = Bent(Positions(scan, edited), angle);
    Eigen::MatrixX3d Vi, Vf;
    ASSERT_TRUE(incremental.Solve(T, &Vi, nullptr, &error)) << error;
    ASSERT_TRUE(full.Solve(T, &Vf, nullptr, &error)) << error;
    EXPECT_LT((Vi - Vf).rowwise().norm().maxCoeff(), position_tolerance_m) << "angle " << angle;
  }
}

TEST(LowRankMarkerEdit, EditEqualsFullPrecompute) {
  ExpectEditEqualsPrecompute(/*float_basis=*/false, kPositionTolerance_m);
}

TEST(LowRankMarkerEdit, EditEqualsFullPrecomputeWithFloatBasis) {
  ExpectEditEqualsPrecompute(/*float_basis=*/true, kFloatBasisPositionTolerance_m);
}

TEST(LowRankMarkerEdit, EditingBackToTheBaseSetChangesNothing) {
  const Scan scan = MakeArmScan();
  const std::vector<int> base = testing::RingMarkers(kSegments, {0, 20, 40, 60}, 3);
  std::string error;
  GuidedDeformation gd;
  ASSERT_TRUE(gd.Precompute(scan.V, scan.F, base, {}, Positions(scan, base), EditableOptions(false),
                            nullptr, &error));
  const Eigen::MatrixXd H0 = gd.harmonic_basis();
  const std::vector<int> edited = EditedMarkers(base);
  ASSERT_TRUE(gd.EditMarkers(edited, {}, Positions(scan, edited), nullptr, &error)) << error;
  EXPECT_GT((gd.harmonic_basis().leftCols(4) - H0.leftCols(4)).cwiseAbs().maxCoeff(), 1e-3);
  GuidedDeformation::MarkerEditSummary es;
  ASSERT_TRUE(gd.EditMarkers(base, {}, Positions(scan, base), &es, &error)) << error;
  EXPECT_EQ(es.changed_vertices, 0);
  EXPECT_EQ(gd.harmonic_basis(), H0);
}

TEST(LowRankMarkerEdit, RefusedEditLeavesTheDeformationAsItWas) {
  const Scan scan = MakeArmScan();
  const std::vector<int> base = testing::RingMarkers(kSegments, {0, 20, 40, 60}, 3);
  GuidedDeformation::Options options = EditableOptions(false);
  options.max_edited_vertices = 3;
  std::string error;
  GuidedDeformation gd;
  ASSERT_TRUE(
      gd.Precompute(scan.V, scan.F, base, {}, Positions(scan, base), options, nullptr, &error));
  const Eigen::MatrixX3d T = Bent(Positions(scan, base), 0.8);
  Eigen::MatrixX3d before, after;
  ASSERT_TRUE(gd.Solve(T, &before, nullptr, &error));

  const std::vector<int> too_few(base.begin(), base.begin() + 3);
  EXPECT_FALSE(gd.EditMarkers(too_few, {}, Positions(scan, too_few), nullptr, &error));
  EXPECT_NE(error.find("at least 4 markers"), std::string::npos) << error;
  const std::vector<int> too_many = EditedMarkers(base);  // 5 changed vertices
  EXPECT_FALSE(gd.EditMarkers(too_many, {}, Positions(scan, too_many), nullptr, &error));
  EXPECT_NE(error.find("precompute again"), std::string::npos) << error;
  std::vector<int> duplicate = base;
  duplicate[1] = duplicate[0];
  EXPECT_FALSE(gd.EditMarkers(duplicate, {}, Positions(scan, duplicate), nullptr, &error));

  gd.Reset();
  ASSERT_TRUE(gd.Solve(T, &after, nullptr, &error));
  EXPECT_EQ(before, after);
  EXPECT_EQ(gd.num_markers(), static_cast<int>(base.size()));
}

TEST(LowRankMarkerEdit, NeedsAnEditablePrecompute) {
  const Scan scan = MakeArmScan();
  const std::vector<int> base = testing::RingMarkers(kSegments, {0, 20, 40, 60}, 3);
  std::string error;
  GuidedDeformation gd;
  ASSERT_TRUE(gd.Precompute(scan.V, scan.F, base, {}, Positions(scan, base), {}, nullptr, &error));
  EXPECT_THROW(gd.EditMarkers(base, {}, Positions(scan, base), nullptr, &error),
               std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
