// The registration of TRC markers with a scan (deform/trc_registration.h): marker roles from
// Vicon-style and this project's shared marker names; a synthetic trunk (a triaxial ellipsoid)
// with markers placed on its surface, moved into a TRC's axes by a seeded random rigid motion
// and noise, brought back onto it; refusals; and the shared Vicon file on the MakeHuman body.

#include "deform/trc_registration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <random>

#include "deform/scan_import.h"
#include "test_meshes.h"
#include "tests/support/sequenced_draws.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

TEST(FindTrcMarkerRoles, ReadsViconAndSuffixedNames) {
  const TrcMarkerRoles a = FindTrcMarkerRoles(
      {"LASI", "RASI", "LPSI", "RPSI", "C7", "T10", "STRN", "LHEE", "RTOE", "LANK", "LELB"});
  EXPECT_EQ(a.asis[0], 0);
  EXPECT_EQ(a.asis[1], 1);
  EXPECT_EQ(a.psis[0], 2);
  EXPECT_EQ(a.psis[1], 3);
  EXPECT_EQ(a.thorax, (std::vector<int>{4, 5, 6}));
  EXPECT_EQ(a.feet, (std::vector<int>{7, 8, 9}));
  const TrcMarkerRoles b =
      FindTrcMarkerRoles({"ASISr", "ASISl", "PSIS_l", "PSIS_r", "STERl", "CLAVm", "DELT"});
  EXPECT_EQ(b.asis[0], 1);
  EXPECT_EQ(b.asis[1], 0);
  EXPECT_EQ(b.psis[0], 2);
  EXPECT_EQ(b.psis[1], 3);
  EXPECT_EQ(b.thorax, (std::vector<int>{4, 5}));
  EXPECT_TRUE(b.feet.empty());
}

// A trunk: an ellipsoid 0.30 m wide (x), 0.20 m deep (y), 0.70 m tall, centred 1.0 m above the
// floor, front +y; the body's anatomy given (up +z, front +y, 1.7 m tall, metres).
constexpr double kHalfWidthM = 0.15, kHalfDepthM = 0.10, kHalfHeightM = 0.35, kCentreZM = 1.0;

TriMesh Trunk() {
  TriMesh m;
  testing::MakeIcosphere(1.0, 5, &m.V, &m.F);
  for (Eigen::Index v = 0; v < m.V.rows(); ++v)
    m.V.row(v) = Eigen::RowVector3d(kHalfWidthM * m.V(v, 0), kHalfDepthM * m.V(v, 1),
                                    kCentreZM + kHalfHeightM * m.V(v, 2));
  return m;
}

ScanAnatomy TrunkAnatomy() {
  ScanAnatomy a;
  a.up = Eigen::Vector3d::UnitZ();
  a.front = Eigen::Vector3d::UnitY();
  a.left = a.up.cross(a.front);  // -x
  a.floor_point = Eigen::Vector3d::Zero();
  a.height = 1.7;
  a.metres_per_unit = 1.0;
  return a;
}

// The ellipsoid's surface point in direction (x, y, z) from its centre.
Eigen::Vector3d OnTrunk(double x, double y, double z) {
  Eigen::Vector3d d(x / kHalfWidthM, y / kHalfDepthM, z / kHalfHeightM);
  const double s = 1.0 / d.norm();
  return Eigen::Vector3d(s * x, s * y, kCentreZM + s * z);
}

// Markers (names, world positions on the trunk): left is -x.
struct Markers {
  std::vector<std::string> names;
  Eigen::MatrixX3d P;
};

Markers TrunkMarkers() {
  Markers m;
  m.names = {"LASI", "RASI", "LPSI", "RPSI", "C7", "STRN", "T10", "box"};
  const std::vector<Eigen::Vector3d> p = {
      OnTrunk(-0.10, 0.08, -0.25), OnTrunk(0.10, 0.08, -0.25),    OnTrunk(-0.04, -0.10, -0.22),
      OnTrunk(0.04, -0.10, -0.22), OnTrunk(0.0, -0.05, 0.33),     OnTrunk(0.0, 0.10, 0.15),
      OnTrunk(0.0, -0.10, 0.05),   Eigen::Vector3d(0.6, 0.6, 1.0)};
  m.P.resize(p.size(), 3);
  for (size_t i = 0; i < p.size(); ++i) m.P.row(i) = p[i].transpose();
  return m;
}

// Marker noise 3 mm (seeded). Seven markers on a smooth trunk slide along it at little cost
// (the fit leaves 6.5-8 mm RMS to the trunk's vertices, 12 mm apart, and moves markers by up to
// 4.6 cm along the surface, measured over seeds 1-3); a marker on the trunk's wrong face (axes
// turned or mirrored) is 0.2 m (the trunk's depth) or more from its place. Within a quarter of
// the trunk's depth: the registration's axes and placement are right, its sliding bounded.
constexpr double kMarkerNoiseM = 0.003;
constexpr double kMarkerToleranceM = kHalfDepthM / 2;

TrcData InTrcAxes(const Markers& m, unsigned seed, Eigen::Isometry3d* trc_from_world) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, kMarkerNoiseM);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Quaterniond q = DrawUnitQuaternion([&] { return u(rng); });
  *trc_from_world = Eigen::Translation3d(DrawVector<3>([&] { return u(rng); })) * q;
  TrcData data;
  data.marker_names = m.names;
  Eigen::MatrixX3d P(m.P.rows(), 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    P.row(i) = (*trc_from_world * Eigen::Vector3d(m.P.row(i).transpose())).transpose() +
               DrawVector<3>([&] { return noise(rng); }).transpose();
  data.positions = {P};
  return data;
}

