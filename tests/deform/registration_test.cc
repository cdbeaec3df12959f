// Registration of a scan that was not made for the skeleton: the scan's anatomy (up, front,
// left, units) under random rotations and unit changes, refusal of contradicting axes, joint
// name matching and the rest-pose fit of a BVH skeleton into the scan.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "deform/bvh.h"
#include "deform/bvh_registration.h"
#include "deform/joint_names.h"
#include "deform/markers.h"
#include "deform/scan_anatomy.h"
#include "deform/scan_import.h"
#include "deform/skeleton.h"
#include "tests/support/sequenced_draws.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

std::string SharedData(const std::string& rel) {
  return std::string(MVCAP_SHARED_DATA_DIR) + "/" + rel;
}

// MakeHuman's base mesh as shipped: decimetres, y up, facing +z (so left is +x), A-pose.
bool LoadMakeHuman(TriMesh* mesh) {
  const std::string path = SharedData("body/makehuman/base.obj");
  if (!fs::exists(path)) return false;
  std::string note, error;
  EXPECT_TRUE(ReadScanBody(path, mesh, &note, &error)) << error;
  return true;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

// The anatomical axes are found from surface samples of a body that leans and stands in an
// A-pose; 10 degrees is a wrong-axis detector (a wrong axis is 90 or 180 degrees off), not an
// accuracy claim.
constexpr double kAxisToleranceDeg = 10.0;

TEST(ScanImport, DropsMakeHumanHelperGeometry) {
  TriMesh body;
  if (!LoadMakeHuman(&body)) GTEST_SKIP() << "../shared/data/body/makehuman absent";
  // The shared data's README: 13,380 body vertices of 19,158.
  EXPECT_EQ(body.V.rows(), 13380);
}

TEST(ScanAnatomy, FindsUpFrontLeftAndUnitsUnderRandomRotations) {
  TriMesh body;
  if (!LoadMakeHuman(&body)) GTEST_SKIP() << "../shared/data/body/makehuman absent";
  std::mt19937 rng(13);
  std::normal_distribution<double> n01;
  const struct {
    const char* unit;
    double from_dm;
  } units[] = {{"dm", 1.0}, {"m", 0.1}, {"cm", 10.0}};
  int trials = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const Eigen::Quaterniond q =
        trial == 0 ? Eigen::Quaterniond::Identity() : DrawUnitQuaternion([&] { return n01(rng); });
    const auto& u = units[trial % 3];
    TriMesh scan = body;
    scan.V = (u.from_dm * body.V * q.toRotationMatrix().transpose()).rowwise() +
             DrawVector<3>([&] { return n01(rng); }).transpose() * u.from_dm;
    ScanAnatomy anatomy;
    std::string error;
    ASSERT_TRUE(FindScanAnatomy(scan, {}, &anatomy, &error)) << "trial " << trial << ": " << error;
    EXPECT_LT(AngleDeg(anatomy.up, q * Eigen::Vector3d::UnitY()), kAxisToleranceDeg) << trial;
    EXPECT_LT(AngleDeg(anatomy.front, q * Eigen::Vector3d::UnitZ()), kAxisToleranceDeg) << trial;
    EXPECT_LT(AngleDeg(anatomy.left, q * Eigen::Vector3d::UnitX()), kAxisToleranceDeg) << trial;
    EXPECT_EQ(anatomy.units, u.unit) << trial << ": " << anatomy.units_reason;
    std::printf("[ info ] trial %d (%s): %s\n", trial, u.unit, anatomy.BriefReport().c_str());
    ++trials;
  }
  EXPECT_EQ(trials, 12);
}

TEST(ScanAnatomy, RefusesContradictingAxesAndAcceptsTheRightOnes) {
  TriMesh body;
  if (!LoadMakeHuman(&body)) GTEST_SKIP() << "../shared/data/body/makehuman absent";
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::Quaterniond q = DrawUnitQuaternion([&] { return n01(rng); });
    TriMesh scan = body;
    scan.V = body.V * q.toRotationMatrix().transpose();
    const Eigen::Vector3d up = q * Eigen::Vector3d::UnitY(), front = q * Eigen::Vector3d::UnitZ(),
                          left = q * Eigen::Vector3d::UnitX();
    ScanAnatomy anatomy;
    std::string error;
    for (const Eigen::Vector3d& wrong : {Eigen::Vector3d(-up), left, front}) {
      ScanAnatomyOptions options;
      options.given_up = wrong;
      EXPECT_FALSE(FindScanAnatomy(scan, options, &anatomy, &error)) << trial;
      EXPECT_NE(error.find("contradicts"), std::string::npos) << error;
    }
    for (const Eigen::Vector3d& wrong : {Eigen::Vector3d(-front), left}) {
      ScanAnatomyOptions options;
      options.given_up = up;
      options.given_front = wrong;
      EXPECT_FALSE(FindScanAnatomy(scan, options, &anatomy, &error)) << trial;
      EXPECT_NE(error.find("contradicts"), std::string::npos) << error;
    }
    ScanAnatomyOptions right;
    right.given_up = up;
    right.given_front = front;
    ASSERT_TRUE(FindScanAnatomy(scan, right, &anatomy, &error)) << error;
    EXPECT_LT(AngleDeg(anatomy.left, left), 1e-6);
  }
}

