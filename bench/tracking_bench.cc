// tracking/: silhouettes and pose fitting for 8 cameras at 640x480 on rendered colour
// frames of the studio performance (room, lit body, shadows, sensor noise; no video codec).
// Reports frames/s and the time per stage as counters; accuracy is printed per run.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "core/memory_reuse.h"
#include "render/scene.h"
#include "studio/body_generator.h"
#include "studio/motion.h"
#include "studio/ring_rig.h"
#include "tracking/pose_tracker.h"
#include "tracking/silhouette.h"

namespace mvcap {
namespace {

constexpr int kFrames = 24;

// The defaults before the texture test, the boundary refinement, point-to-line cover residuals
// and the full-resolution iteration, to compare speed on a machine whose load varies.
SilhouetteOptions PreviousSilhouetteOptions() {
  SilhouetteOptions o;
  o.shadow_texture_radius_px = 0;
  o.refine_band_px = 0;
  return o;
}
TrackerOptions PreviousTrackerOptions() {
  TrackerOptions o;
  o.full_iterations = 7;
  o.refine_iterations = 0;
  o.cover_point_to_line = false;
  return o;
}

struct Scene {
  SkinnedMesh body;
  Rig rig;
  std::vector<Pose> motion;
  std::vector<std::vector<cv::Mat>> frames;  // [frame][camera] BGR
  std::vector<std::unique_ptr<SilhouetteExtractor>> extractors;
  std::vector<std::unique_ptr<SilhouetteExtractor>> previous_extractors;  // for comparison

  Scene() {
    body = GenerateBody(BodyParams::Template());
    rig = MakeRingRig(RingRigOptions());  // 8 cameras, 640x480
    motion = PerformanceMotion(body.skeleton, 48, 25.0);
    Eigen::VectorXi labels(body.mesh.F.rows());
    for (Eigen::Index f = 0; f < body.mesh.F.rows(); ++f)
      labels[f] = body.labels[body.mesh.F(f, 0)];
    SceneRenderer::Options so;
    so.room_supersampling = 1;
    std::vector<std::unique_ptr<SceneRenderer>> scenes;
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      scenes.push_back(std::make_unique<SceneRenderer>(rig.cameras[c], so));
      const BackgroundModel plate = BackgroundFromPlate(scenes[c]->RenderCleanPlate(c));
      extractors.push_back(std::make_unique<SilhouetteExtractor>(plate, SilhouetteOptions()));
      previous_extractors.push_back(
          std::make_unique<SilhouetteExtractor>(plate, PreviousSilhouetteOptions()));
    }
    frames.resize(kFrames);
    for (int f = 0; f < kFrames; ++f) {
      const Eigen::MatrixX3d V = SkinVertices(body, motion[f]);
      for (size_t c = 0; c < rig.cameras.size(); ++c) {
        cv::Mat img, sil;
        scenes[c]->RenderFrame(V, body.mesh.F, labels, body.mesh.V, 100 * f + c, &img, &sil);
        frames[f].push_back(img);
      }
    }
  }

