#include "deform/bvh_registration.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <stdexcept>

#include "deform/joint_names.h"
#include "deform/limb_profile.h"
#include "deform/point_grid.h"
#include "deform/skeleton.h"
#include "deform/trunk_landmarks.h"

namespace mvcap {
namespace {

using SJ = StandardJoint;
constexpr double kTypicalHeightM = 1.7;
// Joint extent of a standing skeleton (ankle/toe joints to the head's end) over body height.
constexpr double kJointExtentOverHeight = 0.93;
// Cost of a bone chain that no surface sample is closest to (about a body's half width).
constexpr double kLostChainCostM = 0.3;
// A limb's centreline bending less than this at its middle joint is taken as straight (its
// middle joint from the narrowing of its sections, not from the bend).
constexpr double kMinBendDeg = 10.0;
// The same where the bend's best split is an end of the middle third (PlaceLimb).
constexpr double kMinBendAtWindowEndDeg = 20.0;
// Height of the ankle joint (the malleoli) above the sole over body height (anthropometric
// tables give 0.039-0.045 of the stature).
constexpr double kAnkleHeightOverHeight = 0.043;
// The wrist is looked for this far from the hand's end at least (past the finger tips).
constexpr double kFingerTipsM = 0.04;
// Sections within this fraction of the least radius count as the end of a taper.
constexpr double kTaperTolerance = 0.05;
// Height of the hip joint centres above the crotch over body height: ANSUR II gives
// trochanterion height (level with the femoral heads) 0.520 and crotch height 0.478 of the
// stature, 0.042; MakeHuman's default skeleton has 0.056. Their middle.
constexpr double kHipAboveCrotchOverHeight = 0.05;
// A thigh's axis steeper than this (|cosine| to the vertical) gives the hip's height on it.
constexpr double kMinCrossingCosine = 0.3;
// A hand's direction needs this many sections past the wrist (3.6 cm of 12 mm slices).
constexpr int kMinHandSections = 3;

struct Unit {
  const char* name;
  double metres;
};
constexpr Unit kBvhUnits[] = {
    {"m", 1.0}, {"cm", 0.01}, {"mm", 0.001}, {"in", 0.0254}, {"cmu", 0.0254 / 0.45}};

int J(SJ j) { return static_cast<int>(j); }

// Area-weighted surface samples in world coordinates and their outward unit normals (the
// triangles' orientation, flipped when the mesh encloses a negative volume).
void SampleSurfaceWorld(const TriMesh& mesh, const Similarity3d& world_from_scan, int count,
                        unsigned seed, Eigen::MatrixX3d* samples, Eigen::MatrixX3d* normals) {
  std::vector<double> cumulative;
  double total = 0.0, volume = 0.0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    total += 0.5 * (b - a).cross(c - a).norm();
    volume += a.dot(b.cross(c)) / 6.0;
    cumulative.push_back(total);
  }
  const double outward = volume < 0 ? -1.0 : 1.0;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::MatrixX3d S(count, 3), N(count, 3);
  for (int i = 0; i < count; ++i) {
    const Eigen::Index f = std::min<Eigen::Index>(
        std::lower_bound(cumulative.begin(), cumulative.end(), u(rng) * total) - cumulative.begin(),
        mesh.F.rows() - 1);
    const double r1 = std::sqrt(u(rng)), r2 = u(rng);
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    S.row(i) = ((1 - r1) * a + r1 * (1 - r2) * b + r1 * r2 * c).transpose();
    N.row(i) = (outward * (world_from_scan.R * (b - a).cross(c - a)).normalized()).transpose();
  }
  *samples = world_from_scan.Apply(S);
  *normals = N;
}

double SegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                       const Eigen::Vector3d& ab, double ab2) {
  const double t = ab2 > 0 ? std::clamp((p - a).dot(ab) / ab2, 0.0, 1.0) : 0.0;
  return (p - a - t * ab).norm();
}

// The skeleton's frame from its joint names at the reference pose (world positions).
struct SkeletonFrame {
  Eigen::Vector3d up, front, left;
};

bool FindSkeletonFrame(const BvhMotion& motion, const std::vector<int>& match,
                       const std::vector<Eigen::Vector3d>& P, SkeletonFrame* frame,
                       std::string* error) {
  const int head = match[J(SJ::kHead)] >= 0 ? match[J(SJ::kHead)] : match[J(SJ::kNeck)];
  const int la = match[J(SJ::kLeftAnkle)] >= 0 ? match[J(SJ::kLeftAnkle)] : match[J(SJ::kLeftKnee)];
  const int ra =
      match[J(SJ::kRightAnkle)] >= 0 ? match[J(SJ::kRightAnkle)] : match[J(SJ::kRightKnee)];
  if (head < 0 || la < 0 || ra < 0) {
    *error = "cannot find a head and two feet among the BVH's joint names";
    return false;
  }
  Eigen::Vector3d left_sum = Eigen::Vector3d::Zero();
  int pairs = 0;
  for (SJ l : {SJ::kLeftShoulder, SJ::kLeftElbow, SJ::kLeftWrist, SJ::kLeftHip, SJ::kLeftKnee,
               SJ::kLeftAnkle}) {
    const int li = match[J(l)];
    const int ri = match[J(l) <= J(SJ::kLeftWrist) ? J(l) + 3 : J(l) + 4];
    if (li >= 0 && ri >= 0) left_sum += P[li] - P[ri], ++pairs;
  }
  if (pairs == 0) {
    *error = "cannot find left/right joint pairs among the BVH's joint names";
    return false;
  }
  frame->up = (P[head] - 0.5 * (P[la] + P[ra])).normalized();
  frame->left = (left_sum - left_sum.dot(frame->up) * frame->up).normalized();
  frame->front = frame->left.cross(frame->up);
  // Toes (or the ankle's first child) forward of the ankles.
  double toes_forward = 0.0;
  int feet = 0;
  for (auto [ankle, toe] :
       {std::pair{SJ::kLeftAnkle, SJ::kLeftToe}, std::pair{SJ::kRightAnkle, SJ::kRightToe}}) {
    const int a = match[J(ankle)];
    int t = match[J(toe)];
    if (a < 0) continue;
    if (t < 0)
      for (size_t j = 0; j < motion.joints.size(); ++j)
        if (motion.joints[j].parent == a) {
          t = static_cast<int>(j);
          break;
        }
    if (t < 0) continue;
    toes_forward += (P[t] - P[a]).dot(frame->front);
    ++feet;
  }
  if (feet > 0 && toes_forward < 0) {
    *error =
        "the BVH's toes point backward of the front its left/right joint names give "
        "(mirrored names?)";
    return false;
  }
  return true;
}

// A rotation of the file's axes taking the skeleton's up to +y (then the default BVH mapping
// applies), snapped to the nearest signed axis.
Eigen::Matrix3d WorldFromFile(const Eigen::Vector3d& up_in_file, std::string* axis_name) {
  int k = 0;
  for (int i = 1; i < 3; ++i)
    if (std::abs(up_in_file[i]) > std::abs(up_in_file[k])) k = i;
  const Eigen::Vector3d axis = Eigen::Vector3d::Unit(k) * (up_in_file[k] > 0 ? 1.0 : -1.0);
  *axis_name = AxisName(axis);
  Eigen::Matrix3d yup_from_file =
      Eigen::Quaterniond::FromTwoVectors(axis, Eigen::Vector3d::UnitY()).toRotationMatrix();
  yup_from_file = yup_from_file.array().round().matrix();
  if (axis.dot(Eigen::Vector3d::UnitY()) < -0.5)  // FromTwoVectors of opposite vectors
    yup_from_file = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())
                        .toRotationMatrix()
                        .array()
                        .round()
                        .matrix();
  return BoneTemplateOptions().world_from_file * yup_from_file;
}

