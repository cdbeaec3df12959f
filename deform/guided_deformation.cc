#include "deform/guided_deformation.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <queue>
#include <set>
#include <stdexcept>

#include "core/clock.h"
#include "deform/internal/streamed_array.h"
#include "deform/laplacian.h"
#include "deform/low_rank_marker_edit.h"

namespace mvcap {
namespace {

// K unit quaternions (w, x, y, z) of no rotation.
Eigen::MatrixX4d IdentityQuaternions(int K) {
  Eigen::MatrixX4d q = Eigen::MatrixX4d::Zero(K, 4);
  q.col(0).setOnes();
  return q;
}

// Chooses the sign of each marker quaternion (rows of q, K x 4): the sign of the previous
// frame's (prev, or nullptr) when every marker turned less than kSignFollowDeg since then;
// otherwise (the first frame, or frames far apart) the hemisphere of the markers' mean
// rotation (the principal eigenvector of sum q_k q_kᵀ). Only relative signs matter (q d q̄ does
// not see a common sign). Signs by w >= 0 alone would split markers whose rotation from the
// reference is near 180 degrees (a performer facing the other way than in the reference pose)
// into opposite hemispheres, and their harmonic blend would cancel.
void OrientSigns(const Eigen::MatrixX4d* prev, Eigen::MatrixX4d* q) {
  constexpr double kSignFollowDeg = 120.0;
  const double min_dot = std::cos(0.5 * kSignFollowDeg * M_PI / 180.0);
  if (prev) {
    const Eigen::VectorXd dots = (q->array() * prev->array()).rowwise().sum();
    if ((dots.array().abs() >= min_dot).all()) {
      for (Eigen::Index k = 0; k < q->rows(); ++k)
        if (dots[k] < 0) q->row(k) = -q->row(k);
      return;
    }
  }
  const Eigen::Matrix4d scatter = q->transpose() * *q;
  const Eigen::Vector4d mean =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(scatter).eigenvectors().col(3);
  for (Eigen::Index k = 0; k < q->rows(); ++k)
    if (q->row(k).dot(mean) < 0) q->row(k) = -q->row(k);
}

// Smallest <q_j, q_k> over pairs of marker quaternions (K x 4, w x y z, signs from
// OrientSigns): the cosine of half the largest rotation between two markers. The harmonic
// interpolation is invariant under a common left factor (sum_k H_ik q0 q_k = q0 sum_k H_ik q_k,
// and |q0 x| = |x|), so only rotations of markers relative to each other make the interpolated
// quaternions collapse (the candy wrapper); a turn of the whole body does not.
double MinAlignment(const Eigen::MatrixX4d& q) {
  const Eigen::MatrixXd gram = q * q.transpose();
  return gram.minCoeff();
}

int FindRoot(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

// Kruskal's minimal spanning tree of the complete graph on the points (Euclidean lengths).
Eigen::MatrixX2i MinimalSpanningTree(const Eigen::MatrixX3d& P) {
  const int K = static_cast<int>(P.rows());
  struct Edge {
    double length;
    int a, b;
  };
  std::vector<Edge> edges;
  edges.reserve(static_cast<size_t>(K) * (K - 1) / 2);
  for (int a = 0; a < K; ++a)
    for (int b = a + 1; b < K; ++b) edges.push_back({(P.row(a) - P.row(b)).norm(), a, b});
  std::sort(edges.begin(), edges.end(), [](const Edge& x, const Edge& y) {
    return x.length < y.length ||
           (x.length == y.length && (x.a < y.a || (x.a == y.a && x.b < y.b)));
  });
  std::vector<int> parent(K);
  std::iota(parent.begin(), parent.end(), 0);
  Eigen::MatrixX2i tree(std::max(K - 1, 0), 2);
  int count = 0;
  for (const Edge& e : edges) {
    const int ra = FindRoot(parent, e.a), rb = FindRoot(parent, e.b);
    if (ra == rb) continue;
    parent[ra] = rb;
    tree(count, 0) = e.a;
    tree(count, 1) = e.b;
    if (++count == K - 1) break;
  }
  return tree;
}

// Rotation R minimising sum_i w_i |R a_i - b_i|^2 (Kabsch, no centring: a, b are edge vectors).
Eigen::Quaterniond FitRotation(const std::vector<Eigen::Vector3d>& a,
                               const std::vector<Eigen::Vector3d>& b,
                               const std::vector<double>& w) {
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) C += w[i] * b[i] * a[i].transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1.0;
  const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
  return Eigen::Quaterniond(R).normalized();
}

// The rotation R maximising trace(Rᵀ C) (the rotation of the polar decomposition of C, e.g.
// C = sum w b aᵀ for edges a mapped to b), from the start q: the iteration of Mueller et al.,
// "A robust method to extract the rotational part of deformations" (2016), which turns R about
// (sum_c r_c x c_c) / |sum_c r_c . c_c| over the columns until the turn is below 1e-6 rad or
// after max_turns turns. Each turn increases trace(Rᵀ C); its convergence is linear, slow where
// the one-ring is flat (C of rank 2): 8.3 turns per vertex on average to 1e-6 rad on a bent
// cylinder.
Eigen::Quaterniond RotationOfEdges(const Eigen::Matrix3d& C, Eigen::Quaterniond q, int max_turns) {
  for (int iteration = 0; iteration < max_turns; ++iteration) {
    const Eigen::Matrix3d R = q.toRotationMatrix();
    const Eigen::Vector3d omega =
        (R.col(0).cross(C.col(0)) + R.col(1).cross(C.col(1)) + R.col(2).cross(C.col(2))) /
        (std::abs(R.col(0).dot(C.col(0)) + R.col(1).dot(C.col(1)) + R.col(2).dot(C.col(2))) +
         1e-300);
    const double angle = omega.norm();
    if (!(angle > 1e-6)) break;
    // exp(omega) as a quaternion; its first order (1, omega / 2) normalized below 0.05 rad.
    Eigen::Quaterniond turn;
    if (angle < 0.05)
      turn = Eigen::Quaterniond(1.0, 0.5 * omega.x(), 0.5 * omega.y(), 0.5 * omega.z());
    else
      turn = Eigen::Quaterniond(Eigen::AngleAxisd(angle, omega / angle));
    q = (turn * q).normalized();
  }
  return q;
}

// Turns of RotationOfEdges per vertex and local rigidity round. The local step of the
// as-rigid-as-possible iteration needs no exact rotation: any turn that increases trace(Rᵀ C)
// lowers the energy, and the next round starts from this one's rotation.
constexpr int kRigidityTurns = 3;

// The rigid transform (R, t) minimising sum_k w_k |R a_k + t - b_k|^2 (Kabsch about the
// weighted centroids, no scale): b_from_a. a, b: K x 3.
void FitRigid(const Eigen::MatrixX3d& a, const Eigen::MatrixX3d& b, const Eigen::VectorXd& w,
              Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  const double wsum = w.sum();
  const Eigen::RowVector3d ca = (w.asDiagonal() * a).colwise().sum() / wsum;
  const Eigen::RowVector3d cb = (w.asDiagonal() * b).colwise().sum() / wsum;
  const Eigen::Matrix3d C = (b.rowwise() - cb).transpose() * w.asDiagonal() * (a.rowwise() - ca);
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1.0;
  *R = svd.matrixU() * D * svd.matrixV().transpose();
  *t = cb.transpose() - *R * ca.transpose();
}

// Fused step (2): Qn (n x 4) = normalized (Ht^T q); Drot (n x 3) = q d q̄ per row; with
// kDisp also Disp (n x 3) = Ht^T disp_markers (the harmonic blend of K x 3 marker
// displacements, for the mixed-precision predictor) from the same read of the basis.
// Inlined into the entry points below, each compiled for AVX2+FMA and the baseline.
template <typename Scalar, bool kDisp>
__attribute__((always_inline)) inline void InterpolateAndRotateImpl(
    Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>> Ht,
    const Eigen::MatrixX4d& q_markers, const Eigen::MatrixX3d* disp_markers,
    const Eigen::MatrixXd& d, Eigen::MatrixXd* Qn, Eigen::MatrixXd* Drot, Eigen::MatrixXd* Disp) {
  const int K = static_cast<int>(Ht.rows());
  const int n = static_cast<int>(Ht.cols());
  // Marker quaternions interleaved (w x y z per marker) in the basis' scalar type.
  Eigen::Matrix<Scalar, 4, Eigen::Dynamic> qm = q_markers.transpose().cast<Scalar>();
  const Scalar* qmd = qm.data();
  // Marker displacements, one contiguous column per coordinate (three dot products of length
  // K per vertex, 8 wide).
  Eigen::Matrix<Scalar, Eigen::Dynamic, 3> dm;
  if constexpr (kDisp) dm = disp_markers->template cast<Scalar>();
  const Scalar* dmx = kDisp ? dm.col(0).data() : nullptr;
  const Scalar* dmy = kDisp ? dm.col(1).data() : nullptr;
  const Scalar* dmz = kDisp ? dm.col(2).data() : nullptr;
  double* px = kDisp ? Disp->col(0).data() : nullptr;
  double* py = kDisp ? Disp->col(1).data() : nullptr;
  double* pz = kDisp ? Disp->col(2).data() : nullptr;
  const double* dx = d.col(0).data();
  const double* dy = d.col(1).data();
  const double* dz = d.col(2).data();
  double* ox = Drot->col(0).data();
  double* oy = Drot->col(1).data();
  double* oz = Drot->col(2).data();
  double* qw = Qn->col(0).data();
  double* qx = Qn->col(1).data();
  double* qy = Qn->col(2).data();
  double* qz = Qn->col(3).data();
  for (int i = 0; i < n; ++i) {
    const Scalar* h = Ht.data() + static_cast<Eigen::Index>(i) * K;
    // Four independent partial sums (markers k mod 4), so the multiply-adds do not wait on
    // each other; each is a 4-wide (w x y z) vector operation.
    Scalar acc[4][4] = {};
    int k = 0;
    for (; k + 4 <= K; k += 4)
      for (int u = 0; u < 4; ++u)
        for (int c = 0; c < 4; ++c) acc[u][c] += h[k + u] * qmd[4 * (k + u) + c];
    for (; k < K; ++k)
      for (int c = 0; c < 4; ++c) acc[0][c] += h[k] * qmd[4 * k + c];
    if constexpr (kDisp) {
      // A separate loop (h is in L1 now), so the quaternions round as without it.
      Scalar sx[8] = {}, sy[8] = {}, sz[8] = {};
      int kd = 0;
      for (; kd + 8 <= K; kd += 8)
        for (int l = 0; l < 8; ++l) {
          sx[l] += h[kd + l] * dmx[kd + l];
          sy[l] += h[kd + l] * dmy[kd + l];
          sz[l] += h[kd + l] * dmz[kd + l];
        }
      for (; kd < K; ++kd) {
        sx[0] += h[kd] * dmx[kd];
        sy[0] += h[kd] * dmy[kd];
        sz[0] += h[kd] * dmz[kd];
      }
      Scalar tx = 0, ty = 0, tz = 0;
      for (int l = 0; l < 8; ++l) {
        tx += sx[l];
        ty += sy[l];
        tz += sz[l];
      }
      px[i] = tx;
      py[i] = ty;
      pz[i] = tz;
    }
    const Scalar a0 = (acc[0][0] + acc[1][0]) + (acc[2][0] + acc[3][0]);
    const Scalar a1 = (acc[0][1] + acc[1][1]) + (acc[2][1] + acc[3][1]);
    const Scalar a2 = (acc[0][2] + acc[1][2]) + (acc[2][2] + acc[3][2]);
    const Scalar a3 = (acc[0][3] + acc[1][3]) + (acc[2][3] + acc[3][3]);
    const double inv =
        1.0 / std::sqrt(double(a0) * a0 + double(a1) * a1 + double(a2) * a2 + double(a3) * a3);
    const double w = a0 * inv, x = a1 * inv, y = a2 * inv, z = a3 * inv;
    qw[i] = w;
    qx[i] = x;
    qy[i] = y;
    qz[i] = z;
    // v' = v + w t + (q_v x t), t = 2 (q_v x v)
    const double tx = 2 * (y * dz[i] - z * dy[i]);
    const double ty = 2 * (z * dx[i] - x * dz[i]);
    const double tz = 2 * (x * dy[i] - y * dx[i]);
    ox[i] = dx[i] + w * tx + (y * tz - z * ty);
    oy[i] = dy[i] + w * ty + (z * tx - x * tz);
    oz[i] = dz[i] + w * tz + (x * ty - y * tx);
  }
}

// disp_markers == nullptr: no displacement blend (Disp untouched).
__attribute__((target_clones("arch=x86-64-v3", "default"))) void InterpolateAndRotate(
    Eigen::Map<const Eigen::MatrixXf> Ht, const Eigen::MatrixX4d& q_markers,
    const Eigen::MatrixX3d* disp_markers, const Eigen::MatrixXd& d, Eigen::MatrixXd* Qn,
    Eigen::MatrixXd* Drot, Eigen::MatrixXd* Disp) {
  if (disp_markers)
    InterpolateAndRotateImpl<float, true>(Ht, q_markers, disp_markers, d, Qn, Drot, Disp);
  else
    InterpolateAndRotateImpl<float, false>(Ht, q_markers, nullptr, d, Qn, Drot, nullptr);
}

__attribute__((target_clones("arch=x86-64-v3", "default"))) void InterpolateAndRotate(
    Eigen::Map<const Eigen::MatrixXd> Ht, const Eigen::MatrixX4d& q_markers,
    const Eigen::MatrixX3d* disp_markers, const Eigen::MatrixXd& d, Eigen::MatrixXd* Qn,
    Eigen::MatrixXd* Drot, Eigen::MatrixXd* Disp) {
  if (disp_markers)
    InterpolateAndRotateImpl<double, true>(Ht, q_markers, disp_markers, d, Qn, Drot, Disp);
  else
    InterpolateAndRotateImpl<double, false>(Ht, q_markers, nullptr, d, Qn, Drot, nullptr);
}

}  // namespace

void GuidedDeformation::Options::Check() const {
  if (!(constraint_weight > 0) || !std::isfinite(constraint_weight))
    throw std::invalid_argument("GuidedDeformation::Options: constraint_weight must be > 0");
  if (!(rereference_angle_deg > 0 && rereference_angle_deg < 360))
    throw std::invalid_argument(
        "GuidedDeformation::Options: rereference_angle_deg not in (0, 360)");
  if (!(volume_tolerance > 0 && volume_tolerance < 0.5))
    throw std::invalid_argument("GuidedDeformation::Options: volume_tolerance not in (0, 0.5)");
  if (max_flip_repair_rounds < 1)
    throw std::invalid_argument("GuidedDeformation::Options: max_flip_repair_rounds must be >= 1");
  if (max_volume_iterations < 1)
    throw std::invalid_argument("GuidedDeformation::Options: max_volume_iterations must be >= 1");
  if (refinement_steps < 0)
    throw std::invalid_argument("GuidedDeformation::Options: refinement_steps must be >= 0");
  if (!(refine_above_m > 0))
    throw std::invalid_argument("GuidedDeformation::Options: refine_above_m must be > 0");
  if (editable && mixed_precision)
    throw std::invalid_argument("GuidedDeformation::Options: editable excludes mixed_precision");
  if (local_rigidity_rounds < 0)
    throw std::invalid_argument("GuidedDeformation::Options: local_rigidity_rounds must be >= 0");
  if (local_rigidity_rounds > 0 && mixed_precision)
    throw std::invalid_argument(
        "GuidedDeformation::Options: local_rigidity_rounds excludes mixed_precision");
  if (editable && rotation_regions)
    throw std::invalid_argument("GuidedDeformation::Options: editable excludes rotation_regions");
  if (max_edited_vertices < 1)
    throw std::invalid_argument("GuidedDeformation::Options: max_edited_vertices must be >= 1");
  solver.Check();
}

const char* GuidedDeformation::TerminationName(PrecomputeTermination t) {
  switch (t) {
    case PrecomputeTermination::kNotRun:
      return "not run";
    case PrecomputeTermination::kReady:
      return "ready";
    case PrecomputeTermination::kInvalidInput:
      return "invalid input";
    case PrecomputeTermination::kFactorizationFailed:
      return "factorization failed";
    case PrecomputeTermination::kCollinearMarkers:
      return "collinear markers";
  }
  return "unknown";
}

const char* GuidedDeformation::TerminationName(SolveTermination t) {
  switch (t) {
    case SolveTermination::kNotRun:
      return "not run";
    case SolveTermination::kSolved:
      return "solved";
    case SolveTermination::kInvalidInput:
      return "invalid input";
    case SolveTermination::kNonFinite:
      return "non-finite solution";
  }
  return "unknown";
}

std::string GuidedDeformation::PrecomputeSummary::BriefReport() const {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "GuidedDeformation precompute: %s%s%s, %d vertices, %d triangles, %d markers, "
                "%d component(s), clamped %d edges / %d angles, %d degenerate triangles, "
                "factor nnz %ld + harmonic %ld (%s, %s solve), %.1f MB, %.3f s (laplacian "
                "%.3f, factor %.3f, harmonic %.3f)",
                TerminationName(termination), success ? "" : ": ", success ? "" : message.c_str(),
                num_vertices, num_triangles, num_markers, num_components, num_clamped_edges,
                num_clamped_angles, num_degenerate_triangles, factor_nonzeros,
                harmonic_factor_nonzeros, ordering.c_str(),
                mixed_precision ? "mixed-precision" : "double", memory_bytes / 1e6, total_s,
                laplacian_s, factor_s, harmonic_s);
  return buf;
}

