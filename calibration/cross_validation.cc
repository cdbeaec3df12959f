#include "calibration/cross_validation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace mvcap {
namespace {

std::string Fmt(const char* fmt, double a) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, a);
  return buf;
}

// The standard normal's upper quantile: z with P(Z > z) = p (bisection on erfc).
double NormalUpperQuantile(double p) {
  double lo = -10, hi = 10;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(mid / std::sqrt(2.0)) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// The chi-square quantile with `dof` degrees of freedom exceeded with probability p
// (Wilson-Hilferty: within 1% of the exact value for p = 0.01 from one degree of freedom on).
double ChiSquareUpperQuantile(int dof, double p) {
  const double k = dof, z = NormalUpperQuantile(p);
  const double a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + z * std::sqrt(a), 3);
}

Rigid3d FromFirst(const Rig& rig, int c) {
  return rig.cameras[c].cam_from_world * rig.cameras[0].cam_from_world.Inverse();
}

double Z(double a, double b, double sa, double sb) {
  const double s = std::sqrt(sa * sa + sb * sb);
  return s > 0 ? std::abs(a - b) / s : 0;
}

// Camera c of the two halves against each other.
CameraCrossValidation CompareCamera(const Rig& a, const RigCalibrationSummary& sa, const Rig& b,
                                    const RigCalibrationSummary& sb, int c,
                                    const CrossValidationOptions& options) {
  const Camera& ca = a.cameras[c];
  const Camera& cb = b.cameras[c];
  const CameraUncertainty& ua = sa.uncertainty.cameras[c];
  const CameraUncertainty& ub = sb.uncertainty.cameras[c];
  CameraCrossValidation out;
  out.name = ca.name;
  out.first_fx = ca.fx();
  out.second_fx = cb.fx();
  const auto add = [&](const char* what, double z) {
    out.quantities.push_back(what);
    out.z.push_back(z);
  };
  if (!ua.intrinsics_fixed || !ub.intrinsics_fixed) {
    add("fx", Z(ca.fx(), cb.fx(), ua.fx_std_px, ub.fx_std_px));
    add("fy", Z(ca.fy(), cb.fy(), ua.fy_std_px, ub.fy_std_px));
    add("cx", Z(ca.cx(), cb.cx(), ua.cx_std_px, ub.cx_std_px));
    add("cy", Z(ca.cy(), cb.cy(), ua.cy_std_px, ub.cy_std_px));
  }
  if (c > 0) {
    const Rigid3d ra = FromFirst(a, c), rb = FromFirst(b, c);
    add("rotation", Z(RotationDifferenceDeg(ra, rb), 0, ua.rotation_std_deg, ub.rotation_std_deg));
    add("centre", Z(1e3 * (ra.Inverse().translation - rb.Inverse().translation).norm(), 0,
                    ua.centre_std_mm, ub.centre_std_mm));
  }
  if (out.z.empty()) return out;
  double sum_z2 = 0;
  for (double z : out.z) sum_z2 += z * z;
  out.ratio = std::sqrt(sum_z2 / out.z.size());
  out.consistent =
      sum_z2 <= ChiSquareUpperQuantile(static_cast<int>(out.z.size()), options.inconsistency_p);
  if (!out.consistent && options.inflate) out.scale = std::max(1.0, out.ratio);
  return out;
}

// Multiplies every standard deviation of u (and its covariance by scale^2) by scale.
void ScaleUncertainty(double scale, CameraUncertainty* u) {
  for (double* s :
       {&u->fx_std_px, &u->fy_std_px, &u->cx_std_px, &u->cy_std_px, &u->focal_std_percent,
        &u->rotation_std_deg, &u->centre_std_mm, &u->time_offset_std_ms,
        &u->projection_std_median_px, &u->projection_std_max_px})
    *s *= scale;
  for (double& s : u->dist_std) s *= scale;
  for (double& s : u->projection_std_px) s *= scale;
  u->covariance *= scale * scale;
}