void ChooseBvhUnits(double extent_file, const std::string& forced, BvhRegistrationSummary* s,
                    double* metres) {
  char buf[200];
  if (!forced.empty()) {
    for (const Unit& u : kBvhUnits)
      if (forced == u.name) *metres = u.metres;
    s->units = forced;
    std::snprintf(buf, sizeof(buf), "as given (joint extent %.2f m)", extent_file * *metres);
    s->units_reason = buf;
    return;
  }
  const double want = kTypicalHeightM * kJointExtentOverHeight;
  double best = std::numeric_limits<double>::infinity();
  for (const Unit& u : kBvhUnits) {
    const double miss = std::abs(std::log(extent_file * u.metres / want));
    if (miss < best) best = miss, *metres = u.metres, s->units = u.name;
  }
  std::snprintf(buf, sizeof(buf),
                "the joints span %.4g file units, %.2f m in %s (a person's joints span about "
                "%.2f m)",
                extent_file, extent_file * *metres, s->units.c_str(), want);
  s->units_reason = buf;
}

// The rest-pose fit: bone chains, rotated joints and the cost of a parameter vector.
class RestPoseFit {
 public:
  enum { kDx, kDy, kDz, kScale0 };  // then 5 chain scales, then two angles per fitted joint
  RestPoseFit(const BvhMotion& motion, const std::vector<int>& match,
              const std::vector<Eigen::Vector3d>& P, const Eigen::Vector3d& front,
              const Eigen::MatrixX3d& samples, const Eigen::MatrixX3d& normals)
      : motion_(motion), P_(P), samples_(samples), normals_(normals), grid_(samples, 0.03) {
    const int n = static_cast<int>(motion.joints.size());
    children_.assign(n, {});
    for (int j = 0; j < n; ++j)
      if (motion.joints[j].parent >= 0) children_[motion.joints[j].parent].push_back(j);
    chain_.assign(n, 0);
    const SJ roots[4] = {SJ::kLeftShoulder, SJ::kRightShoulder, SJ::kLeftHip, SJ::kRightHip};
    for (int c = 0; c < 4; ++c) {
      const int r = match[J(roots[c])];
      if (r >= 0) MarkChain(r, c + 1);
    }
    for (SJ s : {SJ::kLeftShoulder, SJ::kLeftElbow, SJ::kRightShoulder, SJ::kRightElbow,
                 SJ::kLeftHip, SJ::kLeftKnee, SJ::kRightHip, SJ::kRightKnee}) {
      const int j = match[J(s)];
      if (j < 0 || !HasThreeRotations(j)) continue;
      const int c = MainChild(j);
      if (c < 0) continue;
      const Eigen::Vector3d bone = (P[c] - P[j]).normalized();
      Eigen::Vector3d second = bone.cross(front);
      if (second.norm() < 0.3) second = bone.unitOrthogonal();
      const bool limb_root = s == SJ::kLeftShoulder || s == SJ::kRightShoulder ||
                             s == SJ::kLeftHip || s == SJ::kRightHip;
      fitted_.push_back({j, limb_root, front.normalized(), second.normalized(), -1});
    }
    for (int j = 0; j < n; ++j) fitted_index_.push_back(-1);
    for (size_t k = 0; k < fitted_.size(); ++k)
      fitted_index_[fitted_[k].joint] = static_cast<int>(k);
    for (auto& f : fitted_)
      if (f.limb_root) f.mid = fitted_index_[MainChild(f.joint)];
  }

  int num_params() const { return kScale0 + 5 + 2 * static_cast<int>(fitted_.size()); }
  int angle_param(int fitted, int which) const { return kScale0 + 5 + 2 * fitted + which; }
  int num_fitted() const { return static_cast<int>(fitted_.size()); }
  int fitted_joint(int k) const { return fitted_[k].joint; }
  bool limb_root(int k) const { return fitted_[k].limb_root; }
  int mid(int k) const { return fitted_[k].mid; }
  bool is_arm(int k) const { return chain_[MainChild(fitted_[k].joint)] <= 2; }
  int chain(int j) const { return chain_[j]; }

  // World rotation applied at fitted joint k (original axes).
  Eigen::Matrix3d Rotation(const Eigen::VectorXd& x, int k) const {
    const auto& f = fitted_[k];
    return (Eigen::AngleAxisd(x[angle_param(k, 1)], f.second) *
            Eigen::AngleAxisd(x[angle_param(k, 0)], f.first))
        .toRotationMatrix();
  }

  // New joint positions and the accumulated world rotation below each joint.
  void Pose(const Eigen::VectorXd& x, std::vector<Eigen::Vector3d>* Q,
            std::vector<Eigen::Matrix3d>* G) const {
    const int n = static_cast<int>(P_.size());
    Q->resize(n);
    G->resize(n);
    for (int j = 0; j < n; ++j) {
      const int p = motion_.joints[j].parent;
      const Eigen::Matrix3d own =
          fitted_index_[j] >= 0 ? Rotation(x, fitted_index_[j]) : Eigen::Matrix3d::Identity();
      if (p < 0) {
        (*Q)[j] = P_[j] + Eigen::Vector3d(x[kDx], x[kDy], x[kDz]);
        (*G)[j] = own;
      } else {
        (*Q)[j] = (*Q)[p] + (*G)[p] * RestVector(x, j);
        (*G)[j] = (*G)[p] * own;
      }
    }
  }

  // Per bone chain: the mean distance of the scan samples closest to its bones, plus the mean
  // distance of its bone points outside the scan (in front of their closest sample's outward
  // normal) to the surface (bones poking out of the body); the mean over chains.
  double Cost(const Eigen::VectorXd& x) const {
    ++evaluations_;
    std::vector<Eigen::Vector3d> Q;
    std::vector<Eigen::Matrix3d> G;
    Pose(x, &Q, &G);
    std::vector<Eigen::Vector3d> a, ab;
    std::vector<double> ab2;
    std::vector<int> bone_chain;
    for (size_t j = 0; j < Q.size(); ++j) {
      const int p = motion_.joints[j].parent;
      if (p < 0) continue;
      const Eigen::Vector3d d = Q[j] - Q[p];
      if (d.squaredNorm() < 1e-8) continue;
      a.push_back(Q[p]);
      ab.push_back(d);
      ab2.push_back(d.squaredNorm());
      bone_chain.push_back(chain_[j]);
    }
    // Per chain (torso, arms, legs) so a limb weighs as much as the torso.
    double inner[5] = {0, 0, 0, 0, 0}, outside[5] = {0, 0, 0, 0, 0};
    int count[5] = {0, 0, 0, 0, 0}, points[5] = {0, 0, 0, 0, 0};
    for (Eigen::Index i = 0; i < samples_.rows(); ++i) {
      const Eigen::Vector3d s = samples_.row(i).transpose();
      double best = std::numeric_limits<double>::infinity();
      int best_b = 0;
      for (size_t b = 0; b < a.size(); ++b) {
        const double d = SegmentDistance(s, a[b], ab[b], ab2[b]);
        if (d < best) best = d, best_b = static_cast<int>(b);
      }
      inner[bone_chain[best_b]] += best;
      ++count[bone_chain[best_b]];
    }
    for (size_t b = 0; b < a.size(); ++b)
      for (double t : {0.25, 0.5, 0.75, 1.0}) {
        const Eigen::Vector3d q = a[b] + t * ab[b];
        int nearest = -1;
        const double d = grid_.Nearest(q, &nearest);
        if ((q - samples_.row(nearest).transpose()).dot(normals_.row(nearest).transpose()) > 0)
          outside[bone_chain[b]] += d;
        ++points[bone_chain[b]];
      }
    double cost = 0.0;
    for (int c = 0; c < 5; ++c) {
      if (points[c] == 0) continue;  // a skeleton without this chain
      // A chain no sample is closest to lies away from the body: the scan's extent.
      cost += count[c] > 0 ? inner[c] / count[c] : kLostChainCostM;
      cost += outside[c] / points[c];
    }
    return cost / 5.0;
  }