std::string GuidedDeformation::FrameSummary::BriefReport() const {
  char buf[448];
  std::snprintf(buf, sizeof(buf),
                "frame: %s%s, max marker rotation %.1f deg (%.1f between markers), volume "
                "%+.2f%% (before correction %+.2f%%), %d flipped triangles, edge distortion %.4f, "
                "%d repaired, marker rms %.2e m, %.3f ms",
                TerminationName(termination), rereferenced ? " (re-referenced)" : "",
                max_rotation_deg, max_relative_rotation_deg, 100 * volume_change,
                100 * volume_change_before_correction, flipped_triangles, edge_distortion,
                repaired_triangles, marker_rms_m, solve_ms);
  return buf;
}

struct GuidedDeformation::Impl {
  Options options;
  int n = 0, K = 0;
  Eigen::MatrixX3d V_rest;
  Eigen::MatrixX3i F;
  Eigen::SparseMatrix<double> L;
  std::vector<int> markers;
  Eigen::VectorXd w2;  // squared positional weights, K
  SparseCholesky solver;
  Eigen::MatrixXd H;  // n x K
  // The basis transposed, K x n column-major (per-vertex weights contiguous), in streamed memory:
  // double when !float_basis, else float.
  StreamedArray<double> Ht;
  StreamedArray<float> Ht_float;
  Eigen::MatrixX2i tree;
  // Local rigidity rounds: the per-vertex rotations from the rest scan of the last round (n x 4
  // quaternions, and matrices), and those of the frame that became the reference (empty until
  // a re-reference).
  Eigen::MatrixXd rigid_q, reference_q;
  std::vector<Eigen::Matrix3d> rigid_R;
  struct RigidityEdge {
    int i, j;
    double w;
    Eigen::Vector3d rest;
  };
  std::vector<RigidityEdge> rigid_edges;
  using RowMajorX3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
  RowMajorX3 rigid_X, rigid_D;  // per-round buffers (kept: no page faults per frame)
  std::vector<std::vector<int>> neighbourhood;  // per marker: markers whose edges define it
  double rest_volume = 0.0;
  std::vector<char> folded_at_rest;  // #F: already a fold-over in the reference scan
  mutable std::vector<double> face_normals, vertex_normals;  // work buffers of FlippedTriangles