TEST(JointNames, MatchesCmuDazAndMixamoNames) {
  const std::vector<std::string> cmu = {
      "Hips",  "LHipJoint",  "LeftHip",      "LeftKnee",  "LeftAnkle", "LeftToe", "lowerback",
      "Chest", "LeftCollar", "LeftShoulder", "LeftElbow", "LeftWrist", "lhand"};
  const std::vector<int> cmu_parents = {-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 10, 11};
  const auto m = MatchStandardJoints(cmu, cmu_parents);
  EXPECT_EQ(m[int(StandardJoint::kPelvis)], 0);
  EXPECT_EQ(m[int(StandardJoint::kLeftHip)], 2);
  EXPECT_EQ(m[int(StandardJoint::kLeftToe)], 5);
  EXPECT_EQ(m[int(StandardJoint::kLeftShoulder)], 9);
  EXPECT_EQ(m[int(StandardJoint::kLeftWrist)], 11);
  EXPECT_EQ(m[int(StandardJoint::kRightHip)], -1);
  const std::vector<std::string> daz = {"hip",   "abdomen", "rShldr", "rForeArm",
                                        "rHand", "lThigh",  "lShin",  "lFoot"};
  const auto d = MatchStandardJoints(daz, {-1, 0, 1, 2, 3, 0, 5, 6});
  EXPECT_EQ(d[int(StandardJoint::kRightShoulder)], 2);
  EXPECT_EQ(d[int(StandardJoint::kRightElbow)], 3);
  EXPECT_EQ(d[int(StandardJoint::kRightWrist)], 4);
  EXPECT_EQ(d[int(StandardJoint::kLeftHip)], 5);
  EXPECT_EQ(d[int(StandardJoint::kLeftAnkle)], 7);
  const auto x = MatchStandardJoints(
      {"mixamorig:Hips", "mixamorig:LeftShoulder", "mixamorig:LeftArm"}, {-1, 0, 1});
  EXPECT_EQ(x[int(StandardJoint::kLeftShoulder)], 2);
}

// The centroid of a MakeHuman bone's head or tail vertex group (default.mhskel over the full
// base.obj), in base.obj coordinates: MakeHuman's own joint there. The files are read once.
Eigen::Vector3d MakeHumanBoneEnd(const std::string& bone, const std::string& end) {
  static const std::vector<Eigen::Vector3d> V = [] {
    std::vector<Eigen::Vector3d> v_all;
    std::ifstream obj(SharedData("body/makehuman/base.obj"));
    std::string line;
    while (std::getline(obj, line))
      if (line.rfind("v ", 0) == 0) {
        Eigen::Vector3d v;
        std::sscanf(line.c_str(), "v %lf %lf %lf", &v.x(), &v.y(), &v.z());
        v_all.push_back(v);
      }
    return v_all;
  }();
  static const nlohmann::json skel = [] {
    nlohmann::json j;
    std::ifstream(SharedData("body/makehuman/default.mhskel")) >> j;
    return j;
  }();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  const auto& group = skel["joints"][skel["bones"][bone][end].get<std::string>()];
  for (int v : group) sum += V[v];
  return Eigen::Vector3d(sum / double(group.size()));
}

// MakeHuman's own joints for the standard limb joints, in base.obj coordinates.
std::map<int, Eigen::Vector3d> MakeHumanJoints() {
  auto head_of = [](const std::string& bone) { return MakeHumanBoneEnd(bone, "head"); };
  using S = StandardJoint;
  std::map<int, Eigen::Vector3d> out;
  for (auto [side, l, r] : {std::tuple{".L", 0, 0}, std::tuple{".R", 3, 4}}) {
    const std::string s = side;
    out[int(S::kLeftShoulder) + l] = head_of("upperarm01" + s);
    out[int(S::kLeftElbow) + l] = head_of("lowerarm01" + s);
    out[int(S::kLeftWrist) + l] = head_of("wrist" + s);
    out[int(S::kLeftHip) + r] = head_of("upperleg01" + s);
    out[int(S::kLeftKnee) + r] = head_of("lowerleg01" + s);
    out[int(S::kLeftAnkle) + r] = head_of("foot" + s);
  }
  return out;
}