TEST(RegisterTrcToScan, BringsTurnedMarkersBackOntoTheTrunk) {
  const TriMesh trunk = Trunk();
  const Markers markers = TrunkMarkers();
  for (unsigned seed : {1u, 2u, 3u}) {
    Eigen::Isometry3d trc_from_world;
    const TrcData data = InTrcAxes(markers, seed, &trc_from_world);
    RegisteredTrc reg;
    TrcRegistrationSummary summary;
    std::string error;
    ASSERT_TRUE(RegisterTrcToScan(data, 0, trunk, TrunkAnatomy(), {}, &reg, &summary, &error))
        << error;
    std::printf("[ info ] seed %u: %s\n", seed, summary.BriefReport().c_str());
    EXPECT_EQ(summary.fitted_markers, 7) << seed;
    EXPECT_EQ(summary.feet_markers, 0) << seed;
    EXPECT_NE(summary.BriefReport().find("no foot markers"), std::string::npos);
    const Eigen::MatrixX3d world = reg.world_from_trc.Apply(data.positions[0]);
    const Eigen::MatrixX3d truth = reg.world_from_scan.Apply(markers.P);
    double worst = 0.0;
    for (int i = 0; i < 7; ++i) {
      worst = std::max(worst, (world.row(i) - truth.row(i)).norm());
      EXPECT_LT((world.row(i) - truth.row(i)).norm(), kMarkerToleranceM)
          << seed << " " << markers.names[i];
    }
    std::printf("[ info ] seed %u: worst marker %.4f m from its place\n", seed, worst);
    // The box's marker is 0.6 m away from the trunk: not on the body.
    ASSERT_EQ(summary.off_surface.size(), 1u) << seed;
    EXPECT_EQ(summary.off_surface[0], "box");
    EXPECT_FALSE(reg.on_surface[7]);
  }
}

TEST(RegisterTrcToScan, RefusesWithoutPelvisMarkersOrWithMirroredNames) {
  const TriMesh trunk = Trunk();
  Markers markers = TrunkMarkers();
  Eigen::Isometry3d trc_from_world;
  TrcData data = InTrcAxes(markers, 4, &trc_from_world);
  RegisteredTrc reg;
  std::string error;
  TrcData no_pelvis = data;
  no_pelvis.marker_names[2] = "P1";
  no_pelvis.marker_names[3] = "P2";
  EXPECT_FALSE(RegisterTrcToScan(no_pelvis, 0, trunk, TrunkAnatomy(), {}, &reg, nullptr, &error));
  EXPECT_NE(error.find("pelvis markers"), std::string::npos) << error;
  TrcData mirrored = data;
  for (auto& n : mirrored.marker_names)
    if (n.size() == 4 && (n[0] == 'L' || n[0] == 'R')) n[0] = n[0] == 'L' ? 'R' : 'L';
  EXPECT_FALSE(RegisterTrcToScan(mirrored, 0, trunk, TrunkAnatomy(), {}, &reg, nullptr, &error));
  EXPECT_NE(error.find("mirrored"), std::string::npos) << error;
  EXPECT_FALSE(RegisterTrcToScan(data, 1, trunk, TrunkAnatomy(), {}, &reg, nullptr, &error));
}

// The shared Vicon file (pelvis, thorax, one arm and a box; no feet) on the MakeHuman body: a
// different person from the scan, markers on the skin and 1-2 cm off it on their bases; the
// fitted pelvis and thorax markers within 3 cm RMS of the body's surface (measured 1.6 cm), the
// box's eight markers refused.
constexpr double kSharedFitRmsM = 0.03;

TEST(RegisterTrcToScan, RegistersTheSharedViconMarkersOnTheMakeHumanBody) {
  const std::string trc = std::string(MVCAP_SHARED_DATA_DIR) + "/markers/markers.trc";
  const std::string obj = std::string(MVCAP_SHARED_DATA_DIR) + "/body/makehuman/base.obj";
  if (!fs::exists(trc) || !fs::exists(obj))
    GTEST_SKIP() << "../shared/data (markers, MakeHuman) absent";
  TriMesh body;
  std::string note, error, warning;
  ASSERT_TRUE(ReadScanBody(obj, &body, &note, &error)) << error;
  ScanAnatomy anatomy;
  ASSERT_TRUE(FindScanAnatomy(body, {}, &anatomy, &error)) << error;
  TrcData data;
  TrcReadOptions ro;
  ro.allow_truncated = true;
  ASSERT_TRUE(ReadTrc(trc, ro, &data, &warning, &error)) << error;
  RegisteredTrc reg;
  TrcRegistrationSummary summary;
  ASSERT_TRUE(RegisterTrcToScan(data, 0, body, anatomy, {}, &reg, &summary, &error)) << error;
  std::printf("[ info ] %s\n", summary.BriefReport().c_str());
  EXPECT_EQ(summary.pelvis_markers, 4);
  EXPECT_EQ(summary.feet_markers, 0);
  EXPECT_LT(summary.fit_rms_m, kSharedFitRmsM);
  int box = 0;
  for (const std::string& n : summary.off_surface) box += n.rfind("boite", 0) == 0;
  EXPECT_EQ(box, 8);
}

}  // namespace
}  // namespace mvcap
