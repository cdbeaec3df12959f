#include "studio/bvh_retarget.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>

#include "studio/body_generator.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;
using J = StandardJoint;

/// Retargeted directions are exact up to the round-off of a chain of about 6 quaternion
/// products (about 1e-15 rad each); 1e-6 deg is far above that and far below any visible error.
constexpr double kDirectionTolDeg = 1e-6;
/// Lengths and positions: double round-off on metre-sized quantities.
constexpr double kLengthTolM = 1e-9;

int Idx(J j) { return static_cast<int>(j); }

/// One BVH joint of the test skeletons: name, parent (index into the table), offset in CMU
/// units (y up, facing +z; the character's left is +x).
struct TestJoint {
  std::string name;
  int parent;
  double x, y, z;
};

/// A CMU-like skeleton (names of the ASF conversions) with long forearms and short shins, so its
/// proportions differ from the studio body's. `daz` uses the Daz-friendly names and drops the
/// toe joints (the foot's End Site plays the toe).
std::vector<TestJoint> TestSkeleton(bool daz) {
  const auto n = [&](const char* cmu, const char* d) { return std::string(daz ? d : cmu); };
  std::vector<TestJoint> j = {
      {n("Hips", "hip"), -1, 0, 0, 0},
      {n("Spine", "abdomen"), 0, 0, 3, 0},
      {n("Chest", "chest"), 1, 0, 4, 0},
      {n("Neck", "neck"), 2, 0, 4, 0},
      {n("Head", "head"), 3, 0, 2, 0},
      {n("LeftArm", "lShldr"), 2, 3, 3, 0},
      {n("LeftForeArm", "lForeArm"), 5, 5, 0, 0},
      {n("LeftHand", "lHand"), 6, 6, 0, 0},
      {n("RightArm", "rShldr"), 2, -3, 3, 0},
      {n("RightForeArm", "rForeArm"), 8, -5, 0, 0},
      {n("RightHand", "rHand"), 9, -6, 0, 0},
      {n("LeftUpLeg", "lThigh"), 0, 1.7, -1, 0},
      {n("LeftLeg", "lShin"), 11, 0, -8, 0},
      {n("LeftFoot", "lFoot"), 12, 0, -6, 0},
      {n("RightUpLeg", "rThigh"), 0, -1.7, -1, 0},
      {n("RightLeg", "rShin"), 14, 0, -8, 0},
      {n("RightFoot", "rFoot"), 15, 0, -6, 0},
  };
  if (!daz) {
    j.push_back({"LeftToeBase", 13, 0, -0.5, 2});
    j.push_back({"RightToeBase", 16, 0, -0.5, 2});
  }
  return j;
}

/// Writes a BVH of `joints` with `frames` frames of seeded random rotations (up to 50 deg per
/// axis) and a wandering root, into a temporary file; returns its path.
std::string WriteTestBvh(const std::vector<TestJoint>& joints, int frames, uint64_t seed,
                         const std::string& file_name) {
  std::ostringstream s;
  s << "HIERARCHY\n";
  std::vector<std::vector<int>> children(joints.size());
  for (size_t k = 1; k < joints.size(); ++k)
    children[joints[k].parent].push_back(static_cast<int>(k));
  std::function<void(int)> write = [&](int k) {
    const TestJoint& t = joints[k];
    s << (k == 0 ? "ROOT " : "JOINT ") << t.name << "\n{\nOFFSET " << t.x << " " << t.y << " "
      << t.z << "\nCHANNELS " << (k == 0 ? "6 Xposition Yposition Zposition " : "3 ")
      << "Zrotation Xrotation Yrotation\n";
    for (int c : children[k]) write(c);
    if (children[k].empty()) s << "End Site\n{\nOFFSET 0 0 1.5\n}\n";
    s << "}\n";
  };
  write(0);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> angle(-50, 50), step(-2, 2);
  s << "MOTION\nFrames: " << frames << "\nFrame Time: 0.0333333\n";
  double x = 0, z = 0;
  for (int f = 0; f < frames; ++f) {
    x += step(rng), z += step(rng);
    s << x << " " << 17 + step(rng) << " " << z;
    for (size_t k = 0; k < joints.size(); ++k)
      s << " " << angle(rng) << " " << angle(rng) << " " << angle(rng);
    s << "\n";
  }
  const fs::path path =
      fs::temp_directory_path() / (file_name + "_" + std::to_string(::getpid()) + ".bvh");
  std::ofstream(path) << s.str();
  return path.string();
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;  // exact near 0, unlike acos
}