// A wrong rest pose (a T-pose arm on an A-pose body, 45 degrees at the shoulder) puts the
// elbow about 0.2 m and the wrist about 0.35 m off. A skeleton's joint centres and MakeHuman's
// follow different conventions: CMU's hips are about 0.08 m narrower than MakeHuman's, and
// the split of a straight limb into upper and lower bone follows the BVH's proportions; so any
// one joint within 0.14 m, the median within 0.08 m (measured: 0.072 m for 94_01, whose
// skeleton is the least like MakeHuman's; 0.05-0.06 m for the others).
constexpr double kJointToleranceM = 0.14;
constexpr double kMedianJointToleranceM = 0.08;

TEST(BvhRegistration, PosesCmuSkeletonsIntoTheMakeHumanBody) {
  TriMesh body;
  if (!LoadMakeHuman(&body)) GTEST_SKIP() << "../shared/data/body/makehuman absent";
  const auto truth = MakeHumanJoints();
  for (const char* file :
       {"cmu_94_01_indian_dance.bvh", "cmu_01_01_hop_fairmotion.bvh", "cmu_14_19.bvh"}) {
    BvhMotion motion;
    std::string error;
    ASSERT_TRUE(ReadBvh(SharedData(std::string("mocap/") + file), &motion, &error)) << error;
    ScanAnatomy anatomy;
    ASSERT_TRUE(FindScanAnatomy(body, {}, &anatomy, &error)) << error;
    RegisteredBvh reg;
    BvhRegistrationSummary summary;
    ASSERT_TRUE(RegisterBvhToScan(motion, 0, body, anatomy, {}, &reg, &summary, &error)) << error;
    std::printf("[ info ] %s: %s\n", file, summary.BriefReport().c_str());
    const Eigen::MatrixX3d P =
        BvhJointPositions(reg.motion, reg.reference_frame, reg.template_options);
    std::vector<std::string> names;
    std::vector<int> parents;
    for (const auto& j : motion.joints) names.push_back(j.name), parents.push_back(j.parent);
    const std::vector<int> match = MatchStandardJoints(names, parents);
    std::vector<double> misses;
    for (const auto& [joint, where] : truth) {
      ASSERT_GE(match[joint], 0) << file << " " << StandardJointName(joint);
      const Eigen::Vector3d expected =
          reg.world_from_scan.scale * (reg.world_from_scan.R * where) + reg.world_from_scan.t;
      const double miss = (P.row(match[joint]).transpose() - expected).norm();
      // The miss along the body's left, front and up (world: z up).
      const Eigen::Vector3d off = P.row(match[joint]).transpose() - expected;
      const Eigen::Vector3d left = Eigen::Vector3d::UnitZ().cross(reg.front_world);
      std::printf("[ info ]   %-14s %.3f m (left %+.3f, front %+.3f, up %+.3f)\n",
                  StandardJointName(joint).c_str(), miss, off.dot(left), off.dot(reg.front_world),
                  off.z());
      EXPECT_LT(miss, kJointToleranceM) << file << " " << StandardJointName(joint);
      misses.push_back(miss);
    }
    std::nth_element(misses.begin(), misses.begin() + misses.size() / 2, misses.end());
    EXPECT_LT(misses[misses.size() / 2], kMedianJointToleranceM) << file;
    // The motion's own frames are kept: frame 0 on the scaled skeleton differs from the fitted
    // reference only by the fit.
    EXPECT_EQ(reg.motion.num_frames(), motion.num_frames() + 1);
    // Off the hands' chains: both wrists and, below them, exactly the joints held at rest.
    ASSERT_EQ(reg.off_hand_chain.size(), motion.joints.size()) << file;
    int held = 0;
    for (StandardJoint w : {StandardJoint::kLeftWrist, StandardJoint::kRightWrist}) {
      const int wrist = match[static_cast<int>(w)];
      EXPECT_TRUE(reg.off_hand_chain[wrist]) << file;
      for (size_t j = 0; j < motion.joints.size(); ++j)
        if (static_cast<int>(j) != wrist && reg.off_hand_chain[j] && !motion.joints[j].end_site)
          for (int a = parents[j]; a >= 0; a = parents[a]) held += a == wrist;
    }
    EXPECT_EQ(held, summary.rigid_hand_joints) << file;
  }
}

// MakeHuman's hand direction (wrist to the middle finger's tip) in base.obj coordinates.
Eigen::Vector3d MakeHumanHandDirection(const std::string& side) {
  return (MakeHumanBoneEnd("finger3-3" + side, "tail") - MakeHumanBoneEnd("wrist" + side, "head"))
      .normalized();
}