  // The original reference.
  Eigen::MatrixX3d template_ref0, offsets0;
  Eigen::MatrixXd d0;
  // The current reference (changes when re-referencing).
  Eigen::MatrixX3d template_ref, offsets;  // offsets: scan marker - template marker, K x 3
  Eigen::MatrixXd d;                       // n x 3 differential coordinates
  // Previous frame.
  bool has_prev = false;
  Eigen::MatrixX3d prev_template;
  Eigen::MatrixX3d prev_V;
  Eigen::MatrixX4d q;  // K x 4 marker quaternions (w x y z) of the last frame
  bool has_prev_q = false;
  // Given rotations (Solve with marker_rotations): those of the current reference relative to
  // the original one (identity until a re-reference), and those of the previous frame, K x 4.
  Eigen::MatrixX4d given_ref, prev_given;
  // Buffers.
  Eigen::MatrixXd Qn, Drot, rhs, X;
  // Mixed precision (options.mixed_precision with a float factor): the system matrix in double
  // for the residuals, and whether X holds the previous Solve's positions (the predictor's
  // base; otherwise V_rest).
  bool mixed = false;
  Eigen::SparseMatrix<double> M;
  bool has_prev_X = false;
  Eigen::MatrixXd X_pred, residual, delta, Disp;  // Disp: harmonic_predictor
  // Vertex adjacency (CSR, from the Laplacian's pattern) and marker flags, for the flip repair.
  std::vector<int> adjacency_start, adjacency;
  std::vector<char> is_marker;
  double mean_edge_length = 0.0;  // of the reference scan, m
  // Marker edits (options.editable): the harmonic factor and basis of Precompute's markers and
  // their squared weights; the position solve's low-rank correction since then.
  SparseCholesky harmonic;
  HarmonicBase harmonic_base;
  Eigen::VectorXd base_w2;
  LowRankDiagonalSolver positions;

  // Fold-overs: triangles whose normal points away (more than 90 degrees) from the
  // area-weighted normal of the triangles around them (those sharing a vertex with it). This is
  // orientation relative to the surrounding surface, which is what a viewer sees as a flip; it
  // needs no reference pose, so it holds across re-referencing.
  std::vector<int> FlippedTriangles(const Eigen::MatrixX3d& V) const {
    const Eigen::Index nf = F.rows(), nv = V.rows();
    face_normals.resize(static_cast<size_t>(3 * nf));
    vertex_normals.assign(static_cast<size_t>(3 * nv), 0.0);
    const double* x = V.col(0).data();
    const double* y = V.col(1).data();
    const double* z = V.col(2).data();
    for (Eigen::Index f = 0; f < nf; ++f) {
      const int i = F(f, 0), j = F(f, 1), k = F(f, 2);
      const double ux = x[j] - x[i], uy = y[j] - y[i], uz = z[j] - z[i];
      const double vx = x[k] - x[i], vy = y[k] - y[i], vz = z[k] - z[i];
      double* n = &face_normals[3 * f];
      n[0] = uy * vz - uz * vy;
      n[1] = uz * vx - ux * vz;
      n[2] = ux * vy - uy * vx;
      for (int v : {i, j, k})
        for (int c = 0; c < 3; ++c) vertex_normals[3 * v + c] += n[c];
    }
    std::vector<int> out;
    for (Eigen::Index f = 0; f < nf; ++f) {
      const double* n = &face_normals[3 * f];
      double dot = 0.0;
      for (int c = 0; c < 3; ++c) {
        const double around = vertex_normals[3 * F(f, 0) + c] + vertex_normals[3 * F(f, 1) + c] +
                              vertex_normals[3 * F(f, 2) + c] - 3.0 * n[c];
        dot += n[c] * around;
      }
      if (dot < 0 && (folded_at_rest.empty() || !folded_at_rest[f]))
        out.push_back(static_cast<int>(f));
    }
    return out;
  }

  // Untangles fold-overs: the vertices of flipped triangles, grown by one ring per round, are
  // relaxed towards the mean of their neighbours (Gauss-Seidel) until no triangle is flipped or
  // the rounds run out. Markers stay fixed for two rounds, then may move too (a fold around a
  // marker vertex cannot open otherwise; the soft constraint gives way by at most five mean edge
  // lengths). Returns the triangles still flipped.
  std::vector<int> RepairFlips(std::vector<int> flipped, Eigen::MatrixX3d* V) const {
    // How far a marker vertex may give way, in mean edge lengths: enough to flatten the spike
    // a marker with an inconsistent target raises (measured: 2 left folds in the demo's
    // tracked motion, 5 opens them all), little enough that it stays near its target.
    constexpr double kMarkerGive = 5.0;
    const Eigen::MatrixX3d solved = *V;
    std::vector<char> in_patch(static_cast<size_t>(n), 0);
    std::vector<int> patch, next;
    for (int round = 1; round <= options.max_flip_repair_rounds && !flipped.empty(); ++round) {
      // The patch only grows: the vertices moved before stay in it.
      for (int f : flipped)
        for (int k = 0; k < 3; ++k)
          if (!in_patch[F(f, k)]) {
            in_patch[F(f, k)] = 1;
            patch.push_back(F(f, k));
          }
      // One more ring around the patch.
      next.clear();
      for (int i : patch)
        for (int a = adjacency_start[i]; a < adjacency_start[i + 1]; ++a)
          if (!in_patch[adjacency[a]]) {
            in_patch[adjacency[a]] = 1;
            next.push_back(adjacency[a]);
          }
      patch.insert(patch.end(), next.begin(), next.end());
      for (int it = 0; it < 10; ++it)
        for (int i : patch) {
          if (is_marker[i] && round <= 2) continue;
          Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
          for (int a = adjacency_start[i]; a < adjacency_start[i + 1]; ++a)
            mean += V->row(adjacency[a]);
          V->row(i) = mean / (adjacency_start[i + 1] - adjacency_start[i]);
          if (is_marker[i]) {
            // A marker gives way by at most kMarkerGive mean edge lengths.
            const Eigen::RowVector3d shift = V->row(i) - solved.row(i);
            const double norm = shift.norm();
            if (norm > kMarkerGive * mean_edge_length)
              V->row(i) = solved.row(i) + shift * (kMarkerGive * mean_edge_length / norm);
          }
        }
      flipped = FlippedTriangles(*V);
    }
    return flipped;
  }