// What to record for a camera whose halves disagree: with its intrinsics held (given or from an
// intrinsics take) only its pose is in question.
std::string Remedy(bool intrinsics_held) {
  return intrinsics_held ? "its intrinsics are held, so check that they belong to this camera and "
                           "mode, and record the board through more of this camera's view together "
                           "with its neighbours"
                         : "record an intrinsics take for it or give known intrinsics";
}

// Some camera has an accepted view in frame f.
bool HasView(const TakeDetections& detections, int64_t f) {
  for (const auto& cam : detections.per_camera)
    if (f < static_cast<int64_t>(cam.size()) && cam[f].ok()) return true;
  return false;
}

// One half of the take calibrated alone, from the full run's result, in the first camera's frame.
bool CalibrateHalf(const Board& board, const TakeDetections& half,
                   const RigCalibrationOptions& options, const Rig& full_rig, const char* which,
                   Rig* rig, RigCalibrationSummary* s, std::string* error) {
  RigCalibrationOptions o = options;
  o.floor_frame = -1;
  o.initial_poses = full_rig;
  // Held intrinsics are the full run's unchanged; free ones start from its result.
  o.initial_intrinsics = full_rig;
  std::string why;
  if (!CalibrateRig(board, half, o, rig, s, &why) || !s->uncertainty.computed) {
    *error = std::string("the ") + which +
             " half alone: " + (why.empty() ? s->uncertainty.message : why);
    return false;
  }
  return true;
}

}  // namespace

void CrossValidationOptions::Check() const {
  if (!(inconsistency_p > 0 && inconsistency_p < 0.5))
    throw std::invalid_argument("CrossValidationOptions: inconsistency_p must be in (0, 0.5)");
}

int64_t MiddleSharedFrame(const TakeDetections& detections) {
  std::vector<int64_t> shared;
  for (int64_t f = 0; f < detections.num_frames; ++f) {
    int seen = 0;
    for (const auto& cam : detections.per_camera)
      seen += f < static_cast<int64_t>(cam.size()) && cam[f].ok();
    if (seen >= 2) shared.push_back(f);
  }
  return shared.empty() ? detections.num_frames / 2 : shared[shared.size() / 2];
}

TakeDetections DetectionsInFrames(const TakeDetections& detections, int64_t first, int64_t last) {
  TakeDetections out = detections;
  for (auto& cam : out.per_camera)
    for (int64_t f = 0; f < static_cast<int64_t>(cam.size()); ++f)
      if (f < first || f >= last) {
        cam[f] = BoardDetection();
        cam[f].rejected = "not processed";
      }
  return out;
}

TakeDetections DetectionsOfAlternateBlocks(const TakeDetections& detections, int block,
                                           int parity) {
  if (block < 1) throw std::invalid_argument("DetectionsOfAlternateBlocks: block must be >= 1");
  TakeDetections out = detections;
  int rank = 0;
  for (int64_t f = 0; f < detections.num_frames; ++f) {
    if (HasView(detections, f) && (rank++ / block) % 2 == parity) continue;
    for (auto& cam : out.per_camera)
      if (f < static_cast<int64_t>(cam.size())) {
        cam[f] = BoardDetection();
        cam[f].rejected = "not processed";
      }
  }
  return out;
}

TakeDetections DetectionsOfAlternateFrames(const TakeDetections& detections, int parity) {
  return DetectionsOfAlternateBlocks(detections, 1, parity);
}

std::vector<int> AlternateBlockSizes(const TakeDetections& detections) {
  int frames_with_view = 0;
  for (int64_t f = 0; f < detections.num_frames; ++f) frames_with_view += HasView(detections, f);
  std::vector<int> sizes;
  for (int block = frames_with_view / 4; block > 1; block /= 2) sizes.push_back(block);
  sizes.push_back(1);
  return sizes;
}

