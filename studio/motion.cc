#include "studio/motion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "studio/body_generator.h"

namespace mvcap {
namespace {

using Eigen::AngleAxisd;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using J = StandardJoint;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kWalkShare = 0.52;  // of PerformanceMotion's duration

int Idx(J j) { return static_cast<int>(j); }

double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// Piecewise smoothstep interpolation through (u, value) keys with increasing u.
struct Key {
  double u, v;
};
double Keyed(std::initializer_list<Key> keys, double u) {
  const Key* k = keys.begin();
  const int n = static_cast<int>(keys.size());
  if (u <= k[0].u) return k[0].v;
  for (int i = 0; i + 1 < n; ++i)
    if (u <= k[i + 1].u)
      return k[i].v + (k[i + 1].v - k[i].v) * SmoothStep((u - k[i].u) / (k[i + 1].u - k[i].u));
  return k[n - 1].v;
}

Quaterniond Rx(double deg) { return Quaterniond(AngleAxisd(deg * kDeg, Vector3d::UnitX())); }
Quaterniond Ry(double deg) { return Quaterniond(AngleAxisd(deg * kDeg, Vector3d::UnitY())); }
Quaterniond Rz(double deg) { return Quaterniond(AngleAxisd(deg * kDeg, Vector3d::UnitZ())); }

void CheckArgs(const Skeleton& skeleton, int frames, double fps, const char* who) {
  skeleton.Check();
  if (skeleton.num_joints() != kNumStandardJoints)
    throw std::invalid_argument(std::string(who) + ": need the standard 19-joint skeleton");
  for (int j = 0; j < kNumStandardJoints; ++j)
    if (skeleton.names[j] != StandardJointName(j) || skeleton.parents[j] != StandardJointParent(j))
      throw std::invalid_argument(std::string(who) + ": joint " + std::to_string(j) +
                                  " is not the standard " + StandardJointName(j));
  if (frames < 2) throw std::invalid_argument(std::string(who) + ": need at least 2 frames");
  if (!(fps > 0.0) || !std::isfinite(fps))
    throw std::invalid_argument(std::string(who) + ": fps must be positive");
}

// Joint angles of one frame, degrees (conventions in motion.h).
struct Angles {
  double heading = 0, pelvis_yaw = 0, spine_lean = 0, spine_twist = 0, chest_lean = 0;
  double hip[2] = {0, 0}, knee[2] = {0, 0}, ankle[2] = {0, 0}, toe[2] = {0, 0};
  double shoulder_flex[2] = {0, 0}, shoulder_add[2] = {0, 0}, elbow[2] = {0, 0};
};
constexpr int kLeft = 0, kRight = 1;

// The elbow flexion axis in the upper-arm frame: rest forearm direction x +y.
Vector3d ElbowAxis(const Skeleton& sk, int side) {
  const Eigen::MatrixX3d rest = sk.RestPositions();
  const int el = Idx(side == kLeft ? J::kLeftElbow : J::kRightElbow);
  const int wr = Idx(side == kLeft ? J::kLeftWrist : J::kRightWrist);
  const Vector3d d = (rest.row(wr) - rest.row(el)).transpose().normalized();
  const Vector3d axis = d.cross(Vector3d::UnitY());
  if (axis.norm() < 1e-6) throw std::invalid_argument("motion: forearm along y at rest");
  return axis.normalized();
}

Pose ToPose(const Skeleton& sk, const Angles& a, const Vector3d& root_xy) {
  Pose p = Pose::Rest(kNumStandardJoints);
  p.local_rotations[Idx(J::kPelvis)] = Rz(a.heading) * Rz(a.pelvis_yaw);
  p.local_rotations[Idx(J::kSpine)] = Rz(a.spine_twist) * Rx(a.spine_lean);
  p.local_rotations[Idx(J::kChest)] = Rx(a.chest_lean);
  for (int s = 0; s < 2; ++s) {
    const bool left = s == kLeft;
    p.local_rotations[Idx(left ? J::kLeftHip : J::kRightHip)] = Rx(a.hip[s]);
    p.local_rotations[Idx(left ? J::kLeftKnee : J::kRightKnee)] = Rx(-a.knee[s]);
    p.local_rotations[Idx(left ? J::kLeftAnkle : J::kRightAnkle)] = Rx(a.ankle[s]);
    p.local_rotations[Idx(left ? J::kLeftToe : J::kRightToe)] = Rx(a.toe[s]);
    p.local_rotations[Idx(left ? J::kLeftShoulder : J::kRightShoulder)] =
        Rx(a.shoulder_flex[s]) * Ry(left ? -a.shoulder_add[s] : a.shoulder_add[s]);
    p.local_rotations[Idx(left ? J::kLeftElbow : J::kRightElbow)] =
        Quaterniond(AngleAxisd(a.elbow[s] * kDeg, ElbowAxis(sk, s)));
  }
  for (Quaterniond& q : p.local_rotations) {
    q.normalize();
    if (q.w() < 0) q.coeffs() = -q.coeffs();
  }
  p.root_translation = Vector3d(root_xy.x(), root_xy.y(), 0.0);
  // Ground contact: the lowest ankle / toe joint at its rest height.
  const Eigen::MatrixX3d rest = sk.RestPositions();
  const Eigen::MatrixX3d posed = JointPositions(sk, p);
  double drop = std::numeric_limits<double>::infinity();
  for (J j : {J::kLeftAnkle, J::kLeftToe, J::kRightAnkle, J::kRightToe})
    drop = std::min(drop, posed(Idx(j), 2) - rest(Idx(j), 2));
  p.root_translation.z() = -drop;
  return p;
}

// Walk: duration d seconds; state at time t.
struct Walk {
  double duration;
  double cycle_s = 1.1;  // gait cycle (two steps)
  double hip_amp_deg = 20.0;
  double speed_mps;      // stride / cycle
  double stop_s = 0.35;  // slowing to a stand at the end
  double turn_begin, turn_end;