  // The given rotations (from the original reference) relative to the current reference, signs
  // from OrientSigns.
  void GivenMarkerRotations(const Eigen::MatrixX4d& given, Eigen::MatrixX4d* out) const {
    for (int k = 0; k < K; ++k) {
      const Eigen::Quaterniond g(given(k, 0), given(k, 1), given(k, 2), given(k, 3));
      const Eigen::Quaterniond r(given_ref(k, 0), given_ref(k, 1), given_ref(k, 2),
                                 given_ref(k, 3));
      const Eigen::Quaterniond qk = (g.normalized() * r.conjugate()).normalized();
      out->row(k) << qk.w(), qk.x(), qk.y(), qk.z();
    }
    OrientSigns(has_prev_q ? &q : nullptr, out);
  }

  void ComputeMarkerRotations(const Eigen::MatrixX3d& T, Eigen::MatrixX4d* out) const {
    std::vector<Eigen::Vector3d> a, b;
    std::vector<double> w;
    for (int k = 0; k < K; ++k) {
      a.clear();
      b.clear();
      w.clear();
      for (int j : neighbourhood[k]) {
        const Eigen::Vector3d ea = (template_ref.row(j) - template_ref.row(k)).transpose();
        a.push_back(ea);
        b.push_back((T.row(j) - T.row(k)).transpose());
        w.push_back(1.0 / std::max(ea.squaredNorm(), 1e-300));
      }
      const Eigen::Quaterniond qk = FitRotation(a, b, w);
      out->row(k) << qk.w(), qk.x(), qk.y(), qk.z();
    }
    OrientSigns(has_prev_q ? &q : nullptr, out);
  }

  // --- Precompute steps ---

  // The cotangent Laplacian L, the differential coordinates d = L V_rest, the squared marker
  // weights and the Cholesky factor of (LᵀL + AᵀA) (kept in double for the residuals of the
  // mixed-precision solve). Returns false with one line when the factorization fails.
  bool BuildPositionSystem(const Eigen::VectorXd& marker_weights, PrecomputeSummary* s,
                           std::string* error) {
    auto t = std::chrono::steady_clock::now();
    CotangentLaplacianStats stats;
    L = CotangentLaplacian(V_rest, F, &stats);
    s->num_clamped_edges = stats.num_clamped_edges;
    s->num_clamped_angles = stats.num_clamped_angles;
    s->num_degenerate_triangles = stats.num_degenerate_triangles;
    d0 = L * V_rest;
    s->laplacian_s = Seconds(t);

    t = std::chrono::steady_clock::now();
    const double mean_diag = L.diagonal().mean();
    w2.resize(K);
    for (int k = 0; k < K; ++k) {
      const double wk =
          options.constraint_weight * (marker_weights.size() ? marker_weights[k] : 1.0) * mean_diag;
      w2[k] = wk * wk;
    }
    Eigen::SparseMatrix<double> system = L * L;  // L is symmetric
    for (int k = 0; k < K; ++k) system.coeffRef(markers[k], markers[k]) += w2[k];
    system.makeCompressed();
    std::string solver_error;
    SparseCholesky::Options position_solver = options.solver;
    position_solver.single_precision_solve |= options.mixed_precision;
    if (!solver.Factorize(system, position_solver, &solver_error)) {
      *error = "cannot factor (LᵀL + AᵀA): " + solver_error;
      return false;
    }
    mixed = options.mixed_precision && solver.single_precision();
    if (mixed) M = std::move(system);
    s->mixed_precision = mixed;
    s->factor_nonzeros = solver.factor_nonzeros();
    s->ordering = solver.ordering_used();
    s->factor_s = Seconds(t);
    return true;
  }

  // The harmonic basis H (#V x K): L_ff H_f = -L_fc, one factorization with K right-hand sides,
  // and its transposed per-frame copy (float or double). Returns false with one line when the
  // factorization fails.
  bool BuildHarmonicBasis(PrecomputeSummary* s, std::string* error) {
    const auto t = std::chrono::steady_clock::now();
    if (options.given_harmonic_basis) {
      const Eigen::MatrixXd& given = *options.given_harmonic_basis;
      if (given.rows() != n || given.cols() != K || options.editable)
        throw std::invalid_argument(
            "GuidedDeformation: given_harmonic_basis is not #V x K or editable is set");
      H = given;
      options.given_harmonic_basis = nullptr;
      StoreBasisCopy();
      s->harmonic_s = Seconds(t);
      return true;
    }
    // marker_index: the column whose Dirichlet value a vertex takes (its marker, or the marker
    // of its rotation region), -1 for the free vertices.
    std::vector<int> free_index(n, -1), marker_index(n, -1);
    if (options.rotation_regions) marker_index = RotationRegions();
    for (int k = 0; k < K; ++k) marker_index[markers[k]] = k;
    int nf = 0;
    for (int v = 0; v < n; ++v)
      if (marker_index[v] < 0) free_index[v] = nf++;
    std::vector<Eigen::Triplet<double>> ff;
    ff.reserve(static_cast<size_t>(L.nonZeros()));
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(nf, K);
    for (int col = 0; col < L.outerSize(); ++col)
      for (Eigen::SparseMatrix<double>::InnerIterator it(L, col); it; ++it) {
        const int r = static_cast<int>(it.row());
        if (free_index[r] < 0) continue;
        if (free_index[col] >= 0)
          ff.emplace_back(free_index[r], free_index[col], it.value());
        else
          B(free_index[r], marker_index[col]) -= it.value();
      }
    H.resize(n, K);
    if (nf > 0) {
      Eigen::SparseMatrix<double> Lff(nf, nf);
      Lff.setFromTriplets(ff.begin(), ff.end());
      SparseCholesky::Options harmonic_solver = options.solver;
      harmonic_solver.single_precision_solve = false;
      std::string solver_error;
      if (!harmonic.Factorize(Lff, harmonic_solver, &solver_error)) {
        *error = "cannot factor the harmonic system: " + solver_error;
        return false;
      }
      s->harmonic_factor_nonzeros = harmonic.factor_nonzeros();
      Eigen::MatrixXd Hf;
      harmonic.Solve(B, &Hf);
      for (int v = 0; v < n; ++v)
        if (free_index[v] >= 0) H.row(v) = Hf.row(free_index[v]);
      if (!options.editable) harmonic = SparseCholesky();
    }
    for (int v = 0; v < n; ++v) {
      if (marker_index[v] < 0) continue;
      H.row(v).setZero();
      H(v, marker_index[v]) = 1.0;
    }
    options.rotation_regions = nullptr;
    StoreBasisCopy();
    if (options.editable) harmonic_base = {markers, H, free_index, nf > 0 ? &harmonic : nullptr};
    s->harmonic_s = Seconds(t);
    return true;
  }

  // options.rotation_regions, checked: #V marker indices or -1.
  std::vector<int> RotationRegions() const {
    const std::vector<int>& regions = *options.rotation_regions;
    if (static_cast<int>(regions.size()) != n)
      throw std::invalid_argument("GuidedDeformation: rotation_regions is not #V long");
    for (int k : regions)
      if (k < -1 || k >= K)
        throw std::invalid_argument("GuidedDeformation: a rotation region names no marker");
    return regions;
  }

