// Per-frame cost of guided deformation interpolation (deform/guided_deformation.h) after
// Precompute: marker rotations, the harmonic-basis product, rotating d, the right-hand side and
// one CHOLMOD solve with 3 columns. Single thread. Meshes: the studio's scan body (15k vertices,
// 30k triangles, ~60 default markers, real motion), and closed capped cylinders with a
// near-square grid and 50 farthest-point markers at 15k and 100k vertices (a cylinder's factor
// fills more than a body's of the same size: a harder case).
//
//   deform_bench --benchmark_filter='Solve/15000'   (one size per process for a clean peak RSS)
// Counters: items_per_second = frames/s; rot_ms / interp_ms / pos_ms = steps 1 / 2 / 3 per frame;
// precompute_s; factor_nnz; model_MB (factors + basis, estimate); peak_rss_MB (process);
// mixed precision: float_solves per frame, correction_mm (largest first correction).
// RELAX_COLS / RELAX_ZEROS in the environment override the supernodal amalgamation (and turn
// off its autotuning); REFINE_ABOVE_M sets refine_above_m, RIGID_PREDICTOR turns off the
// harmonic part of the mixed-precision predictor.

#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <random>
#include <utility>

#include "deform/guided_deformation.h"
#include "deform/markers.h"
#include "deform/skinned_mesh.h"
#include "studio/body_generator.h"
#include "studio/motion.h"
#include "tests/deform/test_meshes.h"