  int evaluations() const { return evaluations_; }

  /// Scale of the bone ending at joint j: its own (SetBoneScales) or its chain's.
  double BoneScale(const Eigen::VectorXd& x, int j) const {
    return bone_scale_.empty() || bone_scale_[j] <= 0 ? x[kScale0 + chain_[j]] : bone_scale_[j];
  }
  /// Per joint the scale of the bone ending there (<= 0: the chain's scale); empty: none.
  void SetBoneScales(std::vector<double> scales) { bone_scale_ = std::move(scales); }
  /// The bone ending at joint j becomes v (world metres, in the original pose's axes of its
  /// parent: turned by the parent's fitted rotation), whatever its scale.
  void SetBoneVector(int j, const Eigen::Vector3d& v) {
    bone_vector_.resize(P_.size(),
                        Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
    bone_vector_[j] = v;
  }
  bool HasBoneVector(int j) const { return !bone_vector_.empty() && bone_vector_[j].allFinite(); }
  /// The bone ending at joint j (not a root) in pose x before its parent's rotation, world metres.
  Eigen::Vector3d RestVector(const Eigen::VectorXd& x, int j) const {
    if (HasBoneVector(j)) return bone_vector_[j];
    return BoneScale(x, j) * (P_[j] - P_[motion_.joints[j].parent]);
  }

  /// Mean squared distance of the posed joints to their targets (joint index, world position),
  /// m^2 (smooth, so a coordinate search can trade one target against another).
  double TargetCost(const Eigen::VectorXd& x,
                    const std::vector<std::pair<int, Eigen::Vector3d>>& targets) const {
    ++evaluations_;
    std::vector<Eigen::Vector3d> Q;
    std::vector<Eigen::Matrix3d> G;
    Pose(x, &Q, &G);
    double cost = 0.0;
    for (const auto& [j, target] : targets) cost += (Q[j] - target).squaredNorm();
    return targets.empty() ? 0.0 : cost / static_cast<double>(targets.size());
  }

  /// Per sample the chain of its closest bone in pose x.
  std::vector<int> NearestChains(const Eigen::VectorXd& x, const Eigen::MatrixX3d& samples) const {
    std::vector<Eigen::Vector3d> Q;
    std::vector<Eigen::Matrix3d> G;
    Pose(x, &Q, &G);
    std::vector<int> out(samples.rows(), 0);
    for (Eigen::Index i = 0; i < samples.rows(); ++i) {
      const Eigen::Vector3d s = samples.row(i).transpose();
      double best = std::numeric_limits<double>::infinity();
      for (size_t j = 0; j < Q.size(); ++j) {
        const int p = motion_.joints[j].parent;
        if (p < 0) continue;
        const Eigen::Vector3d d = Q[j] - Q[p];
        if (d.squaredNorm() < 1e-8) continue;
        const double dist = SegmentDistance(s, Q[p], d, d.squaredNorm());
        if (dist < best) best = dist, out[i] = chain_[j];
      }
    }
    return out;
  }

  /// The joint below j farthest from it at rest (an end site: the longest finger's tip, a
  /// toe's end); j itself when it has none.
  int DeepestMainDescendant(int j) const {
    int best = j;
    double best_d = 0.0;
    for (size_t k = 0; k < P_.size(); ++k) {
      bool below = false;
      for (int a = motion_.joints[k].parent; a >= 0 && !below; a = motion_.joints[a].parent)
        below = a == j;
      const double d = (P_[k] - P_[j]).norm();
      if (below && d > best_d + 1e-9) best = static_cast<int>(k), best_d = d;
    }
    return best;
  }
  const std::vector<Eigen::Vector3d>& rest_positions() const { return P_; }
  /// The child of j carrying its bone (the largest subtree off j's position), or -1.
  int MainChildOf(int j) const { return MainChild(j); }
  bool IsFitted(int j) const { return fitted_index_[j] >= 0; }
  const std::vector<std::vector<int>>& children() const { return children_; }

 private:
  struct Fitted {
    int joint;
    bool limb_root;                 // shoulder or hip (elbows and knees are not)
    Eigen::Vector3d first, second;  // rotation axes (world, original pose)
    int mid = -1;                   // for a limb root: the fitted elbow or knee below it, or -1
  };
  void MarkChain(int root, int c) {
    for (int child : children_[root]) {
      chain_[child] = c;
      MarkChain(child, c);
    }
  }
  bool HasThreeRotations(int j) const {
    int rot = 0;
    for (int k : motion_.joints[j].channels) rot += k >= 3;
    return rot == 3;
  }
  int Size(int j) const {
    int s = 1;
    for (int c : children_[j]) s += Size(c);
    return s;
  }
  int MainChild(int j) const {
    int best = -1, best_size = 0;
    for (int c : children_[j])
      if (Size(c) > best_size && (P_[c] - P_[j]).norm() > 1e-4) best = c, best_size = Size(c);
    return best;
  }
  const BvhMotion& motion_;
  std::vector<Eigen::Vector3d> P_;
  Eigen::MatrixX3d samples_, normals_;
  PointGrid grid_;
  std::vector<std::vector<int>> children_;
  std::vector<int> chain_;  // chain of the bone ending at each joint
  std::vector<Fitted> fitted_;
  std::vector<int> fitted_index_;
  std::vector<double> bone_scale_;
  std::vector<Eigen::Vector3d> bone_vector_;
  mutable int evaluations_ = 0;
};

// Grid over a limb's abduction, its flexion and the bend of its elbow or knee (the rest pose
// of a scan's arm: raised, lowered, its forearm bent forward), keeping the best in *x.
double CoarseLimbSearch(const RestPoseFit& fit, int k, double best, Eigen::VectorXd* x) {
  const double deg = M_PI / 180.0;
  const bool arm = fit.is_arm(k);
  const double a1_max = arm ? 100 : 30, a1_step = 10;
  const double a2_max = arm ? 60 : 45, a2_step = arm ? 30 : 15;
  const double m_max = arm ? 90 : 60, m_step = 15;
  const int p1 = fit.angle_param(k, 0), p2 = fit.angle_param(k, 1);
  const int pm = fit.mid(k) >= 0 ? fit.angle_param(fit.mid(k), 1) : -1;
  Eigen::VectorXd y = *x, keep = *x;
  for (double a1 = -a1_max; a1 <= a1_max; a1 += a1_step)
    for (double a2 = -a2_max; a2 <= a2_max; a2 += a2_step)
      for (double m = pm >= 0 ? -m_max : 0; m <= (pm >= 0 ? m_max : 0); m += m_step) {
        y[p1] = a1 * deg;
        y[p2] = a2 * deg;
        if (pm >= 0) y[pm] = m * deg;
        const double c = fit.Cost(y);
        if (c < best) best = c, keep = y;
      }
  *x = keep;
  return best;
}

// Coarse grids per limb, then a pattern search over all parameters with halving steps.
Eigen::VectorXd Minimize(const RestPoseFit& fit, Eigen::VectorXd x, bool fit_pose) {
  double best = fit.Cost(x);
  const double deg = M_PI / 180.0;
  if (fit_pose)
    for (int k = 0; k < fit.num_fitted(); ++k)
      if (fit.limb_root(k)) best = CoarseLimbSearch(fit, k, best, &x);
  const int n = fit_pose ? fit.num_params() : RestPoseFit::kScale0 + 5;
  Eigen::VectorXd step(n);
  for (int i = 0; i < n; ++i)
    step[i] = i < RestPoseFit::kScale0 ? 0.02 : i < RestPoseFit::kScale0 + 5 ? 0.04 : 6.0 * deg;
  for (int round = 0; round < 6; ++round) {
    for (int sweep = 0; sweep < 12; ++sweep) {
      bool improved = false;
      for (int i = 0; i < n; ++i)
        for (double sign : {1.0, -1.0}) {
          Eigen::VectorXd y = x;
          y[i] += sign * step[i];
          if (!fit_pose && i >= RestPoseFit::kScale0) {  // one overall scale
            for (int c = 0; c < 5; ++c)
              y[RestPoseFit::kScale0 + c] = x[RestPoseFit::kScale0] + sign * step[i];
            if (i > RestPoseFit::kScale0) continue;
          }
          const double c = fit.Cost(y);
          if (c < best - 1e-9) {
            best = c, x = y, improved = true;
            break;
          }
        }
      if (!improved) break;
    }
    step *= 0.5;
  }
  return x;
}

// The BVH joints of one limb: its root (shoulder, hip), middle (elbow, knee), end (wrist,
// ankle) and tip (the end of the hand or the foot).
struct LimbJoints {
  int chain, root, mid, end, tip;
};

std::vector<LimbJoints> FindLimbs(const RestPoseFit& fit, const std::vector<int>& match) {
  const SJ joints[4][3] = {{SJ::kLeftShoulder, SJ::kLeftElbow, SJ::kLeftWrist},
                           {SJ::kRightShoulder, SJ::kRightElbow, SJ::kRightWrist},
                           {SJ::kLeftHip, SJ::kLeftKnee, SJ::kLeftAnkle},
                           {SJ::kRightHip, SJ::kRightKnee, SJ::kRightAnkle}};
  std::vector<LimbJoints> limbs;
  for (int c = 0; c < 4; ++c) {
    const int root = match[J(joints[c][0])], mid = match[J(joints[c][1])],
              end = match[J(joints[c][2])];
    if (root < 0 || mid < 0 || end < 0) continue;
    if (fit.chain(mid) != c + 1 || fit.chain(end) != c + 1) continue;
    const int tip = fit.DeepestMainDescendant(end);
    if (tip == end) continue;
    limbs.push_back({c + 1, root, mid, end, tip});
  }
  return limbs;
}

// Where the scan's sections put a limb's joints (world): the root (from the trunk's landmarks,
// LimbRoot), the middle and the end; the arc lengths the middle and end
// moved from the first placement, and the bend of the middle joint.
struct PlacedLimb {
  Eigen::Vector3d root, mid, end;
  /// An arm's: the hand's direction from the wrist to its samples' centroid (unit, world);
  /// zero when the hand has too few sections (and for a leg).
  Eigen::Vector3d tip_direction = Eigen::Vector3d::Zero();
  double mid_shift_m = 0.0, end_shift_m = 0.0, bend_deg = 0.0;
};

// An arm whose upper arm's axis points down by less than this sine (20 degrees below the
// horizontal) is raised: its shoulder is not placed from the armpit.
constexpr double kMinHangingArmSine = 0.34;

// The limb's root from the trunk's landmarks: a hip on the thigh's axis kHipAboveCrotchOverHeight
// above the crotch; a shoulder straight above the armpit's apex (the glenohumeral joint sits
// over the axilla: its distance from the sagittal plane is the apex's), at the first
// placement's height and depth. (Its height from the upper arm's axis extrapolated to the
// apex put it 1.3-5.7 cm low and lost volume.) Without the landmark: the point of the thigh's
// axis closest to the first placement, or the first placement. *from names the source.
Eigen::Vector3d LimbRoot(const LimbJoints& limb, const AxisLine& upper,
                         const Eigen::Vector3d& first, const TrunkLandmarks& trunk,
                         const Eigen::Vector3d& left, double height_m, const char** from) {
  if (limb.chain >= 3) {
    *from = "thigh axis";
    if (!trunk.has_crotch || std::abs(upper.direction.z()) < kMinCrossingCosine)
      return upper.Closest(first);
    *from = "crotch";
    const double z = trunk.crotch.z() + kHipAboveCrotchOverHeight * height_m;
    return upper.point + (z - upper.point.z()) / upper.direction.z() * upper.direction;
  }
  const int side = limb.chain == 1 ? 0 : 1;
  *from = "chain fit";
  // The axilla lies under the shoulder joint only while the arm hangs: under a raised arm the
  // gap between trunk and arm opens far out along it (on MakeHuman with the arms raised to
  // 4 degrees below the horizontal the apex put the shoulders 0.1 m out, upper arms 0.10 m).
  if (!trunk.has_armpit[side] || -upper.direction.z() < kMinHangingArmSine) return first;
  *from = "armpit";
  return first + (trunk.armpit[side].dot(left) - first.dot(left)) * left;
}

// The hand's direction: from the wrist's section to the count-weighted centroid of the
// sections past it (the palm and the fingers); zero with fewer than kMinHandSections.
Eigen::Vector3d HandDirection(const LimbProfile& profile, int k_end, int min_samples) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double weight = 0.0;
  int sections = 0;
  for (int k = k_end + 1; k < static_cast<int>(profile.count.size()); ++k) {
    if (profile.count[k] < min_samples) continue;
    sum += profile.count[k] * profile.centre[k];
    weight += profile.count[k];
    ++sections;
  }
  if (sections < kMinHandSections) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d d = sum / weight - profile.centre[k_end];
  return d.norm() > 0 ? Eigen::Vector3d(d.normalized()) : Eigen::Vector3d::Zero();
}