  // The per-frame copy of H, transposed (K x n), float or double.
  void StoreBasisCopy() {
    if (options.float_basis) {
      Ht_float = StreamedArray<float>(static_cast<size_t>(K) * n);
      Eigen::Map<Eigen::MatrixXf>(Ht_float.data(), K, n) = H.transpose().cast<float>();
    } else {
      Ht = StreamedArray<double>(static_cast<size_t>(K) * n);
      Eigen::Map<Eigen::MatrixXd>(Ht.data(), K, n) = H.transpose();
    }
  }

  // Whether the edges from marker k to the markers nb (template_reference rows) span a plane.
  static bool EdgesSpanPlane(const Eigen::MatrixX3d& template_reference, int k,
                             const std::vector<int>& nb) {
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    for (int j : nb) {
      const Eigen::Vector3d e =
          (template_reference.row(j) - template_reference.row(k)).normalized();
      S += e * e.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
    return es.eigenvalues()(1) > 1e-4 * es.eigenvalues()(2);
  }

  // The markers' minimal spanning tree on the reference pose and each marker's neighbourhood
  // for step 1: its tree neighbours, grown ring by ring (breadth first along the tree) until
  // their edges span a plane (a leaf or a marker with collinear edges cannot fix a rotation
  // about that line). Returns false with one line when the markers are collinear.
  bool BuildMarkerNeighbourhoods(const Eigen::MatrixX3d& template_reference, std::string* error) {
    tree = MinimalSpanningTree(template_reference);
    std::vector<std::vector<int>> adj(K);
    for (int e = 0; e < tree.rows(); ++e) {
      adj[tree(e, 0)].push_back(tree(e, 1));
      adj[tree(e, 1)].push_back(tree(e, 0));
    }
    neighbourhood.assign(K, {});
    for (int k = 0; k < K; ++k) {
      std::vector<int> depth(K, -1);
      std::queue<int> queue;
      depth[k] = 0;
      queue.push(k);
      std::vector<int>& nb = neighbourhood[k];
      int current_depth = 0;
      bool spans = false;
      while (!queue.empty()) {
        const int u = queue.front();
        if (depth[u] > current_depth) {
          // Finished a ring: stop if the edges so far span a plane.
          if (nb.size() >= 2 && EdgesSpanPlane(template_reference, k, nb)) {
            spans = true;
            break;
          }
          current_depth = depth[u];
        }
        queue.pop();
        if (u != k) nb.push_back(u);
        for (int v : adj[u])
          if (depth[v] < 0) {
            depth[v] = depth[u] + 1;
            queue.push(v);
          }
      }
      if (!spans && !EdgesSpanPlane(template_reference, k, nb)) {
        *error = "the template markers are collinear; rotations are undetermined";
        return false;
      }
    }
    return true;
  }

  // What the flip check and repair need: the fold-overs already in the reference scan, the
  // vertex adjacency (CSR, from the Laplacian's pattern), the mean edge length and the marker
  // flags.
  void BuildRepairData() {
    std::vector<char> folded(static_cast<size_t>(F.rows()), 0);
    folded_at_rest.clear();
    for (int f : FlippedTriangles(V_rest)) folded[f] = 1;
    folded_at_rest = std::move(folded);
    adjacency_start.assign(static_cast<size_t>(n) + 1, 0);
    adjacency.clear();
    for (int j = 0; j < n; ++j) {
      for (Eigen::SparseMatrix<double>::InnerIterator it(L, j); it; ++it)
        if (it.row() != j) adjacency.push_back(static_cast<int>(it.row()));
      adjacency_start[j + 1] = static_cast<int>(adjacency.size());
    }
    double sum = 0.0;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int k = 0; k < 3; ++k)
        sum += (V_rest.row(F(f, k)) - V_rest.row(F(f, (k + 1) % 3))).norm();
    mean_edge_length = sum / (3.0 * static_cast<double>(std::max<Eigen::Index>(F.rows(), 1)));
    is_marker.assign(static_cast<size_t>(n), 0);
    for (int v : markers) is_marker[v] = 1;
  }

  // Factors, basis and per-frame buffers, bytes (approximate).
  long MemoryBytes() const {
    return solver.factor_bytes() +
           static_cast<long>(sizeof(double)) * (static_cast<long>(n) * K + 16L * n) +
           static_cast<long>(options.float_basis ? sizeof(float) : sizeof(double)) * n * K +
           static_cast<long>(L.nonZeros() + M.nonZeros()) * 12 +
           (mixed ? static_cast<long>(sizeof(double)) * (options.harmonic_predictor ? 12L : 9L) * n
                  : 0L);
  }

  // --- Solve steps ---

  // Step 1: the marker rotations q (K x 4) from the reference, given or fitted to the marker
  // tree; re-references from the previous frame (template markers and solved scan) and
  // recomputes them when two markers turned more than rereference_angle_deg apart.
  void MarkerRotations(const Eigen::MatrixX3d& template_markers, const Eigen::MatrixX4d* given,
                       Eigen::MatrixX4d* q_out, FrameSummary* s) {
    auto rotations = [&] {
      if (given)
        GivenMarkerRotations(*given, q_out);
      else
        ComputeMarkerRotations(template_markers, q_out);
    };
    rotations();
    const double min_w = std::cos(0.5 * options.rereference_angle_deg * M_PI / 180.0);
    if (options.rereference && has_prev && MinAlignment(*q_out) < min_w) {
      template_ref = prev_template;
      d = L * prev_V;
      // The rest-to-reference rotations for the local rigidity rounds: the previous frame's.
      if (options.local_rigidity_rounds > 0) reference_q = rigid_q;
      for (int k = 0; k < K; ++k) offsets.row(k) = prev_V.row(markers[k]) - prev_template.row(k);
      has_prev_q = false;
      if (given) given_ref = prev_given;
      rotations();
      s->rereferenced = true;
    }
    q = *q_out;
    has_prev_q = true;
    s->min_w = q.col(0).minCoeff();
    s->max_rotation_deg = 2.0 * std::acos(std::clamp(s->min_w, -1.0, 1.0)) * 180.0 / M_PI;
    s->max_relative_rotation_deg =
        2.0 * std::acos(std::clamp(MinAlignment(q), -1.0, 1.0)) * 180.0 / M_PI;
  }

  // The constraint positions p (K x 3): the template marker plus the reference's
  // scan-minus-template offset turned by the marker's rotation.
  Eigen::MatrixX3d MarkerTargets(const Eigen::MatrixX3d& template_markers,
                                 const Eigen::MatrixX4d& q_markers) const {
    Eigen::MatrixX3d targets(K, 3);
    for (int k = 0; k < K; ++k) {
      const Eigen::Quaterniond qk(q_markers(k, 0), q_markers(k, 1), q_markers(k, 2),
                                  q_markers(k, 3));
      targets.row(k) = template_markers.row(k) + (qk * offsets.row(k).transpose()).transpose();
    }
    return targets;
  }

  // The mixed-precision predictor's rigid part: the least-squares rigid transform of the base
  // positions' marker vertices (the previous Solve's, or the rest scan's when from_prev is
  // false) onto the targets, and what it leaves at the markers (K x 3, for the harmonic part).
  struct Predictor {
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    Eigen::MatrixX3d marker_disp;
  };
  Predictor FitPredictor(const Eigen::MatrixX3d& targets, bool from_prev) const {
    Eigen::MatrixX3d base_markers(K, 3);
    for (int k = 0; k < K; ++k)
      if (from_prev)
        base_markers.row(k) = X.row(markers[k]);
      else
        base_markers.row(k) = V_rest.row(markers[k]);
    Predictor p;
    FitRigid(base_markers, targets, w2, &p.R, &p.t);
    p.marker_disp = targets - ((base_markers * p.R.transpose()).rowwise() + p.t.transpose());
    return p;
  }

  // Step 2: the harmonic interpolation of the marker quaternions (normalized per vertex into
  // Qn) applied to d (into Drot); with disp also the harmonic blend of the marker
  // displacements (into Disp) from the same read of the basis.
  void InterpolateRotations(const Eigen::MatrixX4d& q_markers, const Eigen::MatrixX3d* disp) {
    if (options.float_basis)
      InterpolateAndRotate(Eigen::Map<const Eigen::MatrixXf>(Ht_float.data(), K, n), q_markers,
                           disp, d, &Qn, &Drot, &Disp);
    else
      InterpolateAndRotate(Eigen::Map<const Eigen::MatrixXd>(Ht.data(), K, n), q_markers, disp, d,
                           &Qn, &Drot, &Disp);
  }