/// The bones whose direction the retargeting reproduces exactly (all but the trunk's sideways
/// links to the hips and shoulders).
std::vector<std::pair<J, J>> ExactBones() {
  return {{J::kSpine, J::kChest},
          {J::kChest, J::kNeck},
          {J::kNeck, J::kHead},
          {J::kLeftShoulder, J::kLeftElbow},
          {J::kLeftElbow, J::kLeftWrist},
          {J::kRightShoulder, J::kRightElbow},
          {J::kRightElbow, J::kRightWrist},
          {J::kLeftHip, J::kLeftKnee},
          {J::kLeftKnee, J::kLeftAnkle},
          {J::kLeftAnkle, J::kLeftToe},
          {J::kRightHip, J::kRightKnee},
          {J::kRightKnee, J::kRightAnkle},
          {J::kRightAnkle, J::kRightToe}};
}

double LowestFoot(const Eigen::MatrixX3d& P) {
  double z = INFINITY;
  for (J j : {J::kLeftAnkle, J::kLeftToe, J::kRightAnkle, J::kRightToe})
    z = std::min(z, P(Idx(j), 2));
  return z;
}

void ExpectRetargetFollowsBvh(bool daz) {
  const std::string path = WriteTestBvh(TestSkeleton(daz), 12, daz ? 7 : 5, daz ? "daz" : "cmu");
  BvhMotion motion;
  std::string error;
  ASSERT_TRUE(ReadBvh(path, &motion, &error)) << error;
  fs::remove(path);
  const Skeleton body = BodySkeleton(BodyParams::Template());
  std::vector<int> frames;
  for (int f = 0; f < motion.num_frames(); ++f) frames.push_back(f);
  BvhRetargetOptions options;
  std::vector<Pose> poses;
  BvhRetargetSummary summary;
  ASSERT_TRUE(RetargetBvh(motion, body, frames, options, &poses, &summary, &error)) << error;
  ASSERT_EQ(poses.size(), frames.size());

  std::vector<int> match;
  ASSERT_TRUE(MatchBvhStandardJoints(motion, &match, &error)) << error;
  const Eigen::MatrixX3d rest = body.RestPositions();
  const Eigen::MatrixX3d bvh0 = BvhStandardJoints(motion, match, 0, options.axes);
  const Eigen::MatrixX3d ours0 = JointPositions(body, poses[0]);
  for (size_t f = 0; f < frames.size(); ++f) {
    const Eigen::MatrixX3d bvh = BvhStandardJoints(motion, match, frames[f], options.axes);
    const Eigen::MatrixX3d ours = JointPositions(body, poses[f]);
    for (const auto& [a, b] : ExactBones()) {
      const Eigen::Vector3d want = bvh.row(Idx(b)) - bvh.row(Idx(a));
      const Eigen::Vector3d got = ours.row(Idx(b)) - ours.row(Idx(a));
      EXPECT_LT(AngleDeg(got, want), kDirectionTolDeg)
          << "frame " << f << " bone " << StandardJointName(Idx(a)) << "-"
          << StandardJointName(Idx(b));
      // The body keeps its own lengths (the test skeleton's differ: checked below).
      EXPECT_NEAR(got.norm(), (rest.row(Idx(b)) - rest.row(Idx(a))).norm(), kLengthTolM);
    }
    // The root's xy path is the BVH's scaled by the leg-length ratio (one constant shift); the
    // lowest foot joint's clearance is the BVH's, scaled.
    const Eigen::Vector3d bvh_move = bvh.row(Idx(J::kPelvis)) - bvh0.row(Idx(J::kPelvis));
    const Eigen::Vector3d our_move = ours.row(Idx(J::kPelvis)) - ours0.row(Idx(J::kPelvis));
    EXPECT_LT((our_move - summary.leg_scale * bvh_move).head<2>().norm(), kLengthTolM)
        << "frame " << f;
    EXPECT_NEAR(LowestFoot(ours) - LowestFoot(ours0),
                summary.leg_scale * (LowestFoot(bvh) - LowestFoot(bvh0)), kLengthTolM)
        << "frame " << f;
  }
  // Proportions differ: the forearm to upper-arm ratio of the test skeleton is 6 : 5.
  const double body_ratio = (rest.row(Idx(J::kLeftWrist)) - rest.row(Idx(J::kLeftElbow))).norm() /
                            (rest.row(Idx(J::kLeftElbow)) - rest.row(Idx(J::kLeftShoulder))).norm();
  EXPECT_GT(std::abs(body_ratio - 6.0 / 5.0), 0.1);
  EXPECT_LT(summary.max_direction_error_deg, kDirectionTolDeg);
  // Feet on the floor at the lowest moment: the lowest ankle or toe joint at its rest height.
  double lowest = INFINITY;
  for (const Pose& p : poses) lowest = std::min(lowest, LowestFoot(JointPositions(body, p)));
  EXPECT_NEAR(lowest, LowestFoot(rest), kLengthTolM);
}

