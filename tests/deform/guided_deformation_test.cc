#include "deform/guided_deformation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "deform/laplacian.h"
#include "tests/deform/test_meshes.h"
#include "tests/support/sequenced_draws.h"

namespace mvcap {
namespace {

using testing::MakeCylinder;
using testing::MakeIcosphere;

constexpr int kSegments = 24;
constexpr int kRings = 61;
constexpr double kLength = 0.6, kRadius = 0.05;

struct Arm {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  std::vector<int> markers;
  Eigen::MatrixX3d template_ref;  // template markers = scan marker positions
};

Arm MakeArm(int per_ring = 4) {
  Arm arm;
  MakeCylinder(kLength, kRadius, kRings, kSegments, &arm.V, &arm.F);
  arm.markers = testing::RingMarkers(kSegments, {0, 10, 20, 27, 30, 33, 40, 50, 60}, per_ring);
  arm.template_ref.resize(static_cast<Eigen::Index>(arm.markers.size()), 3);
  for (size_t k = 0; k < arm.markers.size(); ++k)
    arm.template_ref.row(k) = arm.V.row(arm.markers[k]);
  return arm;
}

// A smooth elbow: points rotate about the z axis through (0.3, 0, 0) by angle * s(x), s a
// smoothstep from 0 at x = 0.2 to 1 at x = 0.4 (a skinned template, not a hard kink).
Eigen::MatrixX3d Bent(const Eigen::MatrixX3d& P, double angle) {
  Eigen::MatrixX3d out(P.rows(), 3);
  const Eigen::Vector3d pivot(0.3, 0, 0);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const double u = std::clamp((P(i, 0) - 0.2) / 0.2, 0.0, 1.0);
    const double a = angle * u * u * (3 - 2 * u);
    out.row(i) =
        (pivot + Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) * (P.row(i).transpose() - pivot))
            .transpose();
  }
  return out;
}

TEST(CotangentLaplacian, RowsSumToZeroAndSymmetric) {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  MakeIcosphere(1.0, 3, &V, &F);
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(V, F);
  // Rounding of sums of O(1) weights.
  constexpr double kTolerance = 1e-12;
  EXPECT_LT((L * Eigen::VectorXd::Ones(V.rows())).cwiseAbs().maxCoeff(), kTolerance);
  EXPECT_LT((Eigen::SparseMatrix<double>(L.transpose()) - L).norm(), kTolerance);
  // On a sphere the cotangent Laplacian of the positions points along the normal.
  const Eigen::MatrixX3d D = L * V;
  double worst = 0;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    worst = std::max(worst, D.row(i).normalized().cross(V.row(i).normalized()).norm());
  EXPECT_LT(worst, 0.05);  // a 642-vertex icosphere is not exactly symmetric at the 12 poles
}

TEST(CotangentLaplacian, ClampsDegenerateAndObtuseTriangles) {
  // A quad split into two triangles, one a sliver, plus a zero-area triangle.
  Eigen::MatrixX3d V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 0.5, 1e-7, 0, 0.5, 1, 0, 2, 0, 0;
  Eigen::MatrixX3i F(3, 3);
  F << 0, 2, 3, 2, 1, 3, 0, 1, 4;  // 0 1 4 is collinear: zero area
  CotangentLaplacianStats stats;
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(V, F, &stats);
  EXPECT_EQ(stats.num_degenerate_triangles, 1);
  EXPECT_GE(stats.num_clamped_edges, 1);
  EXPECT_TRUE(Eigen::MatrixXd(L).allFinite());
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j)
      if (i != j) {
        EXPECT_LE(L.coeff(i, j), 0.0);
      }
}