// Joint centres of one limb from the sections of its samples along its bones as first placed:
// the wrist or ankle at the narrowest section within a tenth of the limb of the placed one;
// the elbow or knee where the centreline between the limb's root and that end bends (two
// straight bones fitted to the section centres); the root from the trunk (LimbRoot).
bool PlaceLimb(const LimbJoints& limb, const std::vector<Eigen::Vector3d>& Q,
               const Eigen::MatrixX3d& limb_samples, double floor_z, double height_m,
               const TrunkLandmarks& trunk, const Eigen::Vector3d& left, PlacedLimb* placed,
               const char** root_from) {
  if (limb_samples.rows() < 50) return false;
  // The last segment lengthened so a longer hand or foot than the skeleton's stays in.
  const Eigen::Vector3d tip = Q[limb.end] + 1.5 * (Q[limb.tip] - Q[limb.end]);
  // Straight from the root to the end: the sections do not depend on where the first
  // placement put the middle joint.
  const std::vector<Eigen::Vector3d> polyline = {Q[limb.root], Q[limb.end], tip};
  const LimbProfileOptions po;
  const LimbProfile profile = ComputeLimbProfile(limb_samples, polyline, po);
  const double s_mid = (Q[limb.mid] - Q[limb.root]).norm();
  const double s_end = (Q[limb.end] - Q[limb.root]).norm();
  // The wrist: the narrowest section near the first placement's. The ankle: the leg's section
  // at the malleoli, a fixed fraction of the height above the sole (the shin's sections narrow
  // too evenly to mark it; below it, sections cut the heel and the instep).
  int k_end = -1;
  if (limb.chain >= 3) {
    const double ankle_z = floor_z + kAnkleHeightOverHeight * height_m;
    for (int k = profile.SliceAt(0.8 * s_end); k <= profile.SliceAt(1.1 * s_end); ++k)
      if (profile.count[k] >= po.min_samples &&
          (k_end < 0 || std::abs(profile.centre[k].z() - ankle_z) <
                            std::abs(profile.centre[k_end].z() - ankle_z)))
        k_end = k;
  } else {
    // Not among the finger tips (the last populated slices narrow to the ends of the fingers).
    int last = -1;
    for (int k = 0; k < static_cast<int>(profile.count.size()); ++k)
      if (profile.count[k] >= po.min_samples) last = k;
    const double hi = std::min(1.1 * s_end, profile.ArcLength(last) - kFingerTipsM);
    k_end = NarrowestSlice(profile, 0.75 * s_end, hi, po.min_samples, true);
  }
  if (k_end < 0) return false;
  AxisLine upper, lower;
  int split = -1;
  const int first = profile.SliceAt(0.15 * s_end);
  // A person's upper and lower limb bones are within a ratio of 0.8-1.4 of each other: the
  // middle joint lies in the middle third between the limb's root and its end.
  const int split_lo = profile.SliceAt(0.35 * s_end), split_hi = profile.SliceAt(0.65 * s_end);
  if (!FitBentAxis(profile, first, k_end, split_lo, split_hi, po.min_samples, &upper, &lower,
                   &split, &placed->bend_deg))
    return false;
  // A small bend whose best split is an end of the window is the fit running out of room, not
  // a joint: on a straight MakeHuman leg another draw of surface samples gave 13 degrees there
  // (a bent arm's 36-41 degrees are a joint wherever the split falls).
  const bool at_window_end = split <= split_lo || split >= split_hi;
  if (placed->bend_deg >= (at_window_end ? kMinBendAtWindowEndDeg : kMinBendDeg)) {
    placed->mid = NearestPointOfLines(upper, lower);
  } else {
    // A straight limb: the upper bone's taper ends above the joint (where the condyles of the
    // femur or the humerus begin, as wide as the section there); the joint centre lies one
    // section radius past that end.
    const int k_narrow =
        TaperEndSlice(profile, 0.3 * s_end, 0.65 * s_end, po.min_samples, kTaperTolerance);
    if (k_narrow < 0) return false;
    split = profile.SliceAt(profile.ArcLength(k_narrow) + profile.radius_m[k_narrow]);
    double cost = 0.0;
    if (!FitAxisLine(profile, first, k_narrow, po.min_samples, &upper, &cost)) return false;
    placed->mid = profile.centre[split];
  }
  placed->end = profile.centre[k_end];
  if (limb.chain <= 2) placed->tip_direction = HandDirection(profile, k_end, po.min_samples);
  placed->root = LimbRoot(limb, upper, Q[limb.root], trunk, left, height_m, root_from);
  placed->mid_shift_m = (placed->mid - placed->root).norm() - s_mid;
  placed->end_shift_m = profile.ArcLength(k_end) - s_end;
  return true;
}