namespace mvcap {
namespace {

struct Problem {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  std::vector<int> markers;
  Eigen::MatrixX3d template_ref;
  std::vector<Eigen::MatrixX3d> frames;
};

// Farthest-point sampling of K vertices, seeded.
std::vector<int> FarthestPoints(const Eigen::MatrixX3d& V, int K, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<int> out = {static_cast<int>(rng() % V.rows())};
  Eigen::VectorXd dist = (V.rowwise() - V.row(out[0])).rowwise().squaredNorm();
  while (static_cast<int>(out.size()) < K) {
    Eigen::Index next;
    dist.maxCoeff(&next);
    out.push_back(static_cast<int>(next));
    dist = dist.cwiseMin((V.rowwise() - V.row(next)).rowwise().squaredNorm());
  }
  return out;
}

// The studio's scan body (about 15k vertices) driven by the template body's default markers
// through 8 frames of the performance motion.
Problem MakeBodyProblem(int scan_triangles, int frame_stride) {
  Problem p;
  const SkinnedMesh tb = GenerateBody(BodyParams::Template());
  BodyParams scan = BodyParams::Scan();
  if (scan_triangles > 0) {
    scan.target_triangles = scan_triangles;
    scan.grid_spacing_m = 0.015 * std::sqrt(30000.0 / scan_triangles);  // same lattice ratio
  }
  const SkinnedMesh sb = GenerateBody(scan);
  p.V = sb.mesh.V;
  p.F = sb.mesh.F;
  const std::vector<int> tm = DefaultTemplateMarkers(
      tb.mesh.V, tb.labels, tb.skeleton.RestPositions(), tb.skeleton.parents);
  p.template_ref.resize(static_cast<Eigen::Index>(tm.size()), 3);
  for (size_t k = 0; k < tm.size(); ++k) p.template_ref.row(k) = tb.mesh.V.row(tm[k]);
  p.markers = ProposeScanPartners(p.template_ref, p.V);
  const std::vector<Pose> poses = PerformanceMotion(tb.skeleton, 48, 25.0);
  for (size_t f = 0; f < poses.size(); f += frame_stride) {
    const Eigen::MatrixX3d T = SkinVertices(tb, poses[f]);
    Eigen::MatrixX3d M(static_cast<Eigen::Index>(tm.size()), 3);
    for (size_t k = 0; k < tm.size(); ++k) M.row(k) = T.row(tm[k]);
    p.frames.push_back(M);
  }
  return p;
}

// frame_stride: bodies only, every frame_stride-th frame of the 25 frames/s performance.
const Problem& GetProblem(int num_vertices, int frame_stride = 6) {
  static std::map<std::pair<int, int>, Problem> cache;
  const std::pair<int, int> key(num_vertices, num_vertices <= 0 ? frame_stride : 0);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  if (num_vertices == 0) return cache[key] = MakeBodyProblem(0, frame_stride);
  // Negative: the studio scan body generated with about -num_vertices vertices.
  if (num_vertices < 0) return cache[key] = MakeBodyProblem(-2 * num_vertices, frame_stride);
  Problem& p = cache[key];
  // A 1.7 m long, 0.15 m radius cylinder; rings x segments ~ num_vertices with square cells.
  const double length = 1.7, radius = 0.15;
  const int segments =
      static_cast<int>(std::lround(std::sqrt(num_vertices * 2 * M_PI * radius / length)));
  const int rings = (num_vertices - 2) / segments;
  testing::MakeCylinder(length, radius, rings, segments, &p.V, &p.F);
  p.markers = FarthestPoints(p.V, 50, 1);
  p.template_ref.resize(50, 3);
  for (int k = 0; k < 50; ++k) p.template_ref.row(k) = p.V.row(p.markers[k]);
  // 8 frames of a smooth bend in the middle, up to 90 degrees, and back.
  for (int f = 0; f < 8; ++f) {
    const double angle = 0.5 * M_PI * std::sin(M_PI * f / 8);
    Eigen::MatrixX3d T(50, 3);
    const Eigen::Vector3d pivot(0.85, 0, 0);
    for (int k = 0; k < 50; ++k) {
      const double u = std::clamp((p.template_ref(k, 0) - 0.7) / 0.3, 0.0, 1.0);
      T.row(k) = (pivot + Eigen::AngleAxisd(angle * u * u * (3 - 2 * u), Eigen::Vector3d::UnitZ()) *
                              (p.template_ref.row(k).transpose() - pivot))
                     .transpose();
    }
    p.frames.push_back(T);
  }
  return p;
}

void RunSolve(benchmark::State& state, int frame_stride) {
  const Problem& p = GetProblem(static_cast<int>(state.range(0)), frame_stride);
  GuidedDeformation::Options options;
  options.compute_metrics = false;
  options.float_basis = state.range(3) != 0;
  options.mixed_precision = state.range(4) != 0;
  options.local_rigidity_rounds = static_cast<int>(state.range(5));
  if (const char* r = std::getenv("RELAX_COLS")) {
    options.solver.relax_columns = std::atoi(r);
    options.solver.autotune_relaxation = false;
  }
  if (const char* r = std::getenv("RELAX_ZEROS")) {
    options.solver.relax_zeros = std::atof(r);
    options.solver.autotune_relaxation = false;
  }
  if (const char* r = std::getenv("REFINE_ABOVE_M")) options.refine_above_m = std::atof(r);
  if (std::getenv("RIGID_PREDICTOR")) options.harmonic_predictor = false;
  options.solver.kind =
      state.range(1) ? SparseCholesky::Kind::kSupernodal : SparseCholesky::Kind::kSimplicial;
  options.solver.ordering =
      state.range(2) ? SparseCholesky::Ordering::kMetis : SparseCholesky::Ordering::kAmd;
  GuidedDeformation gd;
  GuidedDeformation::PrecomputeSummary ps;
  std::string error;
  if (!gd.Precompute(p.V, p.F, p.markers, {}, p.template_ref, options, &ps, &error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  Eigen::MatrixX3d V;
  size_t f = 0;
  GuidedDeformation::FrameSummary fs;
  double rotations_ms = 0, interpolation_ms = 0, positions_ms = 0, repair_ms = 0;
  double float_solves = 0, correction_max_m = 0;
  for (auto _ : state) {
    // The frames are a sequence: start it again from the reference instead of jumping from the
    // last pose back to the first (a jump no take has, which re-references and folds).
    if (f > 0 && f % p.frames.size() == 0) gd.Reset();
    if (!gd.Solve(p.frames[f++ % p.frames.size()], &V, &fs, &error)) {
      state.SkipWithError(error.c_str());
      return;
    }
    rotations_ms += fs.rotations_ms;
    interpolation_ms += fs.interpolation_ms;
    positions_ms += fs.positions_ms;
    repair_ms += fs.repair_ms;
    float_solves += fs.float_solves;
    correction_max_m = std::max(correction_max_m, fs.correction_max_m);
    benchmark::DoNotOptimize(V.data());
  }
  const double frames = static_cast<double>(state.iterations());
  state.counters["rot_ms"] = rotations_ms / frames;
  state.counters["interp_ms"] = interpolation_ms / frames;
  state.counters["pos_ms"] = positions_ms / frames;
  state.counters["repair_ms"] = repair_ms / frames;
  if (ps.mixed_precision) {
    state.counters["float_solves"] = float_solves / frames;    // per frame
    state.counters["correction_mm"] = 1e3 * correction_max_m;  // largest first correction
  }
  state.SetItemsProcessed(state.iterations());  // items/s = frames/s
  rusage usage;
  getrusage(RUSAGE_SELF, &usage);
  state.counters["vertices"] = static_cast<double>(p.V.rows());
  state.counters["precompute_s"] = ps.total_s;
  state.counters["factor_nnz"] = static_cast<double>(ps.factor_nonzeros);
  state.counters["model_MB"] = ps.memory_bytes / 1e6;
  state.counters["peak_rss_MB"] = usage.ru_maxrss / 1024.0;
  state.SetLabel(std::string(ps.ordering) + (state.range(1) ? " supernodal" : " simplicial") +
                 (options.float_basis ? " float-basis" : " double-basis") +
                 (ps.mixed_precision ? " mixed" : " double") +
                 (options.local_rigidity_rounds > 0
                      ? " +" + std::to_string(options.local_rigidity_rounds) + " rigidity"
                      : std::string()));
}

// Body frames 240 ms apart (every 6th of the 25 frames/s performance, 8 frames), cylinder
// bends in 8 steps: large steps between frames.
void BM_Solve(benchmark::State& state) { RunSolve(state, 6); }
// The body at 25 frames/s (all 48 frames): what a take gives the mixed-precision predictor.
void BM_SolveBody25fps(benchmark::State& state) { RunSolve(state, 1); }

// Args: vertices (0 = the studio scan body), supernodal (0/1), METIS (1) or AMD (0), float
// basis (0/1), mixed-precision position solve (0/1; supernodal only: the float factor), local
// rigidity rounds (GuidedDeformation::Options::local_rigidity_rounds; mvcap animate --bvh runs 1;
// included in pos_ms).
// Compare the precisions in one process with --benchmark_enable_random_interleaving=true and
// --benchmark_repetitions (the machine's load then affects both alike).
BENCHMARK(BM_Solve)
    ->Args({0, 0, 1, 1, 0, 0})
    ->Args({0, 1, 1, 1, 0, 0})
    ->Args({0, 1, 1, 1, 1, 0})
    ->Args({-100000, 1, 1, 1, 0, 0})
    ->Args({-100000, 1, 1, 1, 1, 0})
    ->Args({15000, 0, 1, 1, 0, 0})
    ->Args({15000, 0, 1, 0, 0, 0})
    ->Args({15000, 1, 1, 1, 0, 0})
    ->Args({15000, 1, 1, 1, 1, 0})
    ->Args({15000, 0, 0, 1, 0, 0})
    ->Args({100000, 0, 1, 1, 0, 0})
    ->Args({100000, 1, 1, 1, 0, 0})
    ->Args({100000, 1, 1, 1, 1, 0})
    ->Args({0, 1, 1, 1, 0, 1})
    ->Args({15000, 1, 1, 1, 0, 1})
    ->Args({100000, 1, 1, 1, 0, 1})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SolveBody25fps)
    ->Args({0, 1, 1, 1, 0, 0})
    ->Args({0, 1, 1, 1, 1, 0})
    ->Args({-100000, 1, 1, 1, 0, 0})
    ->Args({-100000, 1, 1, 1, 1, 0})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mvcap

BENCHMARK_MAIN();
