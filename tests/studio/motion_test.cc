#include "studio/motion.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include "deform/skeleton.h"
#include "deform/skinned_mesh.h"
#include "studio/body_generator.h"

namespace mvcap {
namespace {

int Idx(StandardJoint j) { return static_cast<int>(j); }

// Heading of the pelvis (deg): angle of its forward axis from +y, positive to the left (-x).
double HeadingDeg(const Skeleton& sk, const Pose& p) {
  const Eigen::Vector3d fwd = ForwardKinematics(sk, p)[0].linear() * Eigen::Vector3d::UnitY();
  return std::atan2(-fwd.x(), fwd.y()) * 180.0 / M_PI;
}

double MaxFlexion(const Skeleton& sk, const std::vector<Pose>& poses, StandardJoint j) {
  double m = 0.0;
  for (const Pose& p : poses) m = std::max(m, FlexionDeg(sk, p, Idx(j)));
  return m;
}

void ExpectValidPoses(const std::vector<Pose>& poses, int frames) {
  ASSERT_EQ(static_cast<int>(poses.size()), frames);
  for (const Pose& p : poses) {
    ASSERT_EQ(static_cast<int>(p.local_rotations.size()), kNumStandardJoints);
    for (const Eigen::Quaterniond& q : p.local_rotations) {
      EXPECT_NEAR(q.norm(), 1.0, 1e-12);
      EXPECT_GE(q.w(), 0.0);
    }
    EXPECT_TRUE(p.root_translation.allFinite());
  }
}

// Feet: the lowest ankle / toe joint is at its rest height, none below.
void ExpectFeetOnFloor(const Skeleton& sk, const std::vector<Pose>& poses) {
  const Eigen::MatrixX3d rest = sk.RestPositions();
  for (size_t f = 0; f < poses.size(); ++f) {
    const Eigen::MatrixX3d x = JointPositions(sk, poses[f]);
    double lowest = 1e9;
    for (StandardJoint j : {StandardJoint::kLeftAnkle, StandardJoint::kLeftToe,
                            StandardJoint::kRightAnkle, StandardJoint::kRightToe})
      lowest = std::min(lowest, x(Idx(j), 2) - rest(Idx(j), 2));
    EXPECT_NEAR(lowest, 0.0, 1e-9) << "frame " << f;
  }
}

// Hands clear of the trunk, knees and ankles clear of each other (no gross interpenetration
// of the template body's limbs: trunk half-width 0.17 m, wrist radius 0.03 m, knee 0.055 m).
void ExpectLimbsClear(const Skeleton& sk, const std::vector<Pose>& poses) {
  for (size_t f = 0; f < poses.size(); ++f) {
    const Eigen::MatrixX3d x = JointPositions(sk, poses[f]);
    const Eigen::Vector3d a = x.row(Idx(StandardJoint::kPelvis)).transpose();
    const Eigen::Vector3d b = x.row(Idx(StandardJoint::kNeck)).transpose();
    for (StandardJoint w : {StandardJoint::kLeftWrist, StandardJoint::kRightWrist}) {
      const Eigen::Vector3d p = x.row(Idx(w)).transpose();
      const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
      EXPECT_GT((p - (a + t * (b - a))).norm(), 0.2) << "frame " << f;
    }
    EXPECT_GT((x.row(Idx(StandardJoint::kLeftKnee)) - x.row(Idx(StandardJoint::kRightKnee))).norm(),
              0.12)
        << "frame " << f;
    EXPECT_GT(
        (x.row(Idx(StandardJoint::kLeftAnkle)) - x.row(Idx(StandardJoint::kRightAnkle))).norm(),
        0.1)
        << "frame " << f;
  }
}

TEST(Motion, WalkTurnsNinetyDegreesWhileWalking) {
  const Skeleton& sk = DefaultMotionSkeleton();
  const int frames = 60;
  const std::vector<Pose> walk = WalkWithTurn(sk, frames, 25.0);
  ExpectValidPoses(walk, frames);
  EXPECT_NEAR(HeadingDeg(sk, walk.front()), 0.0, 1e-9);
  EXPECT_NEAR(HeadingDeg(sk, walk.back()), 90.0, 1.0);
  // Turning while moving: the heading changes by > 30 deg while the root moves > 0.3 m.
  int mid = frames / 2;
  EXPECT_GT(HeadingDeg(sk, walk[mid]), 20.0);
  EXPECT_LT(HeadingDeg(sk, walk[mid]), 70.0);
  const double travelled =
      (walk.back().root_translation - walk.front().root_translation).head<2>().norm();
  EXPECT_GT(travelled, 1.0);
  // Gait: knees flex 40-75 deg in swing, elbows a little, the arms swing against the legs.
  EXPECT_GT(MaxFlexion(sk, walk, StandardJoint::kLeftKnee), 40.0);
  EXPECT_LT(MaxFlexion(sk, walk, StandardJoint::kLeftKnee), 75.0);
  EXPECT_GT(MaxFlexion(sk, walk, StandardJoint::kRightKnee), 40.0);
  EXPECT_LT(MaxFlexion(sk, walk, StandardJoint::kLeftElbow), 45.0);
  double corr = 0.0, range = 0.0;
  for (const Pose& p : walk) {
    const std::vector<Eigen::Isometry3d> w = ForwardKinematics(sk, p);
    const Eigen::Isometry3d pelvis_from_world = w[0].inverse();
    const double wrist_fwd =
        (pelvis_from_world * w[Idx(StandardJoint::kLeftWrist)].translation()).y();
    const double ankle_fwd =
        (pelvis_from_world * w[Idx(StandardJoint::kLeftAnkle)].translation()).y();
    corr += wrist_fwd * ankle_fwd;
    range = std::max(range, std::abs(wrist_fwd));
  }
  EXPECT_LT(corr, 0.0) << "left arm swings with the left leg";
  EXPECT_GT(range, 0.08);
  ExpectFeetOnFloor(sk, walk);
  ExpectLimbsClear(sk, walk);
}

TEST(Motion, KickAndArmRaiseFlexBeyondNinetyDegrees) {
  const Skeleton& sk = DefaultMotionSkeleton();
  const std::vector<Pose> kick = KickOrArmRaise(sk, 30, 25.0);
  ExpectValidPoses(kick, 30);
  const double knee = MaxFlexion(sk, kick, StandardJoint::kRightKnee);
  const double elbow = MaxFlexion(sk, kick, StandardJoint::kLeftElbow);
  std::cout << "kick: knee " << knee << " deg, elbow " << elbow << " deg\n";
  EXPECT_GT(knee, 90.0);
  EXPECT_LT(knee, 130.0);  // anatomical range (and the calf meets the thigh beyond)
  EXPECT_GT(elbow, 90.0);
  EXPECT_LT(elbow, 145.0);
  // The kicking foot rises well above the floor; the standing foot stays down.
  double right_ankle_max = 0.0, left_ankle_max = 0.0;
  const Eigen::MatrixX3d rest = sk.RestPositions();
  for (const Pose& p : kick) {
    const Eigen::MatrixX3d x = JointPositions(sk, p);
    right_ankle_max = std::max(right_ankle_max, x(Idx(StandardJoint::kRightAnkle), 2));
    left_ankle_max = std::max(left_ankle_max, x(Idx(StandardJoint::kLeftAnkle), 2) -
                                                  rest(Idx(StandardJoint::kLeftAnkle), 2));
  }
  EXPECT_GT(right_ankle_max, 0.5);
  EXPECT_LT(left_ankle_max, 0.01);
  // Starts and ends at rest.
  for (const Pose* p : {&kick.front(), &kick.back()})
    for (const Eigen::Quaterniond& q : p->local_rotations)
      EXPECT_NEAR(q.angularDistance(Eigen::Quaterniond::Identity()), 0.0, 1e-12);
  ExpectFeetOnFloor(sk, kick);
  ExpectLimbsClear(sk, kick);
}

TEST(Motion, PerformanceStaysInTheRingAndIsSmooth) {
  for (const Skeleton* sk : {&DefaultMotionSkeleton()}) {
    for (int frames : {48, 60}) {
      const std::vector<Pose> perf = PerformanceMotion(*sk, frames, 25.0);
      ExpectValidPoses(perf, frames);
      EXPECT_GT(MaxFlexion(*sk, perf, StandardJoint::kRightKnee), 90.0);
      EXPECT_GT(MaxFlexion(*sk, perf, StandardJoint::kLeftElbow), 90.0);
      EXPECT_NEAR(HeadingDeg(*sk, perf.back()), 90.0, 1.0);
      double max_radius = 0.0, max_step = 0.0;
      Eigen::MatrixX3d prev;
      for (size_t f = 0; f < perf.size(); ++f) {
        const Eigen::MatrixX3d x = JointPositions(*sk, perf[f]);
        for (int j = 0; j < x.rows(); ++j)
          max_radius = std::max(max_radius, x.row(j).head<2>().norm());
        if (f > 0) max_step = std::max(max_step, (x - prev).rowwise().norm().maxCoeff());
        prev = x;
      }
      std::cout << frames << " frames: joints within " << max_radius
                << " m of the origin, fastest joint " << max_step * 25.0 << " m/s\n";
      EXPECT_LT(max_radius, 1.5);  // the ring cameras at 3.5 m see the whole body
      double root_radius = 0.0;
      for (const Pose& p : perf)
        root_radius = std::max(root_radius, p.root_translation.head<2>().norm());
      EXPECT_LT(root_radius, 0.5);
      // A kicking foot reaches ~6 m/s; nothing teleports (30 cm per frame at 25 fps).
      EXPECT_LT(max_step, 0.3);
      ExpectFeetOnFloor(*sk, perf);
      ExpectLimbsClear(*sk, perf);
    }
  }
}

// Faces of segment B crossed by an edge of a segment A that is not B, its parent, child or
// sibling (those blend into each other at rest): hands in the trunk, shin in the other leg...
int CrossedFaces(const SkinnedMesh& body, const Eigen::MatrixX3d& V) {
  const Skeleton& sk = body.skeleton;
  auto adjacent = [&](int a, int b) {
    return a == b || sk.parents[a] == b || sk.parents[b] == a || sk.parents[a] == sk.parents[b];
  };
  const Eigen::MatrixX3i& F = body.mesh.F;
  const double cell = 0.05;
  auto key = [&](int x, int y, int z) {
    return (static_cast<int64_t>(x + 1000) * 4096 + (y + 1000)) * 4096 + (z + 1000);
  };
  std::unordered_map<int64_t, std::vector<int>> grid;  // lookups only
  for (int f = 0; f < F.rows(); ++f) {
    Eigen::Vector3d lo = V.row(F(f, 0)), hi = lo;
    for (int k = 1; k < 3; ++k) {
      lo = lo.cwiseMin(V.row(F(f, k)).transpose());
      hi = hi.cwiseMax(V.row(F(f, k)).transpose());
    }
    for (int x = std::floor(lo.x() / cell); x <= std::floor(hi.x() / cell); ++x)
      for (int y = std::floor(lo.y() / cell); y <= std::floor(hi.y() / cell); ++y)
        for (int z = std::floor(lo.z() / cell); z <= std::floor(hi.z() / cell); ++z)
          grid[key(x, y, z)].push_back(f);
  }
  std::vector<char> crossed(F.rows(), 0);
  std::vector<int> stamp(F.rows(), -1);
  int edge_id = 0;
  for (int f0 = 0; f0 < F.rows(); ++f0)
    for (int k0 = 0; k0 < 3; ++k0, ++edge_id) {
      const int u = F(f0, k0), v = F(f0, (k0 + 1) % 3);
      if (u > v) continue;  // each edge once
      const Eigen::Vector3d p = V.row(u), q = V.row(v);
      const Eigen::Vector3d lo = p.cwiseMin(q), hi = p.cwiseMax(q);
      for (int x = std::floor(lo.x() / cell); x <= std::floor(hi.x() / cell); ++x)
        for (int y = std::floor(lo.y() / cell); y <= std::floor(hi.y() / cell); ++y)
          for (int z = std::floor(lo.z() / cell); z <= std::floor(hi.z() / cell); ++z) {
            const auto it = grid.find(key(x, y, z));
            if (it == grid.end()) continue;
            for (int f : it->second) {
              if (stamp[f] == edge_id) continue;
              stamp[f] = edge_id;
              const int lf = body.labels[F(f, 0)];
              if (adjacent(body.labels[u], lf) || adjacent(body.labels[v], lf)) continue;
              // Moller-Trumbore, segment p -> q.
              const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
              const Eigen::Vector3d d = q - p, e1 = b - a, e2 = c - a;
              const Eigen::Vector3d h = d.cross(e2);
              const double det = e1.dot(h);
              if (std::abs(det) < 1e-15) continue;
              const Eigen::Vector3d s = p - a;
              const double bu = s.dot(h) / det;
              const Eigen::Vector3d qq = s.cross(e1);
              const double bv = d.dot(qq) / det;
              const double t = e2.dot(qq) / det;
              if (bu >= 0 && bv >= 0 && bu + bv <= 1 && t >= 0 && t <= 1) crossed[f] = 1;
            }
          }
    }
  return static_cast<int>(std::count(crossed.begin(), crossed.end(), 1));
}

TEST(Motion, TemplateBodyBarelyInterpenetrates) {
  const SkinnedMesh body = GenerateBody(BodyParams::Template());
  EXPECT_EQ(CrossedFaces(body, body.mesh.V), 0);  // the rest surface is embedded
  // The check sees a gross interpenetration: the left arm swung 80 deg into the trunk.
  Pose bad = Pose::Rest(kNumStandardJoints);
  bad.local_rotations[Idx(StandardJoint::kLeftShoulder)] =
      Eigen::Quaterniond(Eigen::AngleAxisd(-80.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()));
  const int gross = CrossedFaces(body, SkinVertices(body, bad));
  EXPECT_GT(gross, 10);
  const std::vector<Pose> perf = PerformanceMotion(body.skeleton, 60, 25.0);
  int worst = 0;
  for (const Pose& p : perf) worst = std::max(worst, CrossedFaces(body, SkinVertices(body, p)));
  std::cout << "worst frame: " << worst << " of " << body.mesh.F.rows()
            << " faces crossed by a non-adjacent segment\n";
  // "A little" at most: a handful of faces, well under the gross case.
  EXPECT_LE(worst, 3) << "gross interpenetration crosses " << gross;
}

TEST(Motion, WorksForTheScanSkeletonToo) {
  const Skeleton sk = BodySkeleton(BodyParams::Scan());
  const std::vector<Pose> perf = PerformanceMotion(sk, 50, 25.0);
  EXPECT_GT(MaxFlexion(sk, perf, StandardJoint::kRightKnee), 90.0);
  EXPECT_GT(MaxFlexion(sk, perf, StandardJoint::kLeftElbow), 90.0);
  ExpectFeetOnFloor(sk, perf);
}

TEST(Motion, Deterministic) {
  const std::vector<Pose> a = PerformanceMotion(60, 25.0);
  const std::vector<Pose> b = PerformanceMotion(60, 25.0);
  ASSERT_EQ(a.size(), b.size());
  for (size_t f = 0; f < a.size(); ++f) {
    EXPECT_TRUE(a[f].root_translation == b[f].root_translation);
    for (int j = 0; j < kNumStandardJoints; ++j)
      EXPECT_TRUE(a[f].local_rotations[j].coeffs() == b[f].local_rotations[j].coeffs());
  }
}

TEST(Motion, RejectsBadArguments) {
  EXPECT_THROW(WalkWithTurn(1, 25.0), std::invalid_argument);
  EXPECT_THROW(WalkWithTurn(10, 0.0), std::invalid_argument);
  Skeleton sk = DefaultMotionSkeleton();
  sk.names.pop_back();
  sk.parents.pop_back();
  sk.rest_offsets.pop_back();
  EXPECT_THROW(KickOrArmRaise(sk, 10, 25.0), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