// Pattern search over the fitted joints' angles (the scales and the root held) towards the
// joint targets.
Eigen::VectorXd MinimizeToTargets(const RestPoseFit& fit, Eigen::VectorXd x,
                                  const std::vector<std::pair<int, Eigen::Vector3d>>& targets) {
  double best = fit.TargetCost(x, targets);
  double step = 4.0 * M_PI / 180.0;
  for (int round = 0; round < 10; ++round, step *= 0.5)
    for (int sweep = 0; sweep < 200; ++sweep) {
      bool improved = false;
      for (int k = 0; k < fit.num_fitted(); ++k)
        for (int which = 0; which < 2; ++which)
          for (double sign : {1.0, -1.0}) {
            Eigen::VectorXd y = x;
            y[fit.angle_param(k, which)] += sign * step;
            const double c = fit.TargetCost(y, targets);
            if (c < best - 1e-14) {
              best = c, x = y, improved = true;
              break;
            }
          }
      if (!improved) break;
    }
  return x;
}

bool IsAncestor(const BvhMotion& motion, int ancestor, int j) {
  for (int a = motion.joints[j].parent; a >= 0; a = motion.joints[a].parent)
    if (a == ancestor) return true;
  return false;
}

// Each limb's joints from the scan's sections (PlaceLimb) on the first fit x: every bone gets
// the scan's length (root to middle, middle to end; the hand or foot the scale of the bone
// above it), then the limb's angles turn its bones through the placed joints. Returns the
// pose; the limbs placed go to *placed_limbs.
// The roots of each pair of limbs (shoulders, hips) mirrored about the scan's sagittal plane
// (through the centroid of its surface samples, normal to `left`): each keeps the pair's mean
// height and depth and the pair's mean distance from that plane, on its own side. A mocap
// skeleton's collar and hip offsets are the performer's, often a few centimetres asymmetric;
// the scan is mirror-symmetric (deform/scan_anatomy.h).
void MirrorLimbRoots(const std::vector<LimbJoints>& limbs, const Eigen::MatrixX3d& dense,
                     const Eigen::Vector3d& left, std::vector<Eigen::Vector3d>* Q) {
  const double mid = (dense.colwise().mean() * left)(0);
  for (int pair : {1, 3}) {
    const LimbJoints* l = nullptr;
    const LimbJoints* r = nullptr;
    for (const LimbJoints& limb : limbs) {
      if (limb.chain == pair) l = &limb;
      if (limb.chain == pair + 1) r = &limb;
    }
    if (!l || !r) continue;
    const Eigen::Vector3d L = (*Q)[l->root], R = (*Q)[r->root];
    const double half = 0.5 * (L - R).dot(left);
    Eigen::Vector3d common = 0.5 * (L + R);
    common -= common.dot(left) * left;
    (*Q)[l->root] = common + (mid + half) * left;
    (*Q)[r->root] = common + (mid - half) * left;
  }
}

// The placed roots of each pair of limbs (both placed) mirrored about the sagittal plane at
// mid_left, as MirrorLimbRoots does for joint positions.
void MirrorPlacedRoots(const std::vector<LimbJoints>& limbs, const Eigen::Vector3d& left,
                       double mid_left, std::vector<PlacedLimb>* places) {
  for (int pair : {1, 3}) {
    int l = -1, r = -1;
    for (size_t k = 0; k < limbs.size(); ++k) {
      if (limbs[k].chain == pair) l = static_cast<int>(k);
      if (limbs[k].chain == pair + 1) r = static_cast<int>(k);
    }
    if (l < 0 || r < 0) continue;
    Eigen::Vector3d& L = (*places)[l].root;
    Eigen::Vector3d& R = (*places)[r].root;
    const double half = 0.5 * (L - R).dot(left);
    Eigen::Vector3d common = 0.5 * (L + R);
    common -= common.dot(left) * left;
    L = common + (mid_left + half) * left;
    R = common + (mid_left - half) * left;
  }
}