// With hands_from_sections each registered hand (wrist to the longest finger's end at the
// reference frame) points along the scan's hand, closer than the BVH's hand angle to its
// forearm leaves it. Measured on 94_01: 18.2-18.6 deg from MakeHuman's wrist-to-middle-finger
// line without, 5.6-7.3 deg with (the hand sections' centroid is pulled towards the thumb);
// the tolerance is about twice that.
constexpr double kHandDirectionToleranceDeg = 12.0;

TEST(BvhRegistration, TurnsTheHandsOntoTheScansHands) {
  TriMesh body;
  if (!LoadMakeHuman(&body)) GTEST_SKIP() << "../shared/data/body/makehuman absent";
  BvhMotion motion;
  std::string error;
  ASSERT_TRUE(ReadBvh(SharedData("mocap/cmu_94_01_indian_dance.bvh"), &motion, &error)) << error;
  ScanAnatomy anatomy;
  ASSERT_TRUE(FindScanAnatomy(body, {}, &anatomy, &error)) << error;
  std::vector<std::string> names;
  std::vector<int> parents;
  for (const auto& j : motion.joints) names.push_back(j.name), parents.push_back(j.parent);
  const std::vector<int> match = MatchStandardJoints(names, parents);
  double miss_deg[2][2];  // [hands_from_sections][side]
  for (int on = 0; on < 2; ++on) {
    BvhRegistrationOptions options;
    options.hands_from_sections = on == 1;
    RegisteredBvh reg;
    BvhRegistrationSummary summary;
    ASSERT_TRUE(RegisterBvhToScan(motion, 0, body, anatomy, options, &reg, &summary, &error))
        << error;
    EXPECT_EQ(summary.hands_from_sections, on ? 2 : 0);
    const Eigen::MatrixX3d P =
        BvhJointPositions(reg.motion, reg.reference_frame, reg.template_options);
    for (int side = 0; side < 2; ++side) {
      const int wrist =
          match[int(side == 0 ? StandardJoint::kLeftWrist : StandardJoint::kRightWrist)];
      ASSERT_GE(wrist, 0);
      // The wrist's farthest descendant: the longest finger's end.
      int tip = wrist;
      double far = 0.0;
      for (size_t j = 0; j < motion.joints.size(); ++j)
        for (int a = motion.joints[j].parent; a >= 0; a = motion.joints[a].parent)
          if (a == wrist && (P.row(j) - P.row(wrist)).norm() > far)
            far = (P.row(j) - P.row(wrist)).norm(), tip = int(j);
      const Eigen::Vector3d hand = (P.row(tip) - P.row(wrist)).transpose().normalized();
      const Eigen::Vector3d truth =
          (reg.world_from_scan.R * MakeHumanHandDirection(side == 0 ? ".L" : ".R")).normalized();
      miss_deg[on][side] = AngleDeg(hand, truth);
      std::printf("[ info ] hands_from_sections %d, side %d: %.1f deg from MakeHuman's hand\n", on,
                  side, miss_deg[on][side]);
    }
  }
  for (int side = 0; side < 2; ++side) {
    EXPECT_LT(miss_deg[1][side], kHandDirectionToleranceDeg) << side;
    EXPECT_LT(miss_deg[1][side], miss_deg[0][side]) << side;
  }
}

TEST(ProposeScanPartnersBySegment, KeepsAMarkerOnItsOwnSegment) {
  // Two parallel "legs" 0.1 m apart (segments 1 and 2, children of segment 0); a marker of
  // segment 1 lies 0.06 m from leg 2's vertex and 0.07 m from leg 1's.
  Eigen::MatrixX3d scan(2, 3);
  scan << 0.0, 0, 0, 0.13, 0, 0;
  const std::vector<int> scan_labels = {1, 2}, parents = {-1, 0, 0};
  Eigen::MatrixX3d marker(1, 3);
  marker << 0.07, 0, 0;
  EXPECT_EQ(ProposeScanPartners(marker, scan)[0], 1);
  EXPECT_EQ(ProposeScanPartnersBySegment(marker, {1}, scan, scan_labels, parents)[0], 0);
  // The parent segment is compatible too; with no compatible vertex the closest one is taken.
  EXPECT_EQ(ProposeScanPartnersBySegment(marker, {0}, scan, scan_labels, parents)[0], 1);
  EXPECT_EQ(ProposeScanPartnersBySegment(marker, {5}, scan, scan_labels, {-1, 0, 0, 0, 0, 0})[0],
            1);
}

}  // namespace
}  // namespace mvcap