  // Step 3 with the mixed-precision solver: X = X_pred + Δ, the predictor (rigid part, plus the
  // harmonic blend when blend) corrected by float solves of the double residual, one more round
  // when the last correction moved a vertex by more than refine_above_m. Reads rhs; writes X.
  void SolveMixed(const Predictor& p, bool from_prev, bool blend, FrameSummary* s) {
    if (from_prev)
      X_pred.noalias() = X * p.R.transpose();
    else
      X_pred.noalias() = V_rest * p.R.transpose();
    X_pred.rowwise() += p.t.transpose();
    if (blend) X_pred += Disp;
    for (int round = 0;; ++round) {
      residual = rhs;
      residual.noalias() -= M * X_pred;
      solver.Solve(residual, &delta);
      X_pred += delta;
      ++s->float_solves;
      const double moved = delta.rowwise().norm().maxCoeff();
      if (round == 0) s->correction_max_m = moved;
      if (round >= options.refinement_steps &&
          !(round == options.refinement_steps && moved > options.refine_above_m))
        break;
    }
    X.swap(X_pred);
  }

  // The rest scan's edges for the local rigidity rounds (once): each edge i < j of L with its
  // cotangent weight and rest vector v_i - v_j.
  void BuildRigidityEdges() {
    if (!rigid_edges.empty()) return;
    for (int col = 0; col < L.outerSize(); ++col)
      for (Eigen::SparseMatrix<double>::InnerIterator it(L, col); it; ++it) {
        const int i = static_cast<int>(it.row());
        if (i >= col) continue;
        rigid_edges.push_back({i, col, -it.value(), (V_rest.row(i) - V_rest.row(col)).transpose()});
      }
  }

  // The start of a frame's rotation fits from the rest scan: the interpolated rotation from the
  // reference (Qn) after the rotation from the rest to the reference (reference_q: identity
  // until a re-reference, then the fitted rotations of the frame that became the reference).
  void StartRigidRotations() {
    rigid_q.resize(n, 4);
    for (int i = 0; i < n; ++i) {
      Eigen::Quaterniond q(Qn(i, 0), Qn(i, 1), Qn(i, 2), Qn(i, 3));
      if (reference_q.rows() == n)
        q = q * Eigen::Quaterniond(reference_q(i, 0), reference_q(i, 1), reference_q(i, 2),
                                   reference_q(i, 3));
      q.normalize();
      rigid_q.row(i) << q.w(), q.x(), q.y(), q.z();
    }
  }

  // One local rigidity round on X: per vertex the rotation R_i that best maps its rest edges
  // onto X's (cotangent-weighted; RotationOfEdges, started from the last round's or, in a
  // frame's first round, from StartRigidRotations), then d'_i = sum_j w_ij (R_i +
  // R_j) / 2 (r_i - r_j) over the rest edges r, and X solved again from (LᵀL + AᵀA) X = L d' +
  // AᵀA p. The rest scan, not a re-referenced frame, is the shape held: its edges carry none of
  // the earlier frames' errors.
  void LocalRigidityRound(const Eigen::MatrixX3d& targets, bool first_round) {
    BuildRigidityEdges();
    if (first_round) StartRigidRotations();
    RowMajorX3& Xr = rigid_X;
    Xr = X;
    rigid_R.assign(static_cast<size_t>(n), Eigen::Matrix3d::Zero());
    for (const RigidityEdge& e : rigid_edges) {
      const Eigen::Matrix3d C = e.w * (Xr.row(e.i) - Xr.row(e.j)).transpose() * e.rest.transpose();
      rigid_R[static_cast<size_t>(e.i)] += C;
      rigid_R[static_cast<size_t>(e.j)] += C;
    }
    for (int i = 0; i < n; ++i) {
      Eigen::Quaterniond q(rigid_q(i, 0), rigid_q(i, 1), rigid_q(i, 2), rigid_q(i, 3));
      q = RotationOfEdges(rigid_R[static_cast<size_t>(i)], q, kRigidityTurns);
      rigid_q.row(i) << q.w(), q.x(), q.y(), q.z();
      rigid_R[static_cast<size_t>(i)] = q.toRotationMatrix();
    }
    RowMajorX3& D = rigid_D;
    D.setZero(n, 3);
    for (const RigidityEdge& e : rigid_edges) {
      const Eigen::Vector3d t =
          (0.5 * e.w) *
          ((rigid_R[static_cast<size_t>(e.i)] + rigid_R[static_cast<size_t>(e.j)]) * e.rest);
      D.row(e.i) += t.transpose();
      D.row(e.j) -= t.transpose();
    }
    Drot = D;
    PositionRhs(targets);
    positions.Solve(solver, rhs, &X);
  }

  // The right-hand side of step 3 into rhs: Lᵀ Drot + AᵀA p (L is symmetric), p = targets.
  void PositionRhs(const Eigen::MatrixX3d& targets) {
    rhs.noalias() = L * Drot;
    for (int k = 0; k < K; ++k) rhs.row(markers[k]) += w2[k] * targets.row(k);
  }

  // The volume gradient of V (#V x 3): 1/6 sum of b x c over each vertex's incident faces.
  void VolumeGradient(const Eigen::MatrixX3d& V, Eigen::MatrixX3d* G) const {
    G->setZero();
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      const Eigen::RowVector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
      G->row(F(f, 0)) += b.cross(c) / 6.0;
      G->row(F(f, 1)) += c.cross(a) / 6.0;
      G->row(F(f, 2)) += a.cross(b) / 6.0;
    }
  }

  // Two averaging passes of G over the 1-rings, into *D (E: work buffer).
  void SmoothOverRings(const Eigen::MatrixX3d& G, Eigen::MatrixX3d* D, Eigen::MatrixX3d* E) const {
    *E = G;
    for (int pass = 0; pass < 2; ++pass) {
      *D = *E;
      for (int i = 0; i < n; ++i) {
        for (int a = adjacency_start[i]; a < adjacency_start[i + 1]; ++a)
          D->row(i) += E->row(adjacency[a]);
        D->row(i) /= 1.0 + (adjacency_start[i + 1] - adjacency_start[i]);
      }
      E->swap(*D);
    }
    D->swap(*E);
  }

  // The volume figures of V and, with preserve_volume, the correction: V moves along a
  // smoothed volume gradient D (to first order the volume changes by <G, D>, and a smooth D
  // does not push the vertices of a crease apart in erratic directions, which the raw gradient
  // folds over) until the volume is within volume_tolerance of the rest volume.
  void CorrectVolume(Eigen::MatrixX3d* V, FrameSummary* s) const {
    if (!(options.preserve_volume || options.compute_metrics) || rest_volume == 0.0) return;
    double vol = EnclosedVolume(*V, F);
    s->volume_change_before_correction = vol / rest_volume - 1.0;
    if (options.preserve_volume) {
      Eigen::MatrixX3d G(n, 3), D(n, 3), E(n, 3);
      for (int it = 0; it < options.max_volume_iterations &&
                       std::abs(vol / rest_volume - 1.0) > options.volume_tolerance;
           ++it) {
        VolumeGradient(*V, &G);
        SmoothOverRings(G, &D, &E);
        const double gd = (G.array() * D.array()).sum();
        if (!(gd > 0)) break;
        *V += ((rest_volume - vol) / gd) * D;
        vol = EnclosedVolume(*V, F);
        ++s->volume_iterations;
      }
    }
    s->volume_change = vol / rest_volume - 1.0;
  }

  // The fold-over repair of V (repair_flips), timed.
  void RepairFoldOvers(Eigen::MatrixX3d* V, FrameSummary* s) const {
    const auto t = std::chrono::steady_clock::now();
    const std::vector<int> flipped = FlippedTriangles(*V);
    s->repaired_triangles = static_cast<int>(flipped.size());
    if (!flipped.empty()) RepairFlips(flipped, V);
    s->repair_ms = 1e3 * Seconds(t);
  }

  // The output figures (compute_metrics): marker RMS, flipped triangles, edge distortion.
  void ComputeMetrics(const Eigen::MatrixX3d& V, const Eigen::MatrixX3d& targets,
                      FrameSummary* s) const {
    double sum2 = 0.0;
    for (int k = 0; k < K; ++k) sum2 += (V.row(markers[k]) - targets.row(k)).squaredNorm();
    s->marker_rms_m = std::sqrt(sum2 / K);
    s->flipped_triangles = static_cast<int>(FlippedTriangles(V).size());
    s->edge_distortion = MeanEdgeLengthDistortion(V_rest, V, F);
  }
};