TEST(BvhRetarget, CmuNamesLimbDirectionsFollowTheBvhWithTheBodysLengths) {
  ExpectRetargetFollowsBvh(false);
}

TEST(BvhRetarget, DazNamesWithoutToesUseTheFootEndSite) { ExpectRetargetFollowsBvh(true); }

TEST(BvhRetarget, ChestWithoutItsNameIsTheNecksParent) {
  std::vector<TestJoint> joints = TestSkeleton(false);
  joints[2].name = "Spine1";  // fairmotion's 01_01: Hips, Spine, Spine1, Neck
  const std::string path = WriteTestBvh(joints, 2, 1, "spine1");
  BvhMotion motion;
  std::string error;
  ASSERT_TRUE(ReadBvh(path, &motion, &error)) << error;
  fs::remove(path);
  std::vector<int> match;
  ASSERT_TRUE(MatchBvhStandardJoints(motion, &match, &error)) << error;
  EXPECT_EQ(motion.joints[match[Idx(J::kChest)]].name, "Spine1");
  EXPECT_EQ(motion.joints[match[Idx(J::kSpine)]].name, "Spine");
}

TEST(BvhRetarget, MissingJointIsReportedByName) {
  std::vector<TestJoint> joints = TestSkeleton(false);
  joints[7].name = "LeftPaw";  // no wrist or hand
  const std::string path = WriteTestBvh(joints, 3, 1, "paw");
  BvhMotion motion;
  std::string error;
  ASSERT_TRUE(ReadBvh(path, &motion, &error)) << error;
  fs::remove(path);
  std::vector<Pose> poses;
  EXPECT_FALSE(RetargetBvh(motion, BodySkeleton(BodyParams::Template()), {0, 1, 2},
                           BvhRetargetOptions(), &poses, nullptr, &error));
  EXPECT_NE(error.find("left_wrist"), std::string::npos) << error;
}

TEST(BvhRetarget, FastestWindowSkipsASplicedTPoseFrame) {
  // Frame 0 is a T-pose far from the others (every joint jumps); frames 1-19 are still, 20-29
  // move, 30-39 are still again.
  const std::string path = WriteTestBvh(TestSkeleton(false), 40, 3, "window");
  BvhMotion motion;
  std::string error;
  ASSERT_TRUE(ReadBvh(path, &motion, &error)) << error;
  fs::remove(path);
  // The fast part turns every joint by up to 7.5 deg per frame about the still pose, far from
  // the jump threshold; the root stays put.
  const Eigen::RowVectorXd still = motion.values.row(1);
  for (int f = 1; f < 40; ++f) {
    const bool fast = f >= 20 && f < 30;
    motion.values.row(f) =
        fast ? Eigen::RowVectorXd(still + 0.15 * (motion.values.row(f) - still)) : still;
    motion.values.row(f).head(3) = still.head(3);
  }
  motion.values.row(0).setZero();
  motion.values(0, 1) = 400;  // the root far above: a jump of every joint
  std::vector<int> match;
  ASSERT_TRUE(MatchBvhStandardJoints(motion, &match, &error)) << error;
  const int first = FastestBvhWindow(motion, match, 6, 2, BoneTemplateOptions());
  EXPECT_GE(first, 19);
  EXPECT_LE(first, 30 - 2);
}

}  // namespace
}  // namespace mvcap
