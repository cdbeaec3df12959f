#include "studio/bvh_retarget.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "deform/joint_names.h"

namespace mvcap {
namespace {

using Eigen::Matrix3d;
using Eigen::MatrixX3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using J = StandardJoint;

/// Target bones shorter than this are treated as absent (their direction is noise).
constexpr double kMinBoneM = 0.01;
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

int Idx(J j) { return static_cast<int>(j); }

void CheckStandard(const Skeleton& skeleton) {
  skeleton.Check();
  if (skeleton.num_joints() != kNumStandardJoints)
    throw std::invalid_argument("RetargetBvh: need the standard 19-joint skeleton");
  for (int j = 0; j < kNumStandardJoints; ++j)
    if (skeleton.names[j] != StandardJointName(j) || skeleton.parents[j] != StandardJointParent(j))
      throw std::invalid_argument("RetargetBvh: joint " + std::to_string(j) +
                                  " is not the standard " + StandardJointName(j));
}

/// Unit direction from joint a to joint b of `P`, false when either is NaN or they are closer
/// than kMinBoneM.
bool Direction(const MatrixX3d& P, int a, int b, Vector3d* d) {
  const Vector3d v = P.row(b) - P.row(a);
  if (!v.allFinite() || v.norm() < kMinBoneM) return false;
  *d = v.normalized();
  return true;
}

/// Orthonormal frame (columns) with first axis along `up` and second along the part of
/// `lateral` orthogonal to it.
Matrix3d Frame(const Vector3d& up, const Vector3d& lateral) {
  Matrix3d M;
  M.col(0) = up.normalized();
  M.col(1) = (lateral - M.col(0) * M.col(0).dot(lateral)).normalized();
  M.col(2) = M.col(0).cross(M.col(1));
  return M;
}

/// World rotation of the pelvis or the chest: the frame of its up bone and its left-right
/// children line, or the swing of the up bone alone when the line is missing.
Quaterniond TrunkRotation(const MatrixX3d& rest, const MatrixX3d& target, int joint, int up_child,
                          int left, int right, const Quaterniond& world_from_parent) {
  Vector3d up, lateral;
  if (!Direction(target, joint, up_child, &up)) return world_from_parent;
  const Vector3d rest_up = rest.row(up_child) - rest.row(joint);
  if (!Direction(target, right, left, &lateral) || std::abs(up.dot(lateral)) > 0.95)
    return Quaterniond::FromTwoVectors(world_from_parent * rest_up, up) * world_from_parent;
  const Vector3d rest_lateral = rest.row(left) - rest.row(right);
  const Matrix3d R = Frame(up, lateral) * Frame(rest_up, rest_lateral).transpose();
  return Quaterniond(R).normalized();
}

/// The single child of a non-trunk standard joint, or -1 for a leaf.
int OnlyChild(int joint) {
  for (int c = joint + 1; c < kNumStandardJoints; ++c)
    if (StandardJointParent(c) == joint) return c;
  return -1;
}

/// Worst angle (degrees) between the limb bones of `posed` and of `target`.
double MaxLimbDirectionErrorDeg(const MatrixX3d& posed, const MatrixX3d& target) {
  static const std::pair<J, J> kLimbs[] = {
      {J::kLeftShoulder, J::kLeftElbow},   {J::kLeftElbow, J::kLeftWrist},
      {J::kRightShoulder, J::kRightElbow}, {J::kRightElbow, J::kRightWrist},
      {J::kLeftHip, J::kLeftKnee},         {J::kLeftKnee, J::kLeftAnkle},
      {J::kRightHip, J::kRightKnee},       {J::kRightKnee, J::kRightAnkle}};
  double worst = 0;
  for (const auto& [a, b] : kLimbs) {
    Vector3d p, t;
    if (!Direction(posed, Idx(a), Idx(b), &p) || !Direction(target, Idx(a), Idx(b), &t)) continue;
    worst = std::max(worst, std::atan2(p.cross(t).norm(), p.dot(t)) * kRadToDeg);
  }
  return worst;
}

/// Hip to ankle, mean of both sides (m).
double LegLength(const MatrixX3d& P) {
  double sum = 0;
  for (const auto& [hip, knee, ankle] : {std::tuple{J::kLeftHip, J::kLeftKnee, J::kLeftAnkle},
                                         std::tuple{J::kRightHip, J::kRightKnee, J::kRightAnkle}})
    sum +=
        (P.row(Idx(hip)) - P.row(Idx(knee))).norm() + (P.row(Idx(knee)) - P.row(Idx(ankle))).norm();
  return 0.5 * sum;
}

/// Lowest z of the ankle and toe joints present in `P`.
double LowestFootZ(const MatrixX3d& P) {
  double z = std::numeric_limits<double>::infinity();
  for (J j : {J::kLeftAnkle, J::kLeftToe, J::kRightAnkle, J::kRightToe})
    if (std::isfinite(P(Idx(j), 2))) z = std::min(z, P(Idx(j), 2));
  return z;
}

}  // namespace

void BvhRetargetOptions::Check() const { axes.Check(); }

std::string BvhRetargetSummary::BriefReport() const {
  std::ostringstream s;
  s << "retarget: leg scale " << leg_scale << ", root path extent " << root_path_extent_m
    << " m, worst limb direction error " << max_direction_error_deg << " deg";
  return s.str();
}

bool MatchBvhStandardJoints(const BvhMotion& motion, std::vector<int>* match, std::string* error) {
  std::vector<std::string> names;
  std::vector<int> parents;
  for (const BvhMotion::Joint& j : motion.joints) {
    names.push_back(j.end_site ? std::string() : j.name);  // End Sites play no role by name
    parents.push_back(j.parent);
  }
  *match = MatchStandardJoints(names, parents);
  for (const auto& [ankle, toe] :
       {std::pair{J::kLeftAnkle, J::kLeftToe}, std::pair{J::kRightAnkle, J::kRightToe}}) {
    const int a = (*match)[Idx(ankle)];
    if ((*match)[Idx(toe)] >= 0 || a < 0) continue;
    for (size_t k = 0; k < motion.joints.size(); ++k)
      if (motion.joints[k].parent == a && motion.joints[k].end_site)
        (*match)[Idx(toe)] = static_cast<int>(k);
  }
  // A spine chain without a "chest" name (fairmotion's 01_01: LowerBack, Spine, Spine1, Neck):
  // the chest is the neck's parent when that is neither the spine nor the pelvis.
  int& chest = (*match)[Idx(J::kChest)];
  const int neck = (*match)[Idx(J::kNeck)];
  if (chest < 0 && neck >= 0) {
    const int p = motion.joints[neck].parent;
    if (p >= 0 && p != (*match)[Idx(J::kSpine)] && p != (*match)[Idx(J::kPelvis)]) chest = p;
  }
  for (int j = 0; j < kNumStandardJoints; ++j) {
    const bool toe = j == Idx(J::kLeftToe) || j == Idx(J::kRightToe);
    if ((*match)[j] < 0 && !toe) {
      *error = "the BVH has no joint for the standard " + StandardJointName(j);
      return false;
    }
  }
  return true;
}

Eigen::MatrixX3d BvhStandardJoints(const BvhMotion& motion, const std::vector<int>& match,
                                   int frame, const BoneTemplateOptions& axes) {
  const MatrixX3d all = BvhJointPositions(motion, frame, axes);
  MatrixX3d P =
      MatrixX3d::Constant(kNumStandardJoints, 3, std::numeric_limits<double>::quiet_NaN());
  for (int j = 0; j < kNumStandardJoints; ++j)
    if (match[j] >= 0) P.row(j) = all.row(match[j]);
  return P;
}

Pose PoseFromJointDirections(const Skeleton& skeleton, const Eigen::MatrixX3d& target,
                             const Eigen::Vector3d& pelvis_in_world) {
  const MatrixX3d rest = skeleton.RestPositions();
  std::vector<Quaterniond> world(kNumStandardJoints, Quaterniond::Identity());
  for (int j = 0; j < kNumStandardJoints; ++j) {
    const int p = StandardJointParent(j);
    const Quaterniond parent = p < 0 ? Quaterniond::Identity() : world[p];
    if (j == Idx(J::kPelvis)) {
      world[j] = TrunkRotation(rest, target, j, Idx(J::kChest), Idx(J::kLeftHip), Idx(J::kRightHip),
                               parent);
      continue;
    }
    if (j == Idx(J::kChest)) {
      world[j] = TrunkRotation(rest, target, j, Idx(J::kNeck), Idx(J::kLeftShoulder),
                               Idx(J::kRightShoulder), parent);
      continue;
    }
    const int c = OnlyChild(j);
    Vector3d d;
    if (c < 0 || !Direction(target, j, c, &d)) {
      world[j] = parent;
      continue;
    }
    const Vector3d bone = rest.row(c) - rest.row(j);
    world[j] = (Quaterniond::FromTwoVectors(parent * bone, d) * parent).normalized();
  }
  Pose pose = Pose::Rest(kNumStandardJoints);
  for (int j = 0; j < kNumStandardJoints; ++j) {
    const int p = StandardJointParent(j);
    pose.local_rotations[j] = p < 0 ? world[j] : (world[p].conjugate() * world[j]).normalized();
  }
  pose.root_translation = pelvis_in_world - rest.row(Idx(J::kPelvis)).transpose();
  return pose;
}

bool RetargetBvh(const BvhMotion& motion, const Skeleton& skeleton, const std::vector<int>& frames,
                 const BvhRetargetOptions& options, std::vector<Pose>* poses,
                 BvhRetargetSummary* summary, std::string* error) {
  options.Check();
  CheckStandard(skeleton);
  if (frames.empty()) throw std::invalid_argument("RetargetBvh: no frames");
  std::vector<int> match;
  if (!MatchBvhStandardJoints(motion, &match, error)) return false;
  std::vector<MatrixX3d> targets;
  for (int f : frames) targets.push_back(BvhStandardJoints(motion, match, f, options.axes));

  const MatrixX3d rest = skeleton.RestPositions();
  BvhRetargetSummary s;
  s.leg_scale = LegLength(rest) / LegLength(targets.front());
  poses->clear();
  std::vector<double> clearance;  // BVH's lowest foot joint above its lowest over the frames
  for (const MatrixX3d& t : targets) clearance.push_back(s.leg_scale * LowestFootZ(t));
  const double bvh_floor = *std::min_element(clearance.begin(), clearance.end());
  const double rest_foot = LowestFootZ(rest);
  for (size_t f = 0; f < targets.size(); ++f) {
    const MatrixX3d& t = targets[f];
    poses->push_back(
        PoseFromJointDirections(skeleton, t, s.leg_scale * t.row(Idx(J::kPelvis)).transpose()));
    const MatrixX3d posed = JointPositions(skeleton, poses->back());
    // Height from the feet: the lowest foot joint is as far above its rest height as the BVH's
    // lowest is above its floor (contact stays contact whatever the body's proportions).
    poses->back().root_translation.z() +=
        rest_foot + (clearance[f] - bvh_floor) - LowestFootZ(posed);
    s.max_direction_error_deg =
        std::max(s.max_direction_error_deg, MaxLimbDirectionErrorDeg(posed, t));
  }
  // Centre the xy path.
  Eigen::Vector2d lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
  for (const Pose& p : *poses) {
    lo = lo.cwiseMin(p.root_translation.head<2>());
    hi = hi.cwiseMax(p.root_translation.head<2>());
  }
  Vector3d shift = Vector3d::Zero();
  if (options.center_xy)
    shift.head<2>() = -(rest.row(Idx(J::kPelvis)).head<2>().transpose() + 0.5 * (lo + hi));
  for (Pose& p : *poses) p.root_translation += shift;
  s.root_path_extent_m = (hi - lo).maxCoeff();
  if (summary) *summary = s;
  return true;
}

int FastestBvhWindow(const BvhMotion& motion, const std::vector<int>& match, int count, int step,
                     const BoneTemplateOptions& axes) {
  if (count < 2 || step < 1 || (count - 1) * step >= motion.num_frames())
    throw std::invalid_argument("FastestBvhWindow: window longer than the motion");
  const int joints[] = {Idx(J::kLeftWrist), Idx(J::kRightWrist), Idx(J::kLeftAnkle),
                        Idx(J::kRightAnkle)};
  std::vector<MatrixX3d> P;
  for (int f = 0; f < motion.num_frames(); ++f)
    P.push_back(BvhStandardJoints(motion, match, f, axes));
  // A joint moving more than kJumpLegs leg lengths in one step is a jump of the file (e.g. a
  // T-pose frame before the motion): windows containing one are not candidates.
  constexpr double kJumpLegs = 0.5;
  const double jump = kJumpLegs * LegLength(P.front());
  // travel[f]: distance the four joints move from f to f + step, infinite across a jump.
  std::vector<double> travel(motion.num_frames(), 0.0);
  for (int f = 0; f + step < motion.num_frames(); ++f)
    for (int j : joints) {
      const double d = (P[f + step].row(j) - P[f].row(j)).norm();
      travel[f] += d > jump ? std::numeric_limits<double>::infinity() : d;
    }
  int best = 0;
  double best_sum = -1;
  for (int s = 0; s + (count - 1) * step < motion.num_frames(); ++s) {
    double sum = 0;
    for (int k = 0; k + 1 < count; ++k) sum += travel[s + k * step];
    if (std::isfinite(sum) && sum > best_sum) best_sum = sum, best = s;
  }
  return best;
}

}  // namespace mvcap