GuidedDeformation::GuidedDeformation() : impl_(std::make_unique<Impl>()) {}
GuidedDeformation::~GuidedDeformation() = default;
GuidedDeformation::GuidedDeformation(GuidedDeformation&&) noexcept = default;
GuidedDeformation& GuidedDeformation::operator=(GuidedDeformation&&) noexcept = default;

namespace {

// Throws std::invalid_argument on Precompute arguments that break its contract (sizes, indices).
void CheckPrecomputeArguments(const Eigen::MatrixX3d& scan_V, const Eigen::MatrixX3i& scan_F,
                              const std::vector<int>& scan_markers,
                              const Eigen::VectorXd& marker_weights,
                              const Eigen::MatrixX3d& template_reference) {
  const int n = static_cast<int>(scan_V.rows());
  const int K = static_cast<int>(scan_markers.size());
  if (template_reference.rows() != K)
    throw std::invalid_argument("GuidedDeformation::Precompute: template_reference must be K x 3");
  if (marker_weights.size() != 0 && marker_weights.size() != K)
    throw std::invalid_argument(
        "GuidedDeformation::Precompute: marker_weights must have K entries");
  for (int k = 0; k < K; ++k)
    if (scan_markers[k] < 0 || scan_markers[k] >= n)
      throw std::invalid_argument("GuidedDeformation::Precompute: marker " + std::to_string(k) +
                                  " names scan vertex " + std::to_string(scan_markers[k]) +
                                  ", which does not exist (" + std::to_string(n) + " vertices)");
  if (scan_F.size() > 0 && (scan_F.minCoeff() < 0 || scan_F.maxCoeff() >= n))
    throw std::invalid_argument("GuidedDeformation::Precompute: face index out of range");
}

// The expected failures of Precompute's inputs: too few markers, NaN, duplicate markers or
// template positions, bad weights, a scan that is not a deformable mesh, a component without a
// marker. Returns the one-line reason, or "" when the inputs are usable; *num_components gets
// the scan's connected components once the mesh is checked.
std::string FindInputProblem(const Eigen::MatrixX3d& scan_V, const Eigen::MatrixX3i& scan_F,
                             const std::vector<int>& scan_markers,
                             const Eigen::VectorXd& marker_weights,
                             const Eigen::MatrixX3d& template_reference, int* num_components) {
  const int n = static_cast<int>(scan_V.rows());
  const int K = static_cast<int>(scan_markers.size());
  if (K < 4) return "need at least 4 markers, got " + std::to_string(K);
  if (!scan_V.allFinite()) return "scan has non-finite vertex coordinates";
  if (!template_reference.allFinite()) return "template reference markers are not finite";
  std::vector<int> sorted = scan_markers;
  std::sort(sorted.begin(), sorted.end());
  const auto dup = std::adjacent_find(sorted.begin(), sorted.end());
  if (dup != sorted.end()) return "duplicate marker on scan vertex " + std::to_string(*dup);
  for (int a = 0; a < K; ++a)
    for (int b = a + 1; b < K; ++b)
      if ((template_reference.row(a) - template_reference.row(b)).squaredNorm() == 0.0)
        return "markers " + std::to_string(a) + " and " + std::to_string(b) +
               " have the same template position";
  for (int k = 0; k < marker_weights.size(); ++k)
    if (!(marker_weights[k] > 0) || !std::isfinite(marker_weights[k]))
      return "marker " + std::to_string(k) + " has a non-positive weight";
  std::string mesh_error;
  if (!CheckDeformableMesh(scan_F, n, &mesh_error)) return "scan: " + mesh_error;
  std::vector<int> component;
  *num_components = ConnectedComponents(scan_F, n, &component);
  std::vector<int> markers_in(*num_components, 0), size(*num_components, 0),
      example(*num_components, -1);
  for (int v = 0; v < n; ++v) {
    ++size[component[v]];
    if (example[component[v]] < 0) example[component[v]] = v;
  }
  for (int m : scan_markers) ++markers_in[component[m]];
  for (int c = 0; c < *num_components; ++c)
    if (markers_in[c] == 0)
      return "scan component " + std::to_string(c) + " (" + std::to_string(size[c]) +
             " vertices, e.g. vertex " + std::to_string(example[c]) +
             ") has no marker; give it markers or remove it";
  return "";
}

}  // namespace

bool GuidedDeformation::Precompute(const Eigen::MatrixX3d& scan_V, const Eigen::MatrixX3i& scan_F,
                                   const std::vector<int>& scan_markers,
                                   const Eigen::VectorXd& marker_weights,
                                   const Eigen::MatrixX3d& template_reference,
                                   const Options& options, PrecomputeSummary* summary,
                                   std::string* error) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  PrecomputeSummary local;
  PrecomputeSummary& s = summary ? *summary : local;
  s = PrecomputeSummary();
  auto fail = [&](PrecomputeTermination termination, const std::string& message) {
    s.success = false;
    s.termination = termination;
    s.message = message;
    *error = message;
    impl_ = std::make_unique<Impl>();
    return false;
  };
  CheckPrecomputeArguments(scan_V, scan_F, scan_markers, marker_weights, template_reference);
  const std::string problem = FindInputProblem(scan_V, scan_F, scan_markers, marker_weights,
                                               template_reference, &s.num_components);
  if (!problem.empty()) return fail(PrecomputeTermination::kInvalidInput, problem);

  auto impl = std::make_unique<Impl>();
  Impl& m = *impl;
  m.options = options;
  m.n = static_cast<int>(scan_V.rows());
  m.K = static_cast<int>(scan_markers.size());
  m.V_rest = scan_V;
  m.F = scan_F;
  m.markers = scan_markers;
  std::string step_error;
  if (!m.BuildPositionSystem(marker_weights, &s, &step_error) ||
      !m.BuildHarmonicBasis(&s, &step_error))
    return fail(PrecomputeTermination::kFactorizationFailed, step_error);
  if (!m.BuildMarkerNeighbourhoods(template_reference, &step_error))
    return fail(PrecomputeTermination::kCollinearMarkers, step_error);
  m.template_ref0 = template_reference;
  m.given_ref = IdentityQuaternions(m.K);
  m.offsets0.resize(m.K, 3);
  for (int k = 0; k < m.K; ++k)
    m.offsets0.row(k) = scan_V.row(scan_markers[k]) - template_reference.row(k);
  m.rest_volume = EnclosedVolume(scan_V, scan_F);
  s.rest_volume_m3 = m.rest_volume;
  s.closed = IsClosedSurface(scan_F);
  m.BuildRepairData();
  m.base_w2 = m.w2;
  m.Qn.resize(m.n, 4);
  m.Drot.resize(m.n, 3);
  m.rhs.resize(m.n, 3);
  if (m.mixed && options.harmonic_predictor) m.Disp.resize(m.n, 3);
  m.q.resize(m.K, 4);
  s.num_vertices = m.n;
  s.num_triangles = static_cast<int>(scan_F.rows());
  s.num_markers = m.K;
  s.memory_bytes = m.MemoryBytes();
  impl_ = std::move(impl);
  Reset();
  s.total_s = Seconds(t0);
  s.success = true;
  s.termination = PrecomputeTermination::kReady;
  s.message = "ok";
  return true;
}