  Walk(const Skeleton& sk, double d) : duration(d) {
    const Eigen::MatrixX3d rest = sk.RestPositions();
    const double leg = rest(Idx(J::kLeftHip), 2) - rest(Idx(J::kLeftAnkle), 2);
    speed_mps = 4.0 * leg * std::sin(hip_amp_deg * kDeg) / cycle_s;
    stop_s = std::min(stop_s, 0.4 * d);
    turn_begin = 0.15 * d;
    turn_end = std::max(turn_begin + 1e-3, d - stop_s);
  }
  double Envelope(double t) const { return 1.0 - SmoothStep((t - (duration - stop_s)) / stop_s); }
  double Heading(double t) const {
    return 90.0 * SmoothStep((t - turn_begin) / (turn_end - turn_begin));
  }
  // Root xy travelled by time t: midpoint rule on 1 ms steps (deterministic).
  Vector3d Travel(double t) const {
    const int n = std::max(1, static_cast<int>(std::ceil(t / 1e-3)));
    const double dt = t / n;
    Vector3d x = Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      const double tm = (i + 0.5) * dt;
      const double psi = Heading(tm) * kDeg;
      x += dt * speed_mps * Envelope(tm) * Vector3d(-std::sin(psi), std::cos(psi), 0.0);
    }
    return x;
  }
  Angles At(double t) const {
    Angles a;
    const double e = Envelope(t);
    a.heading = Heading(t);
    // Gait phase advances with the speed so the legs slow down with the body.
    const int n = std::max(1, static_cast<int>(std::ceil(t / 1e-3)));
    double phase = 0.0;
    for (int i = 0; i < n; ++i) phase += (t / n) * Envelope((i + 0.5) * t / n);
    phase *= 2.0 * kPi / cycle_s;
    for (int s = 0; s < 2; ++s) {
      const double ph = phase + (s == kLeft ? 0.0 : kPi);  // left leg swings forwards first
      a.hip[s] = e * hip_amp_deg * std::sin(ph);
      // Knee: most flexed in early swing (~60 deg), nearly straight at heel strike.
      a.knee[s] = e * (5.0 + 55.0 * std::pow(std::max(0.0, std::cos(ph + 0.25 * kPi)), 3.0) +
                       10.0 * std::pow(std::max(0.0, std::sin(ph - 0.5 * kPi)), 2.0));
      // Ankle: dorsiflexed in swing, plantarflexed at push-off; toes extend at push-off.
      a.ankle[s] = e * (8.0 * std::max(0.0, std::cos(ph)) -
                        15.0 * std::pow(std::max(0.0, std::cos(ph + 0.5 * kPi + 0.3)), 2.0));
      a.toe[s] = e * 20.0 * std::pow(std::max(0.0, std::cos(ph + 0.5 * kPi)), 4.0);
      // Arms: brought down to 30 deg from the vertical, swinging against the same-side leg.
      a.shoulder_add[s] = e * 20.0;
      a.shoulder_flex[s] = -e * 18.0 * std::sin(ph);
      a.elbow[s] = e * (12.0 + 15.0 * std::max(0.0, -std::sin(ph)));
    }
    a.pelvis_yaw = -e * 5.0 * std::sin(phase);
    a.spine_twist = e * 8.0 * std::sin(phase);
    a.spine_lean = -e * 3.0;  // a slight forward lean while walking
    return a;
  }
};

// Kick with the right leg and arm raise with the left arm; u in [0, 1].
Angles KickAt(double u) {
  Angles a;
  a.hip[kRight] = Keyed({{0, 0}, {0.35, 75}, {0.6, 85}, {1, 0}}, u);
  a.knee[kRight] = Keyed({{0, 0}, {0.35, 105}, {0.6, 15}, {1, 0}}, u);
  a.ankle[kRight] = Keyed({{0, 0}, {0.35, -20}, {0.6, -30}, {1, 0}}, u);
  // Standing leg: knee slightly bent, the ankle compensating so the foot stays flat.
  a.knee[kLeft] = Keyed({{0, 0}, {0.25, 12}, {0.75, 12}, {1, 0}}, u);
  a.ankle[kLeft] = a.knee[kLeft] - a.hip[kLeft];
  a.spine_lean = Keyed({{0, 0}, {0.35, 6}, {0.6, 12}, {1, 0}}, u);
  a.shoulder_flex[kLeft] = Keyed({{0, 0}, {0.4, 100}, {0.6, 100}, {1, 0}}, u);
  a.elbow[kLeft] = Keyed({{0, 0}, {0.1, 0}, {0.45, 115}, {0.6, 115}, {1, 0}}, u);
  a.shoulder_add[kRight] = Keyed({{0, 0}, {0.3, -20}, {0.75, -20}, {1, 0}}, u);  // abducts
  a.elbow[kRight] = Keyed({{0, 0}, {0.3, 25}, {0.75, 25}, {1, 0}}, u);
  return a;
}

void CenterRootPath(std::vector<Pose>* poses) {
  Eigen::Vector2d lo(std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const Pose& p : *poses) {
    lo = lo.cwiseMin(p.root_translation.head<2>());
    hi = hi.cwiseMax(p.root_translation.head<2>());
  }
  const Eigen::Vector2d c = 0.5 * (lo + hi);
  for (Pose& p : *poses) p.root_translation.head<2>() -= c;
}

}  // namespace