Eigen::VectorXd PlaceJointsFromSections(RestPoseFit* fit, const Eigen::VectorXd& x,
                                        const std::vector<LimbJoints>& limbs,
                                        const BvhMotion& motion, const Eigen::MatrixX3d& dense,
                                        const Eigen::Vector3d& left, BvhRegistrationSummary* s,
                                        std::vector<LimbJoints>* placed_limbs,
                                        std::vector<Eigen::Vector3d>* tip_directions) {
  const std::vector<int> chains = fit->NearestChains(x, dense);
  const double floor_z = dense.col(2).minCoeff(), height_m = dense.col(2).maxCoeff() - floor_z;
  std::vector<Eigen::Vector3d> Q;
  std::vector<Eigen::Matrix3d> G;
  fit->Pose(x, &Q, &G);
  std::vector<Eigen::Vector3d> mirrored = Q;
  MirrorLimbRoots(limbs, dense, left, &mirrored);
  const double mid_left = (dense.colwise().mean() * left)(0);
  const TrunkLandmarks trunk = FindTrunkLandmarks(dense, left, mid_left, {});
  s->crotch_found = trunk.has_crotch;
  s->armpits_found = trunk.has_armpit[0] + trunk.has_armpit[1];
  std::vector<LimbJoints> found;
  std::vector<PlacedLimb> places;
  for (const LimbJoints& limb : limbs) {
    std::vector<int> rows;
    for (size_t i = 0; i < chains.size(); ++i)
      if (chains[i] == limb.chain) rows.push_back(static_cast<int>(i));
    Eigen::MatrixX3d samples(rows.size(), 3);
    for (size_t i = 0; i < rows.size(); ++i) samples.row(i) = dense.row(rows[i]);
    PlacedLimb placed;
    std::vector<Eigen::Vector3d> start = Q;
    start[limb.root] = mirrored[limb.root];
    const char* root_from = "";
    if (!PlaceLimb(limb, start, samples, floor_z, height_m, trunk, left, &placed, &root_from))
      continue;
    s->placed_roots_from.push_back(root_from);
    found.push_back(limb);
    places.push_back(placed);
  }
  MirrorPlacedRoots(found, left, mid_left, &places);
  const auto& P = fit->rest_positions();
  std::vector<double> scale(P.size(), -1.0);
  std::vector<std::pair<int, Eigen::Vector3d>> targets;
  for (size_t k = 0; k < found.size(); ++k) {
    const LimbJoints& limb = found[k];
    const PlacedLimb& placed = places[k];
    const double upper = (placed.mid - placed.root).norm() / (P[limb.mid] - P[limb.root]).norm();
    const double lower = (placed.end - placed.mid).norm() / (P[limb.end] - P[limb.mid]).norm();
    for (size_t j = 0; j < P.size(); ++j) {
      const int jj = static_cast<int>(j);
      if (jj == limb.mid || (IsAncestor(motion, jj, limb.mid) && IsAncestor(motion, limb.root, jj)))
        scale[j] = upper;
      else if (jj == limb.end || IsAncestor(motion, limb.mid, jj))
        scale[j] = lower;
    }
    const int parent = motion.joints[limb.root].parent;
    if ((placed.root - Q[limb.root]).norm() > 1e-6 && parent >= 0)
      fit->SetBoneVector(limb.root, G[parent].transpose() * (placed.root - Q[parent]));
    targets.push_back({limb.root, placed.root});
    targets.push_back({limb.mid, placed.mid});
    targets.push_back({limb.end, placed.end});
    placed_limbs->push_back(limb);
    tip_directions->push_back(placed.tip_direction);
    s->placed_bone_lengths_m.push_back((placed.mid - placed.root).norm());
    s->placed_bone_lengths_m.push_back((placed.end - placed.mid).norm());
    s->placed_shifts_m.push_back(placed.mid_shift_m);
    s->placed_shifts_m.push_back(placed.end_shift_m);
  }
  if (targets.empty()) return x;
  fit->SetBoneScales(scale);
  Eigen::VectorXd y = MinimizeToTargets(*fit, x, targets);
  s->placement_residual_m = std::sqrt(fit->TargetCost(y, targets));
  return y;
}

// The scale of the legs' joint chain (hip to ankle) over the BVH's: the root trajectory's.
double LegScale(const RestPoseFit& fit, const Eigen::VectorXd& x,
                const std::vector<LimbJoints>& limbs) {
  const auto& P = fit.rest_positions();
  double sum = 0.0;
  int legs = 0;
  for (const LimbJoints& limb : limbs) {
    if (limb.chain < 3) continue;
    const double upper = (P[limb.mid] - P[limb.root]).norm(),
                 lower = (P[limb.end] - P[limb.mid]).norm();
    sum +=
        (fit.BoneScale(x, limb.mid) * upper + fit.BoneScale(x, limb.end) * lower) / (upper + lower);
    ++legs;
  }
  if (legs > 0) return sum / legs;
  return 0.5 * (x[RestPoseFit::kScale0 + 3] + x[RestPoseFit::kScale0 + 4]);
}

// Per joint the world rotation of its bones from the BVH's rest pose to the fitted pose Q: at
// a fitted joint the least rotation turning its bone's rest direction onto the fitted one (no
// twist about the bone, as a retargeting by bone directions has), elsewhere the parent's.
// Each of `ends` (a wrist) turns likewise from its BVH direction to its tip (the longest
// finger's end) onto the given world direction (the scan's hand).
struct SwungEnd {
  int joint, tip;
  Eigen::Vector3d direction;
};

std::vector<Eigen::Matrix3d> MinimalSwings(const RestPoseFit& fit, const BvhMotion& motion,
                                           const std::vector<Eigen::Vector3d>& Q,
                                           const std::vector<SwungEnd>& ends) {
  const auto& P = fit.rest_positions();
  std::vector<Eigen::Matrix3d> G(P.size(), Eigen::Matrix3d::Identity());
  for (size_t j = 0; j < P.size(); ++j) {
    const int p = motion.joints[j].parent;
    if (p >= 0) G[j] = G[p];
    for (const SwungEnd& e : ends)
      if (e.joint == static_cast<int>(j))
        G[j] = Eigen::Quaterniond::FromTwoVectors(P[e.tip] - P[j], e.direction).toRotationMatrix();
    const int c = fit.MainChildOf(static_cast<int>(j));
    if (!fit.IsFitted(static_cast<int>(j)) || c < 0) continue;
    G[j] = Eigen::Quaterniond::FromTwoVectors(P[c] - P[j], Q[c] - Q[j]).toRotationMatrix();
  }
  return G;
}

// The local rotation channels of joint j in frame `row` for the world rotations G (fitted
// pose, world axes) over the BVH's rest W.
void SetRestChannels(const BvhMotion& motion, int j, const std::vector<Eigen::Matrix3d>& G,
                     const Eigen::Matrix3d& M, const std::vector<Eigen::Isometry3d>& W, int row,
                     BvhMotion* out) {
  const int p = motion.joints[j].parent;
  const Eigen::Matrix3d Rj = M.transpose() * G[j] * M * W[j].linear();
  const Eigen::Matrix3d Rp = p < 0 ? Eigen::Matrix3d::Identity()
                                   : Eigen::Matrix3d(M.transpose() * G[p] * M * W[p].linear());
  const Eigen::Matrix3d local = Rp.transpose() * Rj;
  std::vector<int> axes, cols;
  for (size_t c = 0; c < motion.joints[j].channels.size(); ++c)
    if (motion.joints[j].channels[c] >= 3) {
      axes.push_back(motion.joints[j].channels[c] - 3);
      cols.push_back(motion.joints[j].first_channel + static_cast<int>(c));
    }
  if (axes.size() != 3) return;
  const Eigen::Vector3d e = local.eulerAngles(axes[0], axes[1], axes[2]);
  for (int i = 0; i < 3; ++i) out->values(row, cols[i]) = e[i] * 180.0 / M_PI;
}

// Sets the rotation channels of every joint below a wrist to those of the last frame (the
// appended rest pose) in every frame; returns how many joints that holds.
int HoldBelowWrists(const std::vector<int>& match, const std::vector<char>& keep,
                    BvhMotion* motion) {
  const int rest = motion->num_frames() - 1;
  int held = 0;
  for (size_t j = 0; j < motion->joints.size(); ++j) {
    if (keep[j]) continue;
    bool below = false;
    for (int a = motion->joints[j].parent; a >= 0 && !below; a = motion->joints[a].parent)
      below = a == match[J(SJ::kLeftWrist)] || a == match[J(SJ::kRightWrist)];
    if (!below) continue;
    const auto& joint = motion->joints[j];
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      if (joint.channels[c] < 3) continue;
      const int col = joint.first_channel + static_cast<int>(c);
      motion->values.col(col).setConstant(motion->values(rest, col));
    }
    held += !joint.end_site;
  }
  return held;
}

}  // namespace

void BvhRegistrationOptions::Check() const {
  bool known = bvh_units.empty();
  for (const Unit& u : kBvhUnits) known = known || bvh_units == u.name;
  if (!known)
    throw std::invalid_argument("BvhRegistrationOptions: unknown unit '" + bvh_units + "'");
  if (samples < 100) throw std::invalid_argument("BvhRegistrationOptions: samples < 100");
  if (section_samples < 1000)
    throw std::invalid_argument("BvhRegistrationOptions: section_samples < 1000");
}