TEST(GuidedDeformation, HarmonicBasisIsPartitionOfUnity) {
  const Arm arm = MakeArm();
  GuidedDeformation gd;
  std::string error;
  ASSERT_TRUE(gd.Precompute(arm.V, arm.F, arm.markers, {}, arm.template_ref, {}, nullptr, &error))
      << error;
  const Eigen::MatrixXd& H = gd.harmonic_basis();
  ASSERT_EQ(H.rows(), arm.V.rows());
  ASSERT_EQ(H.cols(), static_cast<Eigen::Index>(arm.markers.size()));
  // Rounding of the harmonic solve (condition of L_ff ~ 1e5, unit right-hand sides).
  constexpr double kTolerance = 1e-9;
  EXPECT_LT((H.rowwise().sum().array() - 1.0).abs().maxCoeff(), kTolerance);
  EXPECT_GT(H.minCoeff(), -kTolerance);  // maximum principle (non-negative weights)
  for (size_t k = 0; k < arm.markers.size(); ++k) EXPECT_EQ(H(arm.markers[k], k), 1.0);
  EXPECT_EQ(gd.marker_tree().rows(), static_cast<Eigen::Index>(arm.markers.size()) - 1);
}

TEST(GuidedDeformation, ReferenceFrameReturnsScanUnchanged) {
  const Arm arm = MakeArm();
  for (bool mixed_precision : {false, true}) {
    GuidedDeformation::Options options;
    options.mixed_precision = mixed_precision;
    GuidedDeformation gd;
    std::string error;
    GuidedDeformation::PrecomputeSummary ps;
    ASSERT_TRUE(
        gd.Precompute(arm.V, arm.F, arm.markers, {}, arm.template_ref, options, &ps, &error))
        << error;
    EXPECT_EQ(ps.mixed_precision, mixed_precision);
    Eigen::MatrixX3d V;
    GuidedDeformation::FrameSummary fs;
    ASSERT_TRUE(gd.Solve(arm.template_ref, &V, &fs, &error)) << error;
    const double scale = arm.V.cwiseAbs().maxCoeff();
    // Double rounding through a factor of condition ~1e8 (LᵀL).
    constexpr double kRelativeTolerance = 1e-9;
    EXPECT_LT((V - arm.V).cwiseAbs().maxCoeff() / scale, kRelativeTolerance)
        << "mixed_precision " << mixed_precision;
    EXPECT_EQ(fs.flipped_triangles, 0);
    EXPECT_NEAR(fs.volume_change, 0.0, 1e-9);
  }
}

TEST(GuidedDeformation, RigidMotionOfAllMarkersMovesScanRigidly) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  Eigen::MatrixX3d V0;
  Eigen::MatrixX3i F;
  MakeIcosphere(0.3, 3, &V0, &F);
  // 12 markers spread over the sphere, with template positions offset from the scan vertices
  // (a template that is not the scan) by a fixed 1 cm.
  std::vector<int> markers;
  for (int i = 0; i < 12; ++i) markers.push_back(i);
  Eigen::MatrixX3d template_ref(12, 3);
  for (int k = 0; k < 12; ++k) template_ref.row(k) = 1.03 * V0.row(markers[k]);
  for (int variant = 0; variant < 4; ++variant) {
    const bool preserve_volume = variant == 1, float_basis = variant == 2;
    const bool mixed_precision = variant != 3;
    GuidedDeformation::Options options;
    options.preserve_volume = preserve_volume;
    options.float_basis = float_basis;
    options.mixed_precision = mixed_precision;
    GuidedDeformation gd;
    std::string error;
    ASSERT_TRUE(gd.Precompute(V0, F, markers, {}, template_ref, options, nullptr, &error)) << error;
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::Quaterniond q = DrawUnitQuaternion([&] { return normal(rng); });
      const Eigen::Vector3d t = DrawVector<3>([&] { return normal(rng); });
      Eigen::MatrixX3d T =
          (template_ref * q.toRotationMatrix().transpose()).rowwise() + t.transpose();
      Eigen::MatrixX3d V;
      GuidedDeformation::FrameSummary fs;
      ASSERT_TRUE(gd.Solve(T, &V, &fs, &error)) << error;
      // Mixed precision: the rigidly moved predictor is the solution and the correction is
      // double rounding through the condition (~1e8) of LᵀL, relative to the ~1 m offsets.
      if (mixed_precision) {
        EXPECT_LT(fs.correction_max_m, 1e-8) << "variant " << variant;
      }
      const Eigen::MatrixX3d expected =
          (V0 * q.toRotationMatrix().transpose()).rowwise() + t.transpose();
      // The target: rigid to 1e-6 relative to the mesh size.
      constexpr double kRelativeTolerance = 1e-6;
      EXPECT_LT((V - expected).cwiseAbs().maxCoeff() / 0.3, kRelativeTolerance)
          << "trial " << trial << " preserve_volume " << preserve_volume << " float_basis "
          << float_basis << " mixed_precision " << mixed_precision;
      gd.Reset();
    }
  }
}