const Skeleton& DefaultMotionSkeleton() {
  static const Skeleton skeleton = BodySkeleton(BodyParams::Template());
  return skeleton;
}

std::vector<Pose> WalkWithTurn(const Skeleton& skeleton, int frames, double fps) {
  CheckArgs(skeleton, frames, fps, "WalkWithTurn");
  const Walk walk(skeleton, (frames - 1) / fps);
  std::vector<Pose> poses;
  for (int i = 0; i < frames; ++i) {
    const double t = i / fps;
    poses.push_back(ToPose(skeleton, walk.At(t), walk.Travel(t)));
  }
  CenterRootPath(&poses);
  return poses;
}

std::vector<Pose> WalkWithTurn(int frames, double fps) {
  return WalkWithTurn(DefaultMotionSkeleton(), frames, fps);
}

std::vector<Pose> KickOrArmRaise(const Skeleton& skeleton, int frames, double fps) {
  CheckArgs(skeleton, frames, fps, "KickOrArmRaise");
  std::vector<Pose> poses;
  for (int i = 0; i < frames; ++i)
    poses.push_back(
        ToPose(skeleton, KickAt(static_cast<double>(i) / (frames - 1)), Vector3d::Zero()));
  return poses;
}

std::vector<Pose> KickOrArmRaise(int frames, double fps) {
  return KickOrArmRaise(DefaultMotionSkeleton(), frames, fps);
}

std::vector<Pose> PerformanceMotion(const Skeleton& skeleton, int frames, double fps) {
  CheckArgs(skeleton, frames, fps, "PerformanceMotion");
  if (frames < 10) throw std::invalid_argument("PerformanceMotion: need at least 10 frames");
  const double total = (frames - 1) / fps;
  const double walk_s = kWalkShare * total;
  const Walk walk(skeleton, walk_s);
  const Vector3d end = walk.Travel(walk_s);
  std::vector<Pose> poses;
  for (int i = 0; i < frames; ++i) {
    const double t = i / fps;
    if (t <= walk_s) {
      poses.push_back(ToPose(skeleton, walk.At(t), walk.Travel(t)));
    } else {
      Angles a = KickAt((t - walk_s) / (total - walk_s));
      a.heading = 90.0;
      poses.push_back(ToPose(skeleton, a, end));
    }
  }
  CenterRootPath(&poses);
  return poses;
}

std::vector<Pose> PerformanceMotion(int frames, double fps) {
  return PerformanceMotion(DefaultMotionSkeleton(), frames, fps);
}

double FlexionDeg(const Skeleton& skeleton, const Pose& pose, int joint) {
  if (joint < 0 || joint >= skeleton.num_joints())
    throw std::invalid_argument("FlexionDeg: joint out of range");
  const int parent = skeleton.parents[joint];
  int child = -1;
  for (int j = 0; j < skeleton.num_joints() && child < 0; ++j)
    if (skeleton.parents[j] == joint) child = j;
  if (parent < 0 || child < 0)
    throw std::invalid_argument("FlexionDeg: " + skeleton.names[joint] +
                                " needs a parent and a child");
  const Eigen::MatrixX3d x = JointPositions(skeleton, pose);
  const Vector3d in = (x.row(joint) - x.row(parent)).transpose();
  const Vector3d out = (x.row(child) - x.row(joint)).transpose();
  return std::atan2(in.cross(out).norm(), in.dot(out)) / kDeg;
}

}  // namespace mvcap