std::string BvhRegistrationSummary::BriefReport() const {
  char buf[768];
  std::string angles;
  for (size_t k = 0; k < fitted_joints.size(); ++k) {
    char a[96];
    std::snprintf(a, sizeof(a), "%s%s %.0f/%.0f", k ? ", " : "", fitted_joints[k].c_str(),
                  fitted_angles_deg[2 * k], fitted_angles_deg[2 * k + 1]);
    angles += a;
  }
  std::snprintf(buf, sizeof(buf),
                "skeleton registration: BVH units %s (%s), file up %s; chain scales torso %.3f, "
                "arms %.3f/%.3f, legs %.3f/%.3f; rest pose fitted (deg): %s; mean scan-to-bone "
                "cost %.4f -> %.4f m (%d evaluations); %d joints below the wrists held at rest",
                units.c_str(), units_reason.c_str(), file_up.c_str(), chain_scale[0],
                chain_scale[1], chain_scale[2], chain_scale[3], chain_scale[4],
                angles.empty() ? "none" : angles.c_str(), cost_before_m, cost_after_m, evaluations,
                rigid_hand_joints);
  std::string out = buf;
  if (!placed_bone_lengths_m.empty()) {
    out += "; bones from the scan's sections (upper/lower m, joint shifts m):";
    for (size_t k = 0; 2 * k + 1 < placed_bone_lengths_m.size(); ++k) {
      std::snprintf(buf, sizeof(buf), " %.3f/%.3f (%+.3f/%+.3f)", placed_bone_lengths_m[2 * k],
                    placed_bone_lengths_m[2 * k + 1], placed_shifts_m[2 * k],
                    placed_shifts_m[2 * k + 1]);
      out += buf;
    }
    std::snprintf(buf, sizeof(buf),
                  ", residual %.4f m; hands turned onto the scan's %d (deg:", placement_residual_m,
                  hands_from_sections);
    out += buf;
    for (double t : hand_turns_deg) {
      std::snprintf(buf, sizeof(buf), " %.1f", t);
      out += buf;
    }
    std::snprintf(buf, sizeof(buf), "); crotch %s, armpits %d; limb roots from",
                  crotch_found ? "found" : "not found", armpits_found);
    out += buf;
    for (const std::string& f : placed_roots_from) out += " " + f;
  }
  return out;
}

namespace {

// The pose the fit starts from: the BVH's rest pose (all rotations zero: the skeleton's own
// neutral stance, a T-pose for CMU's conversions) at the reference frame's root position, or
// the reference frame itself. One row of channel values.
Eigen::RowVectorXd StartPoseChannels(const BvhMotion& motion, int reference_frame,
                                     bool from_rest_pose) {
  Eigen::RowVectorXd start_row = motion.values.row(reference_frame);
  if (from_rest_pose)
    for (const auto& joint : motion.joints)
      for (size_t c = 0; c < joint.channels.size(); ++c)
        if (joint.channels[c] >= 3) start_row[joint.first_channel + static_cast<int>(c)] = 0.0;
  return start_row;
}

// The skeleton at the start pose, in the file's frame and in the world.
struct PlacedSkeleton {
  std::vector<Eigen::Isometry3d> W;  // file_from_joint at the start pose (file units)
  std::vector<Eigen::Vector3d> P;    // joint positions in the world (metres, z up)
  double extent_file = 0;            // joints' extent along the file's up (file units)
  double metres = 1.0;               // metres per file unit
  BoneTemplateOptions topt;          // the unit and world_from_file
  SkeletonFrame frame;               // up and front in the world
};

// The file's frame (up from the joint names) and unit (from the skeleton's extent along up,
// or forced), then the skeleton's joints in the world and its frame there.
bool PlaceSkeleton(const BvhMotion& motion, const std::vector<int>& match,
                   const Eigen::RowVectorXd& start_row, const BvhRegistrationOptions& options,
                   BvhRegistrationSummary* s, PlacedSkeleton* k, std::string* error) {
  BvhMotion start;
  start.joints = motion.joints;
  start.values = start_row;
  k->W = start.WorldFromJoint(0);
  std::vector<Eigen::Vector3d> P_file;
  for (const auto& w : k->W) P_file.push_back(w.translation());
  SkeletonFrame file_frame;
  if (!FindSkeletonFrame(motion, match, P_file, &file_frame, error)) return false;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& p : P_file)
    lo = std::min(lo, p.dot(file_frame.up)), hi = std::max(hi, p.dot(file_frame.up));
  k->extent_file = hi - lo;
  ChooseBvhUnits(k->extent_file, options.bvh_units, s, &k->metres);
  k->topt.scale = k->metres;
  k->topt.world_from_file = WorldFromFile(file_frame.up, &s->file_up);
  for (const auto& p : P_file) k->P.push_back(k->topt.world_from_file * (k->metres * p));
  return FindSkeletonFrame(motion, match, k->P, &k->frame, error);
}

// The scan onto the skeleton: up -> +z, its front -> the skeleton's horizontal `front`, scaled
// to metres. The skeleton will start scaled by `initial_scale` about its root: the scan's floor
// goes to the scaled skeleton's lowest joint, its centroid below the root.
Similarity3d ScanOnSkeleton(const PlacedSkeleton& k, int root, double initial_scale,
                            const Eigen::Vector3d& front, const ScanAnatomy& anatomy) {
  const Eigen::Vector3d left = Eigen::Vector3d::UnitZ().cross(front);
  Eigen::Matrix3d world_axes, scan_axes;
  world_axes << left, front, Eigen::Vector3d::UnitZ();
  scan_axes << anatomy.left, anatomy.front, anatomy.up;
  Similarity3d world_from_scan;
  world_from_scan.scale = anatomy.metres_per_unit;
  world_from_scan.R = world_axes * scan_axes.transpose();
  const std::vector<Eigen::Vector3d>& P = k.P;
  double floor_z = std::numeric_limits<double>::infinity();
  for (const auto& p : P)
    floor_z = std::min(floor_z, P[root].z() + initial_scale * (p.z() - P[root].z()));
  const Eigen::Vector3d floor_target(P[root].x(), P[root].y(), floor_z);
  world_from_scan.t =
      floor_target - world_from_scan.scale * (world_from_scan.R * anatomy.floor_point);
  return world_from_scan;
}

// The registered motion's channels: offsets scaled per chain (file units), the root trajectory
// scaled with the legs about the reference frame and moved by the fit, and the start pose
// appended as frame F (its rest channels are set afterwards).
BvhMotion ScaledMotion(const BvhMotion& motion, int reference_frame, int root,
                       const RestPoseFit& fit, const Eigen::VectorXd& x,
                       const std::vector<LimbJoints>& placed_limbs, const PlacedSkeleton& k,
                       const Eigen::RowVectorXd& start_row) {
  BvhMotion m = motion;
  for (size_t j = 0; j < motion.joints.size(); ++j)
    if (motion.joints[j].parent >= 0) {
      const int jj = static_cast<int>(j), p = motion.joints[j].parent;
      if (fit.HasBoneVector(jj))
        m.joints[j].offset = k.W[p].linear().transpose() * k.topt.world_from_file.transpose() *
                             fit.RestVector(x, jj) / k.metres;
      else
        m.joints[j].offset *= fit.BoneScale(x, jj);
    }
  const double leg_scale = LegScale(fit, x, placed_limbs);
  const Eigen::Vector3d shift_file =
      k.topt.world_from_file.transpose() * Eigen::Vector3d(x[0], x[1], x[2]) / k.metres;
  const auto& root_joint = motion.joints[root];
  const int F = motion.num_frames();
  m.values.conservativeResize(F + 1, Eigen::NoChange);
  m.values.row(F) = start_row;
  for (size_t c = 0; c < root_joint.channels.size(); ++c) {
    const int kind = root_joint.channels[c];
    if (kind >= 3) continue;
    const int col = root_joint.first_channel + static_cast<int>(c);
    const double ref = motion.values(reference_frame, col);
    for (int f = 0; f <= F; ++f)
      m.values(f, col) = ref + leg_scale * (m.values(f, col) - ref) + shift_file[kind];
  }
  return m;
}

