#include "deform/bone_rotation_regions.h"

#include <algorithm>
#include <limits>
#include <stdexcept>

namespace mvcap {
namespace {

struct Bone {
  int joint = -1;  // the joint it rides with (its start)
  Eigen::Vector3d a, ab;
  bool eligible = false;  // long enough and marked
};

// Every segment from a joint to a child of non-zero length.
std::vector<Bone> Bones(const Eigen::MatrixX3d& joints, const std::vector<int>& parents,
                        const std::vector<char>& marked, double min_bone_m) {
  std::vector<Bone> bones;
  for (size_t c = 0; c < parents.size(); ++c) {
    const int p = parents[c];
    if (p < 0) continue;
    Bone b;
    b.joint = p;
    b.a = joints.row(p).transpose();
    b.ab = joints.row(static_cast<Eigen::Index>(c)).transpose() - b.a;
    if (b.ab.squaredNorm() <= 0.0) continue;
    b.eligible = marked[static_cast<size_t>(p)] && b.ab.norm() >= min_bone_m;
    bones.push_back(b);
  }
  return bones;
}

// Where point x lies from bone b: its distance and the fraction of the bone at its closest point.
struct BonePoint {
  double distance_m, fraction;
};
BonePoint Closest(const Bone& b, const Eigen::Vector3d& x) {
  const double s = std::clamp((x - b.a).dot(b.ab) / b.ab.squaredNorm(), 0.0, 1.0);
  return {(x - b.a - s * b.ab).norm(), s};
}

// The region of point x: the index of its closest bone when it qualifies, else -1. `near`
// is a buffer for x's distances to every bone.
int RegionBone(const std::vector<Bone>& bones, const Eigen::Vector3d& x,
               const BoneRotationRegionOptions& options, std::vector<BonePoint>* near) {
  near->clear();
  int best = -1;
  for (size_t i = 0; i < bones.size(); ++i) {
    near->push_back(Closest(bones[i], x));
    if (best < 0 || near->back().distance_m < (*near)[static_cast<size_t>(best)].distance_m)
      best = static_cast<int>(i);
  }
  if (best < 0) return -1;
  const BonePoint& p = (*near)[static_cast<size_t>(best)];
  if (!bones[best].eligible || p.fraction < options.start_fraction ||
      p.fraction > options.end_fraction)
    return -1;
  for (size_t i = 0; i < bones.size(); ++i)
    if (bones[i].joint != bones[best].joint &&
        (*near)[i].distance_m < options.ambiguity_ratio * p.distance_m)
      return -1;
  return best;
}

}  // namespace

void BoneRotationRegionOptions::Check() const {
  if (!(start_fraction >= 0 && start_fraction < end_fraction && end_fraction <= 1))
    throw std::invalid_argument(
        "BoneRotationRegionOptions: need 0 <= start_fraction < end_fraction <= 1");
  if (!(min_bone_m >= 0))
    throw std::invalid_argument("BoneRotationRegionOptions: min_bone_m must be >= 0");
  if (!(ambiguity_ratio >= 1))
    throw std::invalid_argument("BoneRotationRegionOptions: ambiguity_ratio must be >= 1");
}

std::vector<int> BoneRotationRegions(const Eigen::MatrixX3d& scan_V, const Eigen::MatrixX3d& joints,
                                     const std::vector<int>& parents,
                                     const std::vector<int>& marker_joints,
                                     const Eigen::MatrixX3d& marker_positions,
                                     const BoneRotationRegionOptions& options) {
  options.Check();
  const int J = static_cast<int>(joints.rows());
  if (static_cast<int>(parents.size()) != J ||
      static_cast<Eigen::Index>(marker_joints.size()) != marker_positions.rows())
    throw std::invalid_argument("BoneRotationRegions: size mismatch");
  std::vector<char> marked(static_cast<size_t>(J), 0);
  for (int j : marker_joints) {
    if (j < 0 || j >= J) throw std::invalid_argument("BoneRotationRegions: joint out of range");
    marked[static_cast<size_t>(j)] = 1;
  }
  for (int p : parents)
    if (p < -1 || p >= J) throw std::invalid_argument("BoneRotationRegions: parent out of range");
  const std::vector<Bone> bones = Bones(joints, parents, marked, options.min_bone_m);
  std::vector<int> region(static_cast<size_t>(scan_V.rows()), -1);
  std::vector<BonePoint> near;
  for (Eigen::Index v = 0; v < scan_V.rows(); ++v) {
    const Eigen::Vector3d x = scan_V.row(v).transpose();
    const int b = RegionBone(bones, x, options, &near);
    if (b < 0) continue;
    // The nearest marker of the bone's joint (all of them turn with the joint).
    double nearest = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < marker_joints.size(); ++k) {
      if (marker_joints[k] != bones[b].joint) continue;
      const double d = (marker_positions.row(static_cast<Eigen::Index>(k)).transpose() - x).norm();
      if (d < nearest) nearest = d, region[static_cast<size_t>(v)] = static_cast<int>(k);
    }
  }
  return region;
}

}  // namespace mvcap
