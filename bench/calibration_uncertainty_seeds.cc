// calibration/: do the reported standard deviations match the actual errors? Regenerates the
// synthetic studio's fixtures with other sensor-noise seeds (FixtureOptions::seed; a 10-frame
// performance take, kept in OUT_DIR/seed<N> for re-runs), calibrates each calibration take with
// the default options, and compares every camera's errors against the ground truth, in the gauge
// of the first camera (intrinsics; rotation and centre relative to it), with the reported
// uncertainty. Prints per quantity the RMS of the actual errors over seeds and cameras, the RMS
// of the reported standard deviations, their ratio, the RMS of the normalised errors and the
// fraction of errors within 3 reported std; the same for the sigma^2-scaled (iid) std. A seed's
// detections are cached in OUT_DIR/seed<N>/detections.json, so that a re-run costs only the
// bundle adjustments. --cluster-correction none|unbiased|leave-one-out: the frame-clustered
// covariance's leverage correction (UncertaintyOptions). Not a Google Benchmark: one long
// measurement. --cross-validate: each calibration is cross-validated (CrossValidateRig) and the
// std compared are those after its scaling.
//
//   calibration_uncertainty_seeds OUT_DIR [FIRST_SEED [COUNT]] [--cluster-correction C]
//   [--cross-validate]

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "calibration/board_detector.h"
#include "calibration/cross_validation.h"
#include "calibration/rig_calibrator.h"
#include "capture/take.h"
#include "studio/fixtures.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

// Within how many reported std an error counts as covered.
constexpr double kCoverageSigmas = 3.0;

struct Quantity {
  const char* name;
  double sum_err2 = 0, sum_std2 = 0, sum_z2 = 0;
  int n = 0, covered = 0;
  void Add(double err, double std) {
    sum_err2 += err * err;
    sum_std2 += std * std;
    if (std > 0) sum_z2 += (err / std) * (err / std);
    if (std::abs(err) <= kCoverageSigmas * std) ++covered;
    ++n;
  }
  void Print(const char* kind) const {
    const double e = std::sqrt(sum_err2 / n), s = std::sqrt(sum_std2 / n);
    std::printf(
        "%-14s %-8s actual RMS %.5g  std RMS %.5g  ratio %.2f  RMS(err/std) %.2f  within 3 std "
        "%d/%d\n",
        name, kind, e, s, e / s, std::sqrt(sum_z2 / n), covered, n);
  }
};

struct Quantities {
  std::vector<Quantity> q = {{"fx_px"}, {"fy_px"},        {"cx_px"},
                             {"cy_px"}, {"rotation_deg"}, {"centre_mm"}};
};

void PrintAll(const Quantities& reported, const Quantities& iid) {
  for (size_t k = 0; k < reported.q.size(); ++k) {
    reported.q[k].Print("reported");
    iid.q[k].Print("iid");
  }
}

void PrintCrossValidated(const Quantities& validated) {
  for (const Quantity& q : validated.q) q.Print("cross-v");
}

// Every camera's errors against the truth (intrinsics; rotation and centre relative to the
// first camera, in its gauge) with the std of `s` (reported) and the sigma^2-scaled ones (iid).
void Accumulate(const Rig& truth, const Rig& rig, const RigCalibrationSummary& s,
                Quantities* reported, Quantities* iid) {
  const Camera& t0 = truth.cameras[truth.Find(rig.cameras[0].name)];
  const Rigid3d est0 = rig.cameras[0].cam_from_world, true0 = t0.cam_from_world;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const Camera& e = rig.cameras[c];
    const Camera& t = truth.cameras[truth.Find(e.name)];
    const CameraUncertainty& u = s.uncertainty.cameras[c];
    const auto sd = [&](int k) { return std::sqrt(std::max(u.iid_covariance(k, k), 0.0)); };
    const std::array<double, 4> err = {e.fx() - t.fx(), e.fy() - t.fy(), e.cx() - t.cx(),
                                       e.cy() - t.cy()};
    const std::array<double, 4> std = {u.fx_std_px, u.fy_std_px, u.cx_std_px, u.cy_std_px};
    for (int k = 0; k < 4; ++k) {
      reported->q[k].Add(err[k], std[k]);
      iid->q[k].Add(err[k], sd(k));
    }
    if (c == 0) continue;  // the gauge: no pose error by construction
    const Rigid3d est_rel = e.cam_from_world * est0.Inverse(),
                  true_rel = t.cam_from_world * true0.Inverse();
    const double rot_err = RotationDifferenceDeg(est_rel, true_rel);
    const Eigen::Vector3d ce = est_rel.Inverse().translation, ct = true_rel.Inverse().translation;
    // The rotation and centre errors are norms of 3-vectors: their std is the RMS norm (the
    // trace's square root), so 3 std covers far more than 3 std of one coordinate does.
    reported->q[4].Add(rot_err, u.rotation_std_deg);
    reported->q[5].Add(1e3 * (ce - ct).norm(), u.centre_std_mm);
    iid->q[4].Add(rot_err, u.iid_rotation_std_deg);
    iid->q[5].Add(1e3 * (ce - ct).norm(), u.iid_centre_std_mm);
  }
}