// A performer facing away from the reference pose: every marker's rotation is a 160 degree
// turn about z times an elbow bend of up to 60 degrees, so the markers' rotations from the
// reference straddle 180 degrees (w of both signs). The solve is equivariant: the result is the
// bent arm's, turned. Signs chosen by w >= 0 split the markers into opposite hemispheres and
// their harmonic blend collapsed (measured: a 30% volume loss on a whole body).
TEST(GuidedDeformation, WholeBodyTurnPastHalfATurnIsEquivariant) {
  const Arm arm = MakeArm();
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(160 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const double bend = 60 * M_PI / 180;
  for (bool given : {false, true}) {
    Eigen::MatrixX3d bent, turned;
    for (bool with_turn : {false, true}) {
      GuidedDeformation gd;
      std::string error;
      ASSERT_TRUE(
          gd.Precompute(arm.V, arm.F, arm.markers, {}, arm.template_ref, {}, nullptr, &error))
          << error;
      const Eigen::Matrix3d R = with_turn ? turn : Eigen::Matrix3d::Identity();
      const Eigen::MatrixX3d T = Bent(arm.template_ref, bend) * R.transpose();
      // The rotations a skinned template knows: the bend's at each marker, then the turn.
      Eigen::MatrixX4d q(T.rows(), 4);
      for (Eigen::Index k = 0; k < T.rows(); ++k) {
        const double u = std::clamp((arm.template_ref(k, 0) - 0.2) / 0.2, 0.0, 1.0);
        const Eigen::Quaterniond r(
            R * Eigen::AngleAxisd(bend * u * u * (3 - 2 * u), Eigen::Vector3d::UnitZ()));
        q.row(k) << r.w(), r.x(), r.y(), r.z();
      }
      Eigen::MatrixX3d V;
      GuidedDeformation::FrameSummary fs;
      ASSERT_TRUE(given ? gd.Solve(T, q, &V, &fs, &error) : gd.Solve(T, &V, &fs, &error)) << error;
      (with_turn ? turned : bent) = V;
    }
    // Rounding of the solve (1e-6 of the arm's size, as for rigid motions).
    constexpr double kRelativeTolerance = 1e-6;
    EXPECT_LT((turned - bent * turn.transpose()).cwiseAbs().maxCoeff() / kLength,
              kRelativeTolerance)
        << "given rotations " << given;
  }
}

TEST(GuidedDeformation, GivenRotationsOfARigidMotionMoveTheScanRigidly) {
  const Arm arm = MakeArm();
  GuidedDeformation gd;
  std::string error;
  ASSERT_TRUE(gd.Precompute(arm.V, arm.F, arm.markers, {}, arm.template_ref, {}, nullptr, &error))
      << error;
  const Eigen::Quaterniond r = Eigen::Quaterniond(0.3, -0.5, 0.7, 0.2).normalized();
  const Eigen::Vector3d t(0.4, -1.0, 2.0);
  const Eigen::MatrixX3d T =
      (arm.template_ref * r.toRotationMatrix().transpose()).rowwise() + t.transpose();
  Eigen::MatrixX4d q(T.rows(), 4);
  for (Eigen::Index k = 0; k < T.rows(); ++k) q.row(k) << r.w(), r.x(), r.y(), r.z();
  Eigen::MatrixX3d V;
  ASSERT_TRUE(gd.Solve(T, q, &V, nullptr, &error)) << error;
  const Eigen::MatrixX3d expected =
      (arm.V * r.toRotationMatrix().transpose()).rowwise() + t.transpose();
  constexpr double kRelativeTolerance = 1e-6;
  EXPECT_LT((V - expected).cwiseAbs().maxCoeff() / kLength, kRelativeTolerance);
  q(0, 0) = 5.0;  // not a unit quaternion
  EXPECT_FALSE(gd.Solve(T, q, &V, nullptr, &error));
  EXPECT_THROW(gd.Solve(T, q.topRows(3), &V, nullptr, &error), std::invalid_argument);
}

// Total triangle area of (V, F).
double SurfaceArea(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
  double area = 0.0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    area += 0.5 * (V.row(F(f, 1)) - V.row(F(f, 0))).cross(V.row(F(f, 2)) - V.row(F(f, 0))).norm();
  return area;
}

TEST(GuidedDeformation, BentArmKeepsShapeAndVolumeOptionRestoresVolume) {
  const Arm arm = MakeArm();
  for (bool preserve : {false, true}) {
    GuidedDeformation::Options options;
    options.preserve_volume = preserve;
    GuidedDeformation gd;
    std::string error;
    ASSERT_TRUE(
        gd.Precompute(arm.V, arm.F, arm.markers, {}, arm.template_ref, options, nullptr, &error))
        << error;
    Eigen::MatrixX3d V;
    GuidedDeformation::FrameSummary fs;
    const double angle = 100 * M_PI / 180;
    for (int step = 1; step <= 5; ++step)
      ASSERT_TRUE(gd.Solve(Bent(arm.template_ref, angle * step / 5), &V, &fs, &error)) << error;
    EXPECT_EQ(fs.flipped_triangles, 0);
    // Far from the elbow the arm is rigid: the wrist end follows the rigidly bent cylinder.
    const Eigen::MatrixX3d expected = Bent(arm.V, angle);
    const int tip = (kRings - 1) * kSegments;
    EXPECT_LT((V.row(tip) - expected.row(tip)).norm(), 0.1 * kRadius);
    if (preserve) {
      EXPECT_LT(std::abs(fs.volume_change), 2e-3);
    } else {
      EXPECT_LT(std::abs(fs.volume_change), 0.10);  // a 100 degree bend loses some volume
    }
    std::printf("[ info ] bend 100 deg, preserve_volume=%d: %s\n", preserve,
                fs.BriefReport().c_str());
  }
}

// Markers on two rings only (x = 0.1 and 0.5, either side of the elbow at 0.3), with the
// vertices of x in 0.05..0.15 and 0.45..0.55 in the rotation regions of the first marker of each.
struct RegionArm {
  Arm arm;
  std::vector<int> regions;
};
RegionArm MakeRegionArm() {
  RegionArm r;
  MakeCylinder(kLength, kRadius, kRings, kSegments, &r.arm.V, &r.arm.F);
  r.arm.markers = testing::RingMarkers(kSegments, {0, 10, 50, 60}, 4);
  r.arm.template_ref.resize(static_cast<Eigen::Index>(r.arm.markers.size()), 3);
  for (size_t k = 0; k < r.arm.markers.size(); ++k)
    r.arm.template_ref.row(static_cast<Eigen::Index>(k)) = r.arm.V.row(r.arm.markers[k]);
  r.regions.assign(static_cast<size_t>(r.arm.V.rows()), -1);
  for (Eigen::Index v = 0; v < r.arm.V.rows(); ++v) {
    const double x = r.arm.V(v, 0);
    if (x > 0.05 - 1e-9 && x < 0.15 + 1e-9) r.regions[static_cast<size_t>(v)] = 4;
    if (x > 0.45 - 1e-9 && x < 0.55 + 1e-9) r.regions[static_cast<size_t>(v)] = 8;
  }
  return r;
}

TEST(GuidedDeformation, RotationRegionsTakeTheirMarkersRotationExactly) {
  const RegionArm r = MakeRegionArm();
  GuidedDeformation::Options options;
  options.rotation_regions = &r.regions;
  GuidedDeformation gd;
  std::string error;
  ASSERT_TRUE(gd.Precompute(r.arm.V, r.arm.F, r.arm.markers, {}, r.arm.template_ref, options,
                            nullptr, &error))
      << error;
  const Eigen::MatrixXd& H = gd.harmonic_basis();
  int in_regions = 0;
  for (Eigen::Index v = 0; v < H.rows(); ++v) {
    const int k = r.regions[static_cast<size_t>(v)];
    if (k < 0 || std::find(r.arm.markers.begin(), r.arm.markers.end(), v) != r.arm.markers.end())
      continue;
    ++in_regions;
    Eigen::RowVectorXd unit = Eigen::RowVectorXd::Zero(H.cols());
    unit[k] = 1.0;
    EXPECT_EQ(H.row(v), unit) << "vertex " << v;
  }
  EXPECT_GT(in_regions, 0);
  // Outside the regions the basis still sums to one (the rotations blend, they do not shrink).
  EXPECT_LT((H.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-9);
}

TEST(GuidedDeformation, RotationRegionsRejectMismatchedSizesAndEdits) {
  const RegionArm r = MakeRegionArm();
  GuidedDeformation::Options options;
  std::vector<int> short_regions(10, -1);
  options.rotation_regions = &short_regions;
  GuidedDeformation gd;
  std::string error;
  EXPECT_THROW(gd.Precompute(r.arm.V, r.arm.F, r.arm.markers, {}, r.arm.template_ref, options,
                             nullptr, &error),
               std::invalid_argument);
  std::vector<int> bad = r.regions;
  bad[100] = static_cast<int>(r.arm.markers.size());
  options.rotation_regions = &bad;
  EXPECT_THROW(gd.Precompute(r.arm.V, r.arm.F, r.arm.markers, {}, r.arm.template_ref, options,
                             nullptr, &error),
               std::invalid_argument);
  options.rotation_regions = &r.regions;
  options.editable = true;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

// A rigid motion of every marker: the rigidity rounds fit that rotation at every vertex, so the
// scan still moves rigidly, to the rounding of the position solve (measured 1.5e-9 m for this
// motion of about 1 m; kRoundingM allows a factor 7).
TEST(GuidedDeformation, LocalRigidityRoundsKeepRigidMotionsExact) {
  const Arm arm = MakeArm();
  GuidedDeformation::Options options;
  options.local_rigidity_rounds = 2;
  GuidedDeformation gd;
  std::string error;
  ASSERT_TRUE(
      gd.Precompute(arm.V, arm.F, arm.markers, {}, arm.template_ref, options, nullptr, &error))
      << error;
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::RowVector3d t(0.3, -0.2, 1.1);
  Eigen::MatrixX3d V;
  GuidedDeformation::FrameSummary fs;
  ASSERT_TRUE(gd.Solve((arm.template_ref * R.transpose()).rowwise() + t, &V, &fs, &error)) << error;
  const Eigen::MatrixX3d expected = (arm.V * R.transpose()).rowwise() + t;
  constexpr double kRoundingM = 1e-8;
  EXPECT_LT((V - expected).cwiseAbs().maxCoeff(), kRoundingM);
}

// Two rings of markers 0.4 m apart bent 100 degrees about the elbow between them: the rotations
// blend over the whole 0.4 m, and the rotated differential coordinates lose area and volume
// there (16% and 19%). Every further rigidity round takes the surface closer to its rest
// metric: each loses less than the one before, and 10 rounds keep the area within a quarter of
// the loss without them (measured 2.8% against 16.4%).
TEST(GuidedDeformation, LocalRigidityRoundsHoldTheBentArmsAreaAndVolume) {
  const RegionArm r = MakeRegionArm();
  double loss[11] = {}, area_loss[11] = {};
  for (int rounds : {0, 1, 3, 10}) {
    GuidedDeformation::Options options;
    options.local_rigidity_rounds = rounds;
    GuidedDeformation gd;
    std::string error;
    ASSERT_TRUE(gd.Precompute(r.arm.V, r.arm.F, r.arm.markers, {}, r.arm.template_ref, options,
                              nullptr, &error))
        << error;
    Eigen::MatrixX3d V;
    GuidedDeformation::FrameSummary fs;
    const double angle = 100 * M_PI / 180;
    for (int step = 1; step <= 5; ++step)
      ASSERT_TRUE(gd.Solve(Bent(r.arm.template_ref, angle * step / 5), &V, &fs, &error)) << error;
    EXPECT_EQ(fs.flipped_triangles, 0) << rounds << " rounds";
    loss[rounds] = std::abs(fs.volume_change);
    area_loss[rounds] = std::abs(SurfaceArea(V, r.arm.F) / SurfaceArea(r.arm.V, r.arm.F) - 1.0);
    std::printf("[ info ] two rings bent 100 deg, %d rigidity rounds: area %+.2f%%, %s\n", rounds,
                100 * (SurfaceArea(V, r.arm.F) / SurfaceArea(r.arm.V, r.arm.F) - 1.0),
                fs.BriefReport().c_str());
  }
  EXPECT_LT(loss[1], loss[0]);
  EXPECT_LT(loss[3], loss[1]);
  EXPECT_LT(loss[10], loss[3]);
  EXPECT_LT(area_loss[1], area_loss[0]);
  EXPECT_LT(area_loss[3], area_loss[1]);
  EXPECT_LT(area_loss[10], 0.25 * area_loss[0]);
}

// Twisting the wrist end by 270 degrees about the arm axis in 10 degree steps, with no markers
// inside the twisting part (x in 0.2..0.4): without re-referencing the wrist markers' quaternions
// pass w = 0 and the harmonic interpolation between them and the identity at x = 0.2 goes
// through (near) zero, so the middle collapses to a point (candy wrapper). With it, rotations stay
// between markers below the threshold from the (re-set) reference. Laplacian editing still thins a
// cylinder twisted between markers 0.2 m apart (to about half the radius at 180 degrees without any
// re-referencing), so this checks the collapse is avoided, not that the radius is kept.
TEST(GuidedDeformation, RereferencingAvoidsCandyWrapperCollapse) {
  Arm arm;
  MakeCylinder(kLength, kRadius, kRings, kSegments, &arm.V, &arm.F);
  arm.markers = testing::RingMarkers(kSegments, {0, 10, 20, 40, 50, 60}, 4);
  arm.template_ref.resize(static_cast<Eigen::Index>(arm.markers.size()), 3);
  for (size_t k = 0; k < arm.markers.size(); ++k)
    arm.template_ref.row(k) = arm.V.row(arm.markers[k]);
  auto twisted = [&](const Eigen::MatrixX3d& P, double angle) {
    Eigen::MatrixX3d out(P.rows(), 3);
    for (Eigen::Index i = 0; i < P.rows(); ++i) {
      const double a = angle * std::clamp((P(i, 0) - 0.2) / 0.2, 0.0, 1.0);
      out.row(i) =
          (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()) * P.row(i).transpose()).transpose();
    }
    return out;
  };
  double min_radius[2];
  int rereferenced = 0;
  for (int use : {0, 1}) {
    GuidedDeformation::Options options;
    options.rereference = use;
    // The fold-over repair would smooth the collapsed middle open: measure the method alone.
    options.repair_flips = false;
    GuidedDeformation gd;
    std::string error;
    ASSERT_TRUE(
        gd.Precompute(arm.V, arm.F, arm.markers, {}, arm.template_ref, options, nullptr, &error))
        << error;
    Eigen::MatrixX3d V;
    min_radius[use] = kRadius;
    for (int step = 1; step <= 27; ++step) {
      GuidedDeformation::FrameSummary fs;
      ASSERT_TRUE(gd.Solve(twisted(arm.template_ref, 1.5 * M_PI * step / 27), &V, &fs, &error));
      if (use) {
        rereferenced += fs.rereferenced;
        EXPECT_LT(fs.max_relative_rotation_deg, options.rereference_angle_deg) << "step " << step;
      }
    }
    for (int r = 0; r < kRings; ++r)
      for (int s = 0; s < kSegments; ++s)
        min_radius[use] = std::min(min_radius[use], V.row(r * kSegments + s).tail<2>().norm());
  }
  EXPECT_GT(rereferenced, 0);
  EXPECT_LT(min_radius[0], 0.05 * kRadius);  // collapsed
  EXPECT_GT(min_radius[1], 3 * min_radius[0]);
  std::printf("[ info ] 270 deg twist: min radius %.4f m without, %.4f m with re-referencing\n",
              min_radius[0], min_radius[1]);
}

TEST(GuidedDeformation, RejectsBadInput) {
  const Arm arm = MakeArm();
  GuidedDeformation gd;
  std::string error;
  // Fewer than 4 markers.
  std::vector<int> few = {0, 1, 2};
  EXPECT_FALSE(
      gd.Precompute(arm.V, arm.F, few, {}, arm.template_ref.topRows(3), {}, nullptr, &error));
  EXPECT_NE(error.find("at least 4"), std::string::npos) << error;
  // Duplicate scan vertex.
  std::vector<int> dup = arm.markers;
  dup[1] = dup[0];
  EXPECT_FALSE(gd.Precompute(arm.V, arm.F, dup, {}, arm.template_ref, {}, nullptr, &error));
  EXPECT_NE(error.find("duplicate"), std::string::npos) << error;
  // Out of range: a broken contract.
  std::vector<int> bad = arm.markers;
  bad[0] = static_cast<int>(arm.V.rows());
  EXPECT_THROW(gd.Precompute(arm.V, arm.F, bad, {}, arm.template_ref, {}, nullptr, &error),
               std::invalid_argument);
  // NaN coordinates.
  Eigen::MatrixX3d nan = arm.V;
  nan(5, 1) = std::nan("");
  EXPECT_FALSE(gd.Precompute(nan, arm.F, arm.markers, {}, arm.template_ref, {}, nullptr, &error));
  EXPECT_NE(error.find("non-finite"), std::string::npos) << error;
  // A second component without markers.
  Eigen::MatrixX3d V2(arm.V.rows() * 2, 3);
  V2 << arm.V, (arm.V.rowwise() + Eigen::RowVector3d(0, 1, 0));
  Eigen::MatrixX3i F2(arm.F.rows() * 2, 3);
  F2 << arm.F, (arm.F.array() + static_cast<int>(arm.V.rows())).matrix();
  EXPECT_FALSE(gd.Precompute(V2, F2, arm.markers, {}, arm.template_ref, {}, nullptr, &error));
  EXPECT_NE(error.find("component 1"), std::string::npos) << error;
  // Non-manifold: a third triangle on an edge.
  Eigen::MatrixX3d V3(arm.V.rows() + 1, 3);
  V3 << arm.V, Eigen::RowVector3d(0.1, 0.2, 0.3);
  Eigen::MatrixX3i F3(arm.F.rows() + 1, 3);
  F3 << arm.F, Eigen::RowVector3i(arm.F(0, 0), arm.F(0, 1), static_cast<int>(arm.V.rows()));
  EXPECT_FALSE(gd.Precompute(V3, F3, arm.markers, {}, arm.template_ref, {}, nullptr, &error));
  EXPECT_NE(error.find("non-manifold"), std::string::npos) << error;
  // Solve on NaN template markers fails cleanly.
  ASSERT_TRUE(gd.Precompute(arm.V, arm.F, arm.markers, {}, arm.template_ref, {}, nullptr, &error));
  Eigen::MatrixX3d T = arm.template_ref, V;
  T(2, 2) = std::nan("");
  EXPECT_FALSE(gd.Solve(T, &V, nullptr, &error));
  EXPECT_THROW(gd.Solve(T.topRows(4), &V, nullptr, &error), std::invalid_argument);
}

TEST(GuidedDeformation, SummariesNameHowTheyEnded) {
  using PT = GuidedDeformation::PrecomputeTermination;
  using ST = GuidedDeformation::SolveTermination;
  const Arm arm = MakeArm();
  GuidedDeformation gd;
  GuidedDeformation::PrecomputeSummary ps;
  EXPECT_EQ(ps.termination, PT::kNotRun);
  std::string error;
  const std::vector<int> few = {0, 1, 2};
  EXPECT_FALSE(gd.Precompute(arm.V, arm.F, few, {}, arm.template_ref.topRows(3), {}, &ps, &error));
  EXPECT_EQ(ps.termination, PT::kInvalidInput);
  EXPECT_FALSE(ps.success);
  EXPECT_NE(ps.BriefReport().find("invalid input"), std::string::npos) << ps.BriefReport();
  // Markers on one line give no rotations.
  Eigen::MatrixX3d line = arm.template_ref;
  for (Eigen::Index k = 0; k < line.rows(); ++k) line.row(k) = Eigen::RowVector3d(0.01 * k, 0, 0);
  EXPECT_FALSE(gd.Precompute(arm.V, arm.F, arm.markers, {}, line, {}, &ps, &error));
  EXPECT_EQ(ps.termination, PT::kCollinearMarkers) << error;
  ASSERT_TRUE(gd.Precompute(arm.V, arm.F, arm.markers, {}, arm.template_ref, {}, &ps, &error));
  EXPECT_EQ(ps.termination, PT::kReady);
  EXPECT_TRUE(ps.success);
  GuidedDeformation::FrameSummary fs;
  EXPECT_EQ(fs.termination, ST::kNotRun);
  Eigen::MatrixX3d V, T = arm.template_ref;
  ASSERT_TRUE(gd.Solve(T, &V, &fs, &error));
  EXPECT_EQ(fs.termination, ST::kSolved);
  EXPECT_NE(fs.BriefReport().find("solved"), std::string::npos) << fs.BriefReport();
  T(1, 0) = std::nan("");
  EXPECT_FALSE(gd.Solve(T, &V, &fs, &error));
  EXPECT_EQ(fs.termination, ST::kInvalidInput);
  EXPECT_FALSE(fs.success);
}

TEST(GuidedDeformation, MultiComponentScanWithMarkersOnEach) {
  const Arm arm = MakeArm();
  Eigen::MatrixX3d V2(arm.V.rows() * 2, 3);
  V2 << arm.V, (arm.V.rowwise() + Eigen::RowVector3d(0, 0.5, 0));
  Eigen::MatrixX3i F2(arm.F.rows() * 2, 3);
  F2 << arm.F, (arm.F.array() + static_cast<int>(arm.V.rows())).matrix();
  std::vector<int> markers = arm.markers;
  for (int m : arm.markers) markers.push_back(m + static_cast<int>(arm.V.rows()));
  Eigen::MatrixX3d T(markers.size(), 3);
  for (size_t k = 0; k < markers.size(); ++k) T.row(k) = V2.row(markers[k]);
  GuidedDeformation gd;
  std::string error;
  GuidedDeformation::PrecomputeSummary ps;
  ASSERT_TRUE(gd.Precompute(V2, F2, markers, {}, T, {}, &ps, &error)) << error;
  EXPECT_EQ(ps.num_components, 2);
  Eigen::MatrixX3d V;
  ASSERT_TRUE(gd.Solve(T.rowwise() + Eigen::RowVector3d(1, 2, 3), &V, nullptr, &error));
  EXPECT_LT((V - (V2.rowwise() + Eigen::RowVector3d(1, 2, 3))).cwiseAbs().maxCoeff(), 1e-6);
}

}  // namespace
}  // namespace mvcap