bool GuidedDeformation::EditMarkers(const std::vector<int>& scan_markers,
                                    const Eigen::VectorXd& marker_weights,
                                    const Eigen::MatrixX3d& template_reference,
                                    MarkerEditSummary* summary, std::string* error) {
  Impl& m = *impl_;
  if (m.n == 0 || !m.options.editable)
    throw std::invalid_argument(
        "GuidedDeformation::EditMarkers: not precomputed with options.editable");
  const auto t0 = std::chrono::steady_clock::now();
  MarkerEditSummary local;
  MarkerEditSummary& s = summary ? *summary : local;
  s = MarkerEditSummary();
  auto fail = [&](const std::string& message) {
    s.message = message;
    *error = message;
    return false;
  };
  CheckPrecomputeArguments(m.V_rest, m.F, scan_markers, marker_weights, template_reference);
  int num_components = 0;
  const std::string problem = FindInputProblem(m.V_rest, m.F, scan_markers, marker_weights,
                                               template_reference, &num_components);
  if (!problem.empty()) return fail(problem);

  // The squared weights as BuildPositionSystem computes them, and their change against the
  // base markers' per vertex.
  const int K = static_cast<int>(scan_markers.size());
  const double mean_diag = m.L.diagonal().mean();
  Eigen::VectorXd w2(K);
  std::map<int, double> change;
  for (size_t k = 0; k < m.harmonic_base.markers.size(); ++k)
    change[m.harmonic_base.markers[k]] -= m.base_w2[static_cast<Eigen::Index>(k)];
  for (int k = 0; k < K; ++k) {
    const double wk =
        m.options.constraint_weight * (marker_weights.size() ? marker_weights[k] : 1.0) * mean_diag;
    w2[k] = wk * wk;
    change[scan_markers[k]] += w2[k];
  }
  std::vector<int> vertices;
  std::vector<double> delta;
  for (const auto& [v, dw] : change)
    if (dw != 0.0) {
      vertices.push_back(v);
      delta.push_back(dw);
    }
  s.changed_vertices = static_cast<int>(vertices.size());
  if (s.changed_vertices > m.options.max_edited_vertices)
    return fail(std::to_string(s.changed_vertices) +
                " marker vertices changed since the precompute (at most " +
                std::to_string(m.options.max_edited_vertices) + "); precompute again");

  std::string step_error;
  auto t = std::chrono::steady_clock::now();
  Eigen::MatrixXd H;
  if (!EditedHarmonicBasis(m.L, m.harmonic_base, scan_markers, &H, &step_error))
    return fail(step_error);
  s.harmonic_s = Seconds(t);
  t = std::chrono::steady_clock::now();
  LowRankDiagonalSolver positions;
  if (!positions.Update(m.solver, vertices,
                        Eigen::Map<const Eigen::VectorXd>(delta.data(), s.changed_vertices),
                        &step_error))
    return fail(step_error);
  s.positions_s = Seconds(t);
  const int old_K = m.K;
  const Eigen::MatrixX2i old_tree = m.tree;
  const std::vector<std::vector<int>> old_neighbourhood = m.neighbourhood;
  m.K = K;
  if (!m.BuildMarkerNeighbourhoods(template_reference, &step_error)) {
    m.K = old_K;
    m.tree = old_tree;
    m.neighbourhood = old_neighbourhood;
    return fail(step_error);
  }

  m.markers = scan_markers;
  m.w2 = w2;
  m.H = std::move(H);
  m.StoreBasisCopy();
  m.positions = std::move(positions);
  m.template_ref0 = template_reference;
  m.offsets0.resize(K, 3);
  for (int k = 0; k < K; ++k)
    m.offsets0.row(k) = m.V_rest.row(scan_markers[k]) - template_reference.row(k);
  m.is_marker.assign(static_cast<size_t>(m.n), 0);
  for (int v : m.markers) m.is_marker[v] = 1;
  m.q.resize(K, 4);
  Reset();
  s.num_markers = K;
  s.total_s = Seconds(t0);
  s.success = true;
  s.message = "ok";
  return true;
}

std::string GuidedDeformation::MarkerEditSummary::BriefReport() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "GuidedDeformation marker edit: %s, %d markers, %d changed vertices, %.3f s "
                "(harmonic %.3f, positions %.3f)",
                success ? "ok" : message.c_str(), num_markers, changed_vertices, total_s,
                harmonic_s, positions_s);
  return buf;
}

void GuidedDeformation::Reset() {
  Impl& m = *impl_;
  m.template_ref = m.template_ref0;
  m.offsets = m.offsets0;
  m.d = m.d0;
  m.reference_q.resize(0, 4);
  m.has_prev = false;
  m.has_prev_q = false;
  m.has_prev_X = false;
  m.given_ref = IdentityQuaternions(m.K);
}

bool GuidedDeformation::Solve(const Eigen::MatrixX3d& template_markers, Eigen::MatrixX3d* V,
                              FrameSummary* summary, std::string* error) {
  return SolveFrame(template_markers, nullptr, V, summary, error);
}

bool GuidedDeformation::Solve(const Eigen::MatrixX3d& template_markers,
                              const Eigen::MatrixX4d& marker_rotations, Eigen::MatrixX3d* V,
                              FrameSummary* summary, std::string* error) {
  if (marker_rotations.rows() != impl_->K)
    throw std::invalid_argument("GuidedDeformation::Solve: marker_rotations must be K x 4");
  return SolveFrame(template_markers, &marker_rotations, V, summary, error);
}

bool GuidedDeformation::SolveFrame(const Eigen::MatrixX3d& template_markers,
                                   const Eigen::MatrixX4d* given, Eigen::MatrixX3d* V,
                                   FrameSummary* summary, std::string* error) {
  Impl& m = *impl_;
  if (m.n == 0) throw std::invalid_argument("GuidedDeformation::Solve: not precomputed");
  if (template_markers.rows() != m.K)
    throw std::invalid_argument("GuidedDeformation::Solve: template_markers must be K x 3 (K = " +
                                std::to_string(m.K) + ")");
  const auto t0 = std::chrono::steady_clock::now();
  FrameSummary local;
  FrameSummary& s = summary ? *summary : local;
  s = FrameSummary();
  if (!template_markers.allFinite()) {
    *error = "template markers have non-finite coordinates";
    s.termination = SolveTermination::kInvalidInput;
    return false;
  }
  if (given &&
      (!given->allFinite() || ((given->rowwise().norm().array() - 1.0).abs() > 1e-3).any())) {
    *error = "marker rotations are not finite unit quaternions";
    s.termination = SolveTermination::kInvalidInput;
    return false;
  }

  Eigen::MatrixX4d q(m.K, 4);
  m.MarkerRotations(template_markers, given, &q, &s);
  const Eigen::MatrixX3d targets = m.MarkerTargets(template_markers, q);
  const bool from_prev = m.has_prev_X;
  Impl::Predictor predictor;
  if (m.mixed) predictor = m.FitPredictor(targets, from_prev);
  const auto t1 = std::chrono::steady_clock::now();
  s.rotations_ms = 1e3 * std::chrono::duration<double>(t1 - t0).count();

  const bool blend = m.mixed && m.options.harmonic_predictor;
  m.InterpolateRotations(q, blend ? &predictor.marker_disp : nullptr);
  const auto t2 = std::chrono::steady_clock::now();
  s.interpolation_ms = 1e3 * std::chrono::duration<double>(t2 - t1).count();

  // Step 3: (LᵀL + AᵀA) v = Lᵀ (q d q̄) + AᵀA p.
  m.PositionRhs(targets);
  m.has_prev_X = false;  // until this Solve succeeds
  if (m.mixed)
    m.SolveMixed(predictor, from_prev, blend, &s);
  else
    m.positions.Solve(m.solver, m.rhs, &m.X);
  for (int round = 0; round < m.options.local_rigidity_rounds && m.X.allFinite(); ++round)
    m.LocalRigidityRound(targets, round == 0);
  if (!m.X.allFinite()) {
    *error = "the position solve returned non-finite values";
    s.termination = SolveTermination::kNonFinite;
    return false;
  }
  m.has_prev_X = true;
  *V = m.X;
  s.positions_ms = 1e3 * Seconds(t2);

  m.CorrectVolume(V, &s);
  // The fold-over repair after the volume correction, whose moves along the normals can fold a
  // crease; the repaired patches are small, so the volume stays within its tolerance.
  if (m.options.repair_flips) m.RepairFoldOvers(V, &s);
  if (m.options.compute_metrics) m.ComputeMetrics(*V, targets, &s);
  m.prev_template = template_markers;
  if (given) m.prev_given = *given;
  m.prev_V = *V;
  m.has_prev = true;
  s.solve_ms = 1e3 * Seconds(t0);
  s.success = true;
  s.termination = SolveTermination::kSolved;
  return true;
}

int GuidedDeformation::num_vertices() const { return impl_->n; }
int GuidedDeformation::num_markers() const { return impl_->K; }
const Eigen::MatrixXd& GuidedDeformation::harmonic_basis() const { return impl_->H; }
const Eigen::MatrixX2i& GuidedDeformation::marker_tree() const { return impl_->tree; }
const Eigen::MatrixX4d& GuidedDeformation::marker_quaternions() const { return impl_->q; }
const Eigen::SparseMatrix<double>& GuidedDeformation::laplacian() const { return impl_->L; }

}  // namespace mvcap