bool LoadDetections(const fs::path& dir, const Board& board, TakeDetections* det,
                    std::string* error) {
  const std::string cache = (dir / "detections.json").string();
  if (fs::exists(cache) && ReadDetections(cache, board, det, error)) return true;
  Take take;
  if (!ReadTake((dir / "calibration").string(), ReadTakeOptions(), &take, error) ||
      !DetectBoardInTake(take, board, TakeDetectionOptions(), det, error))
    return false;
  return WriteDetections(cache, board, *det, error);
}

bool EnsureFixture(const fs::path& dir, uint64_t seed) {
  if (fs::exists(dir / "MANIFEST.sha256")) return true;
  FixtureOptions o;
  o.seed = seed;
  // Only the calibration take is read here: the shortest performance take keeps a seed's
  // generation mostly to the calibration take's rendering.
  o.performance_frames = 10;  // PerformanceMotion needs 10
  FixtureReport report;
  std::string error;
  std::printf("generating seed %llu into %s\n", static_cast<unsigned long long>(seed), dir.c_str());
  std::fflush(stdout);
  if (!GenerateFixtures(dir.string(), o, &report, &error)) {
    std::fprintf(stderr, "seed %llu: %s\n", static_cast<unsigned long long>(seed), error.c_str());
    return false;
  }
  return true;
}

int Run(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR [FIRST_SEED [COUNT]]\n", argv[0]);
    return 2;
  }
  std::vector<std::string> args;
  RigCalibrationOptions options;
  bool cross_validate = false;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--cross-validate") {
      cross_validate = true;
    } else if (std::string(argv[i]) == "--cluster-correction" && i + 1 < argc) {
      const std::string c = argv[++i];
      options.uncertainty.cluster_correction = c == "none"       ? ClusterCorrection::kNone
                                               : c == "unbiased" ? ClusterCorrection::kUnbiased
                                                                 : ClusterCorrection::kLeaveOneOut;
    } else {
      args.push_back(argv[i]);
    }
  }
  const fs::path out = args[0];
  const uint64_t first = args.size() > 1 ? std::strtoull(args[1].c_str(), nullptr, 10) : 1;
  const int count = args.size() > 2 ? std::atoi(args[2].c_str()) : 10;
  Quantities reported, iid, validated, iid_again;
  for (int i = 0; i < count; ++i) {
    const uint64_t seed = first + i;
    const fs::path dir = out / ("seed" + std::to_string(seed));
    if (!EnsureFixture(dir, seed)) return 1;
    std::string error;
    Board board;
    Rig truth;
    TakeDetections det;
    if (!ReadBoard((dir / "board.yaml").string(), &board, &error) ||
        !ReadRig((dir / "rig.yaml").string(), &truth, &error) ||
        !LoadDetections(dir, board, &det, &error)) {
      std::fprintf(stderr, "seed %llu: %s\n", static_cast<unsigned long long>(seed), error.c_str());
      return 1;
    }
    Rig rig;
    RigCalibrationSummary s;
    if (!CalibrateRig(board, det, options, &rig, &s, &error) || !s.uncertainty.computed) {
      std::fprintf(stderr, "seed %llu: %s %s\n", static_cast<unsigned long long>(seed),
                   error.c_str(), s.uncertainty.message.c_str());
      return 1;
    }
    Accumulate(truth, rig, s, &reported, &iid);
    if (cross_validate) {
      CrossValidationSummary cv;
      if (!CrossValidateRig(board, det, options, rig, CrossValidationOptions(), &s, &cv))
        std::printf("seed %llu: cross-validation not computed: %s\n",
                    static_cast<unsigned long long>(seed), cv.message.c_str());
      else
        std::printf("seed %llu: %s\n", static_cast<unsigned long long>(seed),
                    cv.BriefReport().c_str());
      Accumulate(truth, rig, s, &validated, &iid_again);
    }
    double worst_z = 0;
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      const Camera& t = truth.cameras[truth.Find(rig.cameras[c].name)];
      worst_z = std::max(
          worst_z, std::abs(rig.cameras[c].fx() - t.fx()) / s.uncertainty.cameras[c].fx_std_px);
    }
    std::printf("seed %llu: RMS %.3f px, sigma %.3f px, worst |fx err|/std %.2f\n",
                static_cast<unsigned long long>(seed), s.rms_px, s.uncertainty.sigma_px, worst_z);
    PrintAll(reported, iid);
    if (cross_validate) PrintCrossValidated(validated);
    std::fflush(stdout);
  }
  std::printf("over %d seeds:\n", count);
  PrintAll(reported, iid);
  if (cross_validate) PrintCrossValidated(validated);
  return 0;
}

}  // namespace
}  // namespace mvcap

int main(int argc, char** argv) { return mvcap::Run(argc, argv); }