  std::vector<cv::Mat> Silhouettes(int f, bool previous = false) const {
    std::vector<cv::Mat> masks(rig.cameras.size());
    const auto& ex = previous ? previous_extractors : extractors;
    cv::parallel_for_(cv::Range(0, static_cast<int>(masks.size())), [&](const cv::Range& r) {
      for (int c = r.start; c < r.end; ++c) ex[c]->Extract(frames[f][c], &masks[c]);
    });
    return masks;
  }
};

const Scene& GetScene() {
  static const Scene scene;
  return scene;
}

void BM_Silhouettes8Cameras(benchmark::State& state) {
  const Scene& s = GetScene();
  int f = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(s.Silhouettes(f));
    f = (f + 1) % kFrames;
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Silhouettes8Cameras)->Unit(benchmark::kMillisecond)->UseRealTime();

// The scene's silhouettes of every frame (with the previous defaults when `previous`).
std::vector<std::vector<cv::Mat>> AllSilhouettes(const Scene& s, bool previous = false) {
  std::vector<std::vector<cv::Mat>> masks(kFrames);
  for (int f = 0; f < kFrames; ++f) masks[f] = s.Silhouettes(f, previous);
  return masks;
}

// Steps to the next frame; after the last one, starts the sequence again from a fresh
// initialization on frame 0, outside the timing.
void NextFrame(benchmark::State& state, const std::vector<cv::Mat>& first_masks,
               PoseTracker* tracker, int* f) {
  if (++*f < kFrames) return;
  *f = 1;
  state.PauseTiming();
  tracker->Reset();
  tracker->Track(first_masks);
  state.ResumeTiming();
}

// One iteration = one frame of the sequence: silhouettes + fit (+ IoU when measure_iou).
void TrackPipeline(benchmark::State& state, bool measure_iou, bool previous = false) {
  const Scene& s = GetScene();
  const std::vector<std::vector<cv::Mat>> masks = AllSilhouettes(s, previous);
  TrackerOptions options = previous ? PreviousTrackerOptions() : TrackerOptions();
  options.measure_iou = measure_iou;
  PoseTracker tracker(s.body, s.rig.cameras, options);
  tracker.Track(masks[0]);  // initialization from the visual hull, not timed
  int f = 1;
  double sil = 0, prep = 0, fit = 0, iou = 0, err = 0, iou_sum = 0;
  int n = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<cv::Mat> m = s.Silhouettes(f, previous);
    sil += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const TrackFrameSummary sum = tracker.Track(m);
    prep += sum.silhouette_seconds, fit += sum.fit_seconds, iou += sum.iou_seconds;
    err +=
        (tracker.Joints() - JointPositions(s.body.skeleton, s.motion[f])).rowwise().norm().mean();
    if (measure_iou) iou_sum += sum.MeanIoU();
    ++n;
    NextFrame(state, masks[0], &tracker, &f);
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(state.iterations(), benchmark::Counter::kIsRate);
  state.counters["silhouettes_ms"] = 1e3 * sil / n;
  state.counters["fit_prep_ms"] = 1e3 * prep / n;
  state.counters["fit_ms"] = 1e3 * fit / n;
  state.counters["iou_ms"] = 1e3 * iou / n;
  state.counters["joint_err_mm"] = 1e3 * err / n;
  if (measure_iou) state.counters["mean_iou"] = iou_sum / n;
}
void BM_TrackSilhouettesAndFit(benchmark::State& state) { TrackPipeline(state, false); }
void BM_TrackWithIoU(benchmark::State& state) { TrackPipeline(state, true); }
BENCHMARK(BM_TrackSilhouettesAndFit)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(46);
BENCHMARK(BM_TrackWithIoU)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(46);
void BM_TrackPreviousDefaults(benchmark::State& state) { TrackPipeline(state, true, true); }
BENCHMARK(BM_TrackPreviousDefaults)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(46);

// One iteration = the pose fit of one frame from precomputed silhouettes, by the given solver
// (the same residuals): its time, joint error and IoU compare the two solvers at equal input.
// One thread, so that the CPU time column holds all of the fit's work even on a loaded machine.
void FitWithSolver(benchmark::State& state, TrackerOptions::Solver solver) {
  const Scene& s = GetScene();
  const std::vector<std::vector<cv::Mat>> masks = AllSilhouettes(s);
  TrackerOptions options;
  options.solver = solver;
  options.threads = 1;
  PoseTracker tracker(s.body, s.rig.cameras, options);
  tracker.Track(masks[0]);  // initialization from the visual hull, not timed
  int f = 1, n = 0, iterations = 0;
  double fit = 0, err = 0, worst = 0, iou_sum = 0;
  for (auto _ : state) {
    const TrackFrameSummary sum = tracker.Track(masks[f]);
    fit += sum.fit_seconds;
    iterations += sum.iterations;
    const double e =
        (tracker.Joints() - JointPositions(s.body.skeleton, s.motion[f])).rowwise().norm().mean();
    err += e;
    worst = std::max(worst, e);
    iou_sum += sum.MeanIoU();
    ++n;
    NextFrame(state, masks[0], &tracker, &f);
  }
  state.counters["fit_ms"] = 1e3 * fit / n;
  state.counters["iterations"] = static_cast<double>(iterations) / n;
  state.counters["joint_err_mm"] = 1e3 * err / n;
  state.counters["worst_joint_err_mm"] = 1e3 * worst;
  state.counters["mean_iou"] = iou_sum / n;
}
void BM_FitHandRolled(benchmark::State& state) {
  FitWithSolver(state, TrackerOptions::Solver::kHandRolled);
}
void BM_FitCeres(benchmark::State& state) { FitWithSolver(state, TrackerOptions::Solver::kCeres); }
BENCHMARK(BM_FitHandRolled)->Unit(benchmark::kMillisecond)->Iterations(46);
BENCHMARK(BM_FitCeres)->Unit(benchmark::kMillisecond)->Iterations(46);

// One iteration = a frame whose start has the legs the wrong way round: the tracker state after
// the frame before it (tracked, with its IoU histories), left and right hip and knee swapped.
// The frame of the sequence with the widest stride after the failure test's history is full.
// Times the whole frame (fit, IoU, failure test, recovery starts) and the recovery alone.
void BM_RecoverSwappedLegs(benchmark::State& state) {
  const Scene& s = GetScene();
  const std::vector<std::vector<cv::Mat>> masks = AllSilhouettes(s);
  TrackerOptions options;
  PoseTracker tracker(s.body, s.rig.cameras, options);
  const PoseSpace& space = tracker.space();
  const auto stride = [&](int f) {
    const Eigen::VectorXd p = space.FromPose(s.motion[f]);
    return std::abs(p[space.Find("left_hip_flex")] - p[space.Find("right_hip_flex")]);
  };
  int widest = options.failure_window + 1;
  for (int f = widest; f < kFrames; ++f)
    if (stride(f) > stride(widest)) widest = f;
  for (int f = 0; f < widest; ++f) tracker.Track(masks[f]);  // the history, not timed
  TrackerState lost = tracker.State();
  for (const char* dof : {"hip_flex", "knee_flex"})
    std::swap(lost.params[space.Find(std::string("left_") + dof)],
              lost.params[space.Find(std::string("right_") + dof)]);
  double recovery = 0, err = 0;
  int recovered = 0, n = 0;
  for (auto _ : state) {
    tracker.SetState(lost);
    const TrackFrameSummary sum = tracker.Track(masks[widest]);
    recovery += sum.recovery_seconds;
    recovered += sum.termination == TrackTermination::kRecovered ||
                 sum.termination == TrackTermination::kReinitialized;
    err += (tracker.Joints() - JointPositions(s.body.skeleton, s.motion[widest]))
               .rowwise()
               .norm()
               .mean();
    ++n;
  }
  state.counters["frame"] = widest;
  state.counters["stride_deg"] = stride(widest) * 180 / M_PI;
  state.counters["recovery_ms"] = 1e3 * recovery / n;
  state.counters["recovered"] = static_cast<double>(recovered) / n;
  state.counters["joint_err_mm"] = 1e3 * err / n;
}
BENCHMARK(BM_RecoverSwappedLegs)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(10);

}  // namespace
}  // namespace mvcap

// BENCHMARK_MAIN with the heap settings of mvcap's main.
int main(int argc, char** argv) {
  mvcap::KeepFreedMemoryForReuse();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