// The fitted rest pose into the appended frame F of `r_motion`: the fitted joints' rotation
// channels, with (options.hands_from_sections) the hands turned onto the scan's hand
// directions and (options.minimal_swing) the least swing that gets there; the hands' joints
// held at rest below the wrists (options.rigid_hands), and which joints are off the chains the
// hands follow (RegisteredBvh::off_hand_chain).
void SetFittedRestPose(const BvhMotion& motion, const std::vector<int>& match,
                       const RestPoseFit& fit, const Eigen::VectorXd& x,
                       const std::vector<LimbJoints>& placed_limbs,
                       const std::vector<Eigen::Vector3d>& tip_directions, const PlacedSkeleton& k,
                       const BvhRegistrationOptions& options, BvhRegistrationSummary* s,
                       BvhMotion* r_motion, std::vector<char>* off_hand_chain) {
  const int F = motion.num_frames();
  std::vector<Eigen::Vector3d> Q;
  std::vector<Eigen::Matrix3d> G;
  fit.Pose(x, &Q, &G);
  std::vector<SwungEnd> ends;
  if (options.hands_from_sections)
    for (size_t k = 0; k < placed_limbs.size(); ++k)
      if (placed_limbs[k].chain <= 2 && tip_directions[k].norm() > 0)
        ends.push_back({placed_limbs[k].end, placed_limbs[k].tip, tip_directions[k]});
  s->hands_from_sections = static_cast<int>(ends.size());
  if (options.minimal_swing) G = MinimalSwings(fit, motion, Q, ends);
  {
    const auto& P = fit.rest_positions();
    for (const SwungEnd& e : ends) {
      const int p = motion.joints[e.joint].parent;
      // The hand's turn from where the forearm's swing alone would put it.
      const Eigen::Vector3d before = G[p] * (P[e.tip] - P[e.joint]);
      s->hand_turns_deg.push_back(
          std::acos(std::clamp(before.normalized().dot(e.direction), -1.0, 1.0)) * 180.0 / M_PI);
    }
  }
  const Eigen::Matrix3d M = k.topt.world_from_file;
  for (int i = 0; i < fit.num_fitted(); ++i) {
    const int j = fit.fitted_joint(i);
    SetRestChannels(motion, j, G, M, k.W, F, r_motion);
    s->fitted_joints.push_back(motion.joints[j].name);
    s->fitted_angles_deg.push_back(x[fit.angle_param(i, 0)] * 180.0 / M_PI);
    s->fitted_angles_deg.push_back(x[fit.angle_param(i, 1)] * 180.0 / M_PI);
  }
  if (options.minimal_swing)
    for (const SwungEnd& e : ends) SetRestChannels(motion, e.joint, G, M, k.W, F, r_motion);
  if (options.rigid_hands) {
    // The joints from each wrist to its hand's tip (the longest finger) keep their motion
    // when the hand follows that finger.
    std::vector<char> keep(motion.joints.size(), 0);
    if (options.hand_follows_longest_finger)
      for (SJ w : {SJ::kLeftWrist, SJ::kRightWrist}) {
        const int wrist = match[J(w)];
        if (wrist < 0) continue;
        for (int j = motion.joints[fit.DeepestMainDescendant(wrist)].parent; j >= 0 && j != wrist;
             j = motion.joints[j].parent)
          keep[j] = 1;
      }
    s->rigid_hand_joints = HoldBelowWrists(match, keep, r_motion);
    if (options.hand_follows_longest_finger)
      for (size_t j = 0; j < motion.joints.size(); ++j)
        for (int a = static_cast<int>(j); a >= 0 && !keep[j]; a = motion.joints[a].parent)
          if (a == match[J(SJ::kLeftWrist)] || a == match[J(SJ::kRightWrist)]) {
            off_hand_chain->resize(motion.joints.size(), 0);
            (*off_hand_chain)[j] = 1;
            break;
          }
  }
}

}  // namespace

bool RegisterBvhToScan(const BvhMotion& motion, int reference_frame, const TriMesh& scan,
                       const ScanAnatomy& anatomy, const BvhRegistrationOptions& options,
                       RegisteredBvh* out, BvhRegistrationSummary* summary, std::string* error) {
  options.Check();
  if (reference_frame < 0 || reference_frame >= motion.num_frames()) {
    *error = "reference frame " + std::to_string(reference_frame) + " out of range";
    return false;
  }
  BvhRegistrationSummary s;
  std::vector<std::string> names;
  std::vector<int> parents;
  for (const auto& j : motion.joints) names.push_back(j.name), parents.push_back(j.parent);
  const std::vector<int> match = MatchStandardJoints(names, parents);
  const Eigen::RowVectorXd start_row =
      StartPoseChannels(motion, reference_frame, options.start_from_rest_pose);
  PlacedSkeleton k;
  if (!PlaceSkeleton(motion, match, start_row, options, &s, &k, error)) return false;
  Eigen::Vector3d front = k.frame.front - k.frame.front.z() * Eigen::Vector3d::UnitZ();
  front.normalize();
  const Eigen::Vector3d left = Eigen::Vector3d::UnitZ().cross(front);
  const int root = match[J(SJ::kPelvis)];
  const double height_m = anatomy.height * anatomy.metres_per_unit;
  const double extent_m = k.extent_file * k.metres;
  const double initial_scale = kJointExtentOverHeight * height_m / extent_m;
  const Similarity3d world_from_scan = ScanOnSkeleton(k, root, initial_scale, front, anatomy);
  s.skeleton_front_world = front;
  // Fit.
  Eigen::MatrixX3d samples, normals;
  SampleSurfaceWorld(scan, world_from_scan, options.samples, options.seed, &samples, &normals);
  RestPoseFit fit(motion, match, k.P, front, samples, normals);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(fit.num_params());
  for (int c = 0; c < 5; ++c) x[RestPoseFit::kScale0 + c] = initial_scale;
  s.cost_before_m = fit.Cost(x);
  x = Minimize(fit, x, options.fit_rest_pose);
  std::vector<LimbJoints> placed_limbs;
  std::vector<Eigen::Vector3d> tip_directions;
  if (options.fit_rest_pose && options.joints_from_sections) {
    Eigen::MatrixX3d dense, dense_normals;
    SampleSurfaceWorld(scan, world_from_scan, options.section_samples, options.seed + 1, &dense,
                       &dense_normals);
    x = PlaceJointsFromSections(&fit, x, FindLimbs(fit, match), motion, dense, left, &s,
                                &placed_limbs, &tip_directions);
  }
  s.cost_after_m = fit.Cost(x);
  s.evaluations = fit.evaluations();
  for (int c = 0; c < 5; ++c) s.chain_scale[c] = x[RestPoseFit::kScale0 + c];
  RegisteredBvh r;
  r.motion = ScaledMotion(motion, reference_frame, root, fit, x, placed_limbs, k, start_row);
  SetFittedRestPose(motion, match, fit, x, placed_limbs, tip_directions, k, options, &s, &r.motion,
                    &r.off_hand_chain);
  r.reference_frame = motion.num_frames();
  r.template_options = k.topt;
  r.world_from_scan = world_from_scan;
  r.front_world = front;
  *out = std::move(r);
  if (summary) *summary = s;
  return true;
}

}  // namespace mvcap
