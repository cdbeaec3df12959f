#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <set>
#include <tuple>

#include "deform/skinned_mesh.h"
#include "studio/body_generator.h"
#include "tests/studio/mesh_checks.h"

namespace mvcap {
namespace {

struct Generated {
  SkinnedMesh body;
  BodyReport report;
};

const Generated& TemplateBody() {
  static const Generated* g = [] {
    auto* out = new Generated;
    out->body = GenerateBody(BodyParams::Template(), &out->report);
    return out;
  }();
  return *g;
}

const Generated& ScanBody() {
  static const Generated* g = [] {
    auto* out = new Generated;
    out->body = GenerateBody(BodyParams::Scan(), &out->report);
    return out;
  }();
  return *g;
}

void ExpectClosedGenusZero(const SkinnedMesh& b) {
  const test::Topology t = test::CheckTopology(b.mesh.V, b.mesh.F);
  EXPECT_TRUE(t.edges_two_faces_opposite) << t.first_problem;
  EXPECT_TRUE(t.vertex_fans_single) << t.first_problem;
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.euler, 2);
}

TEST(BodyGenerator, TemplateIsClosedOrientedGenusZero) {
  const Generated& g = TemplateBody();
  std::cout << g.report.BriefReport() << "\n";
  ExpectClosedGenusZero(g.body);
  EXPECT_EQ(g.report.inverted_faces, 0);
}

TEST(BodyGenerator, ScanIsClosedOrientedGenusZero) {
  const Generated& g = ScanBody();
  std::cout << g.report.BriefReport() << "\n";
  ExpectClosedGenusZero(g.body);
  EXPECT_EQ(g.report.inverted_faces, 0);
}

TEST(BodyGenerator, TriangleCountsInRange) {
  const int nt = static_cast<int>(TemplateBody().body.mesh.F.rows());
  const int ns = static_cast<int>(ScanBody().body.mesh.F.rows());
  EXPECT_GE(nt, 2000);
  EXPECT_LE(nt, 5000);
  EXPECT_GE(ns, 20000);
  EXPECT_LE(ns, 40000);
}

TEST(BodyGenerator, VolumeAndHeightPlausible) {
  const SkinnedMesh& t = TemplateBody().body;
  const SkinnedMesh& s = ScanBody().body;
  const double vt = test::Volume(t.mesh.V, t.mesh.F);
  const double vs = test::Volume(s.mesh.V, s.mesh.F);
  // A 1.75 m adult of 55-95 kg at ~1000 kg/m^3.
  EXPECT_GT(vt, 0.05);
  EXPECT_LT(vt, 0.1);
  EXPECT_GT(vs, vt);  // taller and more girth
  EXPECT_LT(vs, 0.13);
  constexpr double kHeightTolerance_m = 0.015;  // the head top is polygonized, not exact
  EXPECT_NEAR(t.mesh.V.col(2).maxCoeff(), 1.75, kHeightTolerance_m);
  EXPECT_NEAR(s.mesh.V.col(2).maxCoeff(), 1.84, kHeightTolerance_m);
  EXPECT_GT(s.mesh.V.col(2).maxCoeff() - t.mesh.V.col(2).maxCoeff(), 0.06);
  // Soles on the floor.
  EXPECT_EQ(t.mesh.V.col(2).minCoeff(), 0.0);
  EXPECT_EQ(s.mesh.V.col(2).minCoeff(), 0.0);
  // Facing +y: the toes are in front (+y) of the heels; the left hand is on -x.
  const int lw = static_cast<int>(StandardJoint::kLeftWrist);
  EXPECT_LT(t.skeleton.RestPositions()(lw, 0), -0.4);
  const Eigen::MatrixX3d j = t.skeleton.RestPositions();
  EXPECT_GT(j(static_cast<int>(StandardJoint::kLeftToe), 1),
            j(static_cast<int>(StandardJoint::kLeftAnkle), 1));
}

TEST(BodyGenerator, EveryJointInsideTheSurface) {
  for (const Generated* g : {&TemplateBody(), &ScanBody()}) {
    const Eigen::MatrixX3d joints = g->body.skeleton.RestPositions();
    for (int j = 0; j < joints.rows(); ++j) {
      const double w =
          test::WindingNumber(g->body.mesh.V, g->body.mesh.F, joints.row(j).transpose());
      EXPECT_NEAR(w, 1.0, 1e-6) << g->body.skeleton.names[j];
    }
    // And a point beside the hips, between the arm and the thigh, is outside.
    const double w =
        test::WindingNumber(g->body.mesh.V, g->body.mesh.F, Eigen::Vector3d(-0.35, 0.0, 0.85));
    EXPECT_NEAR(w, 0.0, 1e-6);
  }
}

TEST(BodyGenerator, EverySegmentLabelledAndWeightsValid) {
  for (const Generated* g : {&TemplateBody(), &ScanBody()}) {
    const SkinnedMesh& b = g->body;
    ASSERT_EQ(b.skeleton.num_joints(), kNumStandardJoints);
    std::vector<int> count(kNumStandardJoints, 0);
    for (int l : b.labels) ++count[l];
    for (int j = 0; j < kNumStandardJoints; ++j)
      EXPECT_GT(count[j], 5) << "segment " << b.skeleton.names[j] << " has no vertices";
    constexpr double kSumTolerance = 1e-12;
    for (int i = 0; i < b.num_vertices(); ++i) {
      double sum = 0.0;
      int used = 0;
      double label_weight = 0.0, max_weight = 0.0;
      for (int k = 0; k < kMaxSkinInfluences; ++k) {
        if (b.weight_joints(i, k) < 0) continue;
        ++used;
        EXPECT_GT(b.weights(i, k), 0.0);
        sum += b.weights(i, k);
        max_weight = std::max(max_weight, b.weights(i, k));
        if (b.weight_joints(i, k) == b.labels[i]) label_weight = b.weights(i, k);
      }
      ASSERT_GE(used, 1);
      ASSERT_NEAR(sum, 1.0, kSumTolerance) << "vertex " << i;
      ASSERT_EQ(label_weight, max_weight) << "vertex " << i << ": label is not the top weight";
    }
  }
}

TEST(BodyGenerator, WeightsAreSmoothAcrossEdges) {
  // Two segments blend as 1 / (1 + exp(-(d_a - d_b) / tau)) with 1-Lipschitz distances, so a
  // weight changes by at most |edge| / (2 tau) along an edge (to first order).
  const std::pair<const Generated*, BodyParams> cases[] = {
      {&TemplateBody(), BodyParams::Template()}, {&ScanBody(), BodyParams::Scan()}};
  for (const auto& [g, params] : cases) {
    const SkinnedMesh& b = g->body;
    const double tau = params.skin_falloff_m * params.height_m / 1.75;
    Eigen::MatrixXd W = Eigen::MatrixXd::Zero(b.num_vertices(), kNumStandardJoints);
    for (int i = 0; i < b.num_vertices(); ++i)
      for (int k = 0; k < kMaxSkinInfluences; ++k)
        if (b.weight_joints(i, k) >= 0) W(i, b.weight_joints(i, k)) = b.weights(i, k);
    double worst_ratio = 0.0, worst_jump = 0.0;
    for (int f = 0; f < b.mesh.F.rows(); ++f)
      for (int k = 0; k < 3; ++k) {
        const int u = b.mesh.F(f, k), v = b.mesh.F(f, (k + 1) % 3);
        const double jump = (W.row(u) - W.row(v)).cwiseAbs().maxCoeff();
        const double bound = (b.mesh.V.row(u) - b.mesh.V.row(v)).norm() / (2.0 * tau);
        worst_ratio = std::max(worst_ratio, jump / bound);
        worst_jump = std::max(worst_jump, jump);
      }
    std::cout << "largest weight jump along an edge " << worst_jump << ", " << worst_ratio
              << " x the Lipschitz bound\n";
    constexpr double kSlack = 1.5;  // second-order terms and the 4-influence truncation
    EXPECT_LT(worst_ratio, kSlack);
  }
}

TEST(BodyGenerator, SkinningTheRestPoseReturnsTheRestVertices) {
  const SkinnedMesh& b = TemplateBody().body;
  const Eigen::MatrixX3d V = SkinVertices(b, Pose::Rest(b.skeleton.num_joints()));
  EXPECT_TRUE((V.array() == b.mesh.V.array()).all());
}

TEST(BodyGenerator, TrianglesAreWellShaped) {
  for (const Generated* g : {&TemplateBody(), &ScanBody()}) {
    std::vector<double> a = test::MinAnglesDeg(g->body.mesh.V, g->body.mesh.F);
    std::sort(a.begin(), a.end());
    const double median = a[a.size() / 2];
    const double p01 = a[a.size() / 100];
    std::cout << "min angle: median " << median << " deg, 1st percentile " << p01
              << " deg, smallest " << a.front() << " deg\n";
    EXPECT_GT(median, 35.0);
    EXPECT_GT(p01, 10.0);
  }
}

TEST(BodyGenerator, Deterministic) {
  const SkinnedMesh b = GenerateBody(BodyParams::Template());
  const SkinnedMesh& a = TemplateBody().body;
  ASSERT_EQ(a.mesh.V.rows(), b.mesh.V.rows());
  ASSERT_EQ(a.mesh.F.rows(), b.mesh.F.rows());
  EXPECT_TRUE((a.mesh.V.array() == b.mesh.V.array()).all());
  EXPECT_TRUE((a.mesh.F.array() == b.mesh.F.array()).all());
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_TRUE((a.weights.array() == b.weights.array()).all());
  EXPECT_TRUE((a.weight_joints.array() == b.weight_joints.array()).all());
}

TEST(BodyGenerator, SeedChangesOnlyTheDetail) {
  BodyParams p = BodyParams::Scan();
  p.grid_spacing_m = 0.02;  // cheaper; the property does not depend on resolution
  p.target_triangles = 3000;
  const SkinnedMesh a = GenerateBody(p);
  p.seed += 1;
  const SkinnedMesh b = GenerateBody(p);
  EXPECT_FALSE(a.mesh.V.rows() == b.mesh.V.rows() && (a.mesh.V.array() == b.mesh.V.array()).all());
  // Same skeleton up to the floor shift (< 1 mm, set by the bumps under the soles).
  const Eigen::MatrixX3d ja = a.skeleton.RestPositions(), jb = b.skeleton.RestPositions();
  EXPECT_LT((ja - jb).cwiseAbs().maxCoeff(), 0.004);
}

Eigen::Vector3d ClosestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  // Ericson, Real-Time Collision Detection, 5.1.5.
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

TEST(BodyGenerator, ScanHasFineDetail) {
  // The same scan without bumps: the bumpy surface deviates from it by about the requested
  // amplitude (RMS half of it by construction), no more.
  BodyParams p = BodyParams::Scan();
  p.surface_detail_m = 0.0;
  const SkinnedMesh smooth = GenerateBody(p);
  const SkinnedMesh& bumpy = ScanBody().body;
  // Undo the floor shifts (they differ by the bumps under the soles).
  const double dz = smooth.skeleton.RestPositions()(0, 2) - bumpy.skeleton.RestPositions()(0, 2);
  // Vertex -> faces, and a hash grid of the smooth vertices.
  std::vector<std::vector<int>> faces_of(smooth.num_vertices());
  for (int f = 0; f < smooth.mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) faces_of[smooth.mesh.F(f, k)].push_back(f);
  const double cell = 0.03;
  auto key = [&](const Eigen::Vector3d& x) {
    return std::make_tuple(static_cast<int>(std::floor(x.x() / cell)),
                           static_cast<int>(std::floor(x.y() / cell)),
                           static_cast<int>(std::floor(x.z() / cell)));
  };
  std::map<std::tuple<int, int, int>, std::vector<int>> grid;
  for (int i = 0; i < smooth.num_vertices(); ++i)
    grid[key(smooth.mesh.V.row(i).transpose())].push_back(i);
  double sum2 = 0.0, worst = 0.0;
  for (int i = 0; i < bumpy.num_vertices(); ++i) {
    Eigen::Vector3d x = bumpy.mesh.V.row(i).transpose();
    x.z() += dz;
    const auto [cx, cy, cz] = key(x);
    double best = 1e9;
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        for (int c = -1; c <= 1; ++c) {
          const auto it = grid.find({cx + a, cy + b, cz + c});
          if (it == grid.end()) continue;
          for (int v : it->second)
            for (int f : faces_of[v]) {
              const Eigen::Vector3d q =
                  ClosestOnTriangle(x, smooth.mesh.V.row(smooth.mesh.F(f, 0)).transpose(),
                                    smooth.mesh.V.row(smooth.mesh.F(f, 1)).transpose(),
                                    smooth.mesh.V.row(smooth.mesh.F(f, 2)).transpose());
              best = std::min(best, (x - q).norm());
            }
        }
    sum2 += best * best;
    worst = std::max(worst, best);
  }
  const double rms = std::sqrt(sum2 / bumpy.num_vertices());
  std::cout << "scan detail: RMS " << rms * 1e3 << " mm, max " << worst * 1e3 << " mm\n";
  const double amplitude = BodyParams::Scan().surface_detail_m;
  EXPECT_GT(rms, 0.3 * amplitude);
  EXPECT_LT(rms, 1.0 * amplitude);
  EXPECT_LT(worst, 3.0 * amplitude);
}

TEST(BodyParams, CheckRejectsBadValues) {
  BodyParams p;
  p.height_m = 0.2;
  EXPECT_THROW(p.Check(), std::invalid_argument);
  p = BodyParams();
  p.target_triangles = 3;
  EXPECT_THROW(p.Check(), std::invalid_argument);
  EXPECT_NO_THROW(BodyParams::Template().Check());
  EXPECT_NO_THROW(BodyParams::Scan().Check());
}

}  // namespace
}  // namespace mvcap