std::string CrossValidationSummary::BriefReport() const {
  if (!computed) return "Cross-validation not computed: " + message;
  std::ostringstream os;
  if (split == CrossValidationSplit::kHalvesInTime)
    os << "Cross-validation (halves split at frame " << split_frame << "):";
  else
    os << "Cross-validation (alternate runs of " << block_frames << " frame"
       << (block_frames == 1 ? "" : "s") << "; " << halves_in_time_message << "):";
  for (const CameraCrossValidation& c : cameras) {
    if (c.z.empty()) continue;
    const size_t worst = std::max_element(c.z.begin(), c.z.end()) - c.z.begin();
    os << " " << c.name << " " << Fmt("%.2f", c.ratio) << "x (worst " << c.quantities[worst] << " "
       << Fmt("%.1f", c.z[worst]) << " std"
       << (c.consistent  ? ""
           : c.scale > 1 ? ", std scaled by " + Fmt("%.2f", c.scale)
                         : ", inconsistent")
       << ");";
  }
  return os.str();
}

bool CrossValidateRig(const Board& board, const TakeDetections& detections,
                      const RigCalibrationOptions& options, const Rig& full_rig,
                      const CrossValidationOptions& cv_options, RigCalibrationSummary* full,
                      CrossValidationSummary* cv) {
  cv_options.Check();
  *cv = CrossValidationSummary();
  cv->split_frame = static_cast<int>(MiddleSharedFrame(detections));
  Rig a, b;
  RigCalibrationSummary sa, sb;
  if (!CalibrateHalf(board, DetectionsInFrames(detections, 0, cv->split_frame), options, full_rig,
                     "first", &a, &sa, &cv->message) ||
      !CalibrateHalf(board, DetectionsInFrames(detections, cv->split_frame, detections.num_frames),
                     options, full_rig, "second", &b, &sb, &cv->message)) {
    cv->split = CrossValidationSplit::kAlternateFrames;
    cv->halves_in_time_message = cv->message;
    // Runs as long as both halves allow: neighbouring frames share their errors (the board's
    // motion blur, a camera's lag), so the longer the runs, the more independent the halves.
    bool calibrated = false;
    for (int block : AlternateBlockSizes(detections)) {
      cv->block_frames = block;
      calibrated = CalibrateHalf(board, DetectionsOfAlternateBlocks(detections, block, 0), options,
                                 full_rig, "odd-run", &a, &sa, &cv->message) &&
                   CalibrateHalf(board, DetectionsOfAlternateBlocks(detections, block, 1), options,
                                 full_rig, "even-run", &b, &sb, &cv->message);
      if (calibrated) break;
    }
    if (!calibrated) {
      cv->message = cv->halves_in_time_message + "; " + cv->message;
      return false;
    }
  }
  cv->computed = true;
  std::vector<std::string> extra;
  for (size_t c = 0; c < a.cameras.size(); ++c) {
    CameraCrossValidation r = CompareCamera(a, sa, b, sb, static_cast<int>(c), cv_options);
    const bool held =
        c < full->uncertainty.cameras.size() && full->uncertainty.cameras[c].intrinsics_fixed;
    if (r.scale > 1 && c < full->uncertainty.cameras.size())
      ScaleUncertainty(r.scale, &full->uncertainty.cameras[c]);
    if (!r.consistent) {
      const size_t worst = std::max_element(r.z.begin(), r.z.end()) - r.z.begin();
      extra.push_back(
          "camera " + r.name + ": the two halves of the take disagree by " + Fmt("%.1f", r.ratio) +
          " times their reported std (worst " + r.quantities[worst] + ", " +
          Fmt("%.1f", r.z[worst]) + " std; fx " + Fmt("%.1f", r.first_fx) + " vs " +
          Fmt("%.1f", r.second_fx) + " px)" +
          (r.scale > 1 ? ", so its uncertainty is scaled by " + Fmt("%.2f", r.scale) : "") +
          ": these views do not fix it as well as their residuals suggest; " + Remedy(held));
    }
    cv->cameras.push_back(std::move(r));
  }
  if (full->uncertainty.computed) {
    full->uncertainty.warnings = UncertaintyWarnings(full->uncertainty, options.uncertainty);
    full->uncertainty.warnings.insert(full->uncertainty.warnings.end(), extra.begin(), extra.end());
  }
  return true;
}

}  // namespace mvcap
