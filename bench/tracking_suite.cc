// The tracking development suite (not a pass/fail test, not run by CI): tracks takes that our
// studio did not make and prints, per take,
//  - limb-joint error (hips, knees, ankles, shoulders, elbows, wrists: the joints two skeletons
//    agree on) against the take's ground truth: mean over frames, worst frame, frames lost
//    (limb mean above `kLostMm`) and the longest lost span;
//  - the template's IoU per camera, and the held-out camera's IoU (a second run fitted to the
//    other cameras only);
//  - the silhouettes' IoU against the exact masks, their false-positive and missed shares;
//  - re-initializations, frames/s of silhouettes + fit.
//
// Takes: ../shared/data/video/blender_dev/* (Blender Cycles renders of the MakeHuman body driven
// by CMU motions, in a textured room with a sun and cast shadows; clean plates, exact masks,
// ground-truth joints), or with --data the synthetic studio's suite takes written by
// bench/tracking_studio_suite in the same layout.
//
// Usage: tracking_suite [--data DIR] [--out DIR] [--take NAME]... [--frames N] [--held-out CAM]
//                       [--no-held-out] [--adapt-shape | --no-adapt-shape] [--no-recovery]
//                       [--silhouettes-only]
// --take fixture scores the silhouettes of our own testdata/performance against its exact ones.
// Prints "skipped: ..." and exits 0 when the data are absent.

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/take.h"
#include "core/memory_reuse.h"
#include "deform/mesh_io.h"
#include "deform/skeleton.h"
#include "deform/skinned_mesh.h"
#include "render/rasterizer.h"
#include "studio/body_generator.h"
#include "tracking/take_tracker.h"
#include "tracking/track_io.h"

namespace fs = std::filesystem;
using namespace mvcap;

namespace {

/// A frame whose limb-joint mean error exceeds this counts as lost (the suite's worst-frame
/// target).
constexpr double kLostMm = 80.0;

const std::vector<std::string>& LimbJoints() {
  static const std::vector<std::string> names = {
      "left_hip",      "left_knee",  "left_ankle", "right_hip",      "right_knee",  "right_ankle",
      "left_shoulder", "left_elbow", "left_wrist", "right_shoulder", "right_elbow", "right_wrist"};
  return names;
}

struct SuiteOptions {
  fs::path data = fs::path(MVCAP_SHARED_DATA_DIR) / "video" / "blender_dev";
  fs::path out = "/tmp/mvcap_tracking_suite";
  std::vector<std::string> takes;
  int frames = -1;
  std::string held_out = "cam07";
  bool silhouettes_only = false;
  /// The tracking options the flags set (silhouettes, shape, surface, tracker); each run adds
  /// its outputs, frames and cameras.
  TakeTrackOptions track;
};

/// Ground-truth standard joints per frame: gt/joints.csv (BVH names) through gt/joint_map.csv.
bool ReadGroundTruthJoints(const fs::path& take_dir, std::map<int, Eigen::MatrixX3d>* joints,
                           std::string* error) {
  std::map<std::string, std::string> standard_from_bvh;
  std::ifstream map_in(take_dir / "gt" / "joint_map.csv");
  std::string line;
  std::getline(map_in, line);
  while (std::getline(map_in, line)) {
    std::stringstream ss(line);
    std::string bvh, standard;
    std::getline(ss, bvh, ',');
    std::getline(ss, standard, ',');
    standard_from_bvh[bvh] = standard;
  }
  std::ifstream in(take_dir / "gt" / "joints.csv");
  if (!in || standard_from_bvh.empty()) {
    *error = (take_dir / "gt").string() + ": joints.csv or joint_map.csv missing";
    return false;
  }
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string f, name, x, y, z;
    std::getline(ss, f, ',');
    std::getline(ss, name, ',');
    std::getline(ss, x, ',');
    std::getline(ss, y, ',');
    std::getline(ss, z, ',');
    const auto it = standard_from_bvh.find(name);
    if (it == standard_from_bvh.end()) continue;
    const int j = FindStandardJoint(it->second);
    if (j < 0) continue;
    Eigen::MatrixX3d& J = (*joints)[std::stoi(f)];
    if (J.rows() == 0) J = Eigen::MatrixX3d::Constant(kNumStandardJoints, 3, NAN);
    J.row(j) << std::stod(x), std::stod(y), std::stod(z);
  }
  return !joints->empty();
}

/// Per-frame limb-joint mean error (m) of `tracked` against `truth`, in the order of `frames`.
std::vector<double> LimbErrors(const std::vector<int>& frames,
                               const std::map<int, Eigen::MatrixX3d>& tracked,
                               const std::map<int, Eigen::MatrixX3d>& truth) {
  std::vector<double> errors;
  for (int f : frames) {
    const auto a = tracked.find(f), b = truth.find(f);
    if (a == tracked.end() || b == truth.end()) continue;
    double sum = 0;
    int n = 0;
    for (const std::string& name : LimbJoints()) {
      const int j = FindStandardJoint(name);
      const Eigen::Vector3d d = a->second.row(j) - b->second.row(j);
      if (!d.allFinite()) continue;
      sum += d.norm(), ++n;
    }
    errors.push_back(n ? sum / n : NAN);
  }
  return errors;
}

/// Limb segment lengths (m; left and right averaged) of the first frame of `joints` present in
/// `frames`: they do not depend on the pose, so the tracked joints give the fitted template's.
std::map<std::string, double> SegmentLengths(const std::vector<int>& frames,
                                             const std::map<int, Eigen::MatrixX3d>& joints) {
  static const std::pair<const char*, std::pair<const char*, const char*>> kSegments[] = {
      {"thigh", {"hip", "knee"}},
      {"shin", {"knee", "ankle"}},
      {"upper arm", {"shoulder", "elbow"}},
      {"forearm", {"elbow", "wrist"}},
      {"hip width", {"", ""}},
      {"shoulder width", {"", ""}}};
  std::map<std::string, double> out;
  for (int f : frames) {
    const auto it = joints.find(f);
    if (it == joints.end()) continue;
    const Eigen::MatrixX3d& J = it->second;
    const auto at = [&](const std::string& name) -> Eigen::Vector3d {
      return J.row(FindStandardJoint(name)).transpose();
    };
    for (const auto& [name, ends] : kSegments) {
      const std::string a = ends.first, b = ends.second;
      if (a.empty()) {
        const std::string part = std::string(name) == "hip width" ? "hip" : "shoulder";
        out[name] = (at("left_" + part) - at("right_" + part)).norm();
        continue;
      }
      out[name] = 0.5 * ((at("left_" + a) - at("left_" + b)).norm() +
                         (at("right_" + a) - at("right_" + b)).norm());
    }
    break;
  }
  return out;
}

void PrintSegmentLengths(const std::vector<int>& frames,
                         const std::map<int, Eigen::MatrixX3d>& tracked,
                         const std::map<int, Eigen::MatrixX3d>& truth) {
  const auto ours = SegmentLengths(frames, tracked), gt = SegmentLengths(frames, truth);
  std::printf("  segment lengths, fitted / truth (mm):");
  for (const auto& [name, v] : ours)
    if (gt.count(name))
      std::printf(" %s %.0f/%.0f (%+.0f%%)", name.c_str(), 1000 * v, 1000 * gt.at(name),
                  100 * (v / gt.at(name) - 1));
  std::printf("\n");
}

struct SilhouetteScore {
  double iou = 0, false_positive = 0, missed = 0;  // shares of the exact mask's area
};

/// Silhouettes written by TrackTake (silhouettes/<cam>.avi) against the exact masks.
bool ScoreSilhouettes(const fs::path& masks_dir, const fs::path& out, const std::string& cam,
                      int first_frame, SilhouetteScore* score) {
  std::vector<cv::Mat> ours;
  if (!ReadMaskVideo((out / "silhouettes" / (cam + ".avi")).string(), &ours)) return false;
  double inter = 0, uni = 0, fp = 0, miss = 0, area = 0;
  for (size_t k = 0; k < ours.size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", first_frame + static_cast<int>(k));
    const cv::Mat exact = cv::imread((masks_dir / cam / name).string(), cv::IMREAD_GRAYSCALE) > 127;
    if (exact.empty() || exact.size() != ours[k].size()) return false;
    inter += cv::countNonZero(exact & ours[k]);
    uni += cv::countNonZero(exact | ours[k]);
    fp += cv::countNonZero(ours[k] & ~exact);
    miss += cv::countNonZero(exact & ~ours[k]);
    area += cv::countNonZero(exact);
  }
  score->iou = inter / std::max(1.0, uni);
  score->false_positive = fp / std::max(1.0, area);
  score->missed = miss / std::max(1.0, area);
  return true;
}

/// Frame `f`'s exact mask of `camera` (CV_8U, 255 inside) and the tracked template's mesh
/// (template_mesh/NNNNNN.ply under `out`); false when either file is missing or unreadable.
bool ReadScoredFrame(const fs::path& out, const fs::path& masks_dir, const Camera& camera, int f,
                     cv::Mat* exact, TriMesh* mesh) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d", f);
  std::string error;
  *exact = cv::imread((masks_dir / camera.name / (std::string(name) + ".png")).string(),
                      cv::IMREAD_GRAYSCALE) > 127;
  return !exact->empty() &&
         ReadMesh((out / "template_mesh" / (std::string(name) + ".ply")).string(), mesh, &error);
}

/// Per frame, the tracked template (template_mesh/NNNNNN.ply under `out`) rasterized into
/// `camera` against the exact mask of that frame: IoU per frame (NaN where a file is missing).
/// The tracker's own IoU is against the extracted silhouettes, whose shadows and misses bound it;
/// this one is what the suite's template-IoU target is judged on.
std::vector<double> TemplateMaskIoU(const fs::path& out, const fs::path& masks_dir,
                                    const Camera& camera, const std::vector<int>& frames) {
  std::vector<double> iou;
  cv::Mat exact, model;
  TriMesh mesh;
  for (int f : frames) {
    if (!ReadScoredFrame(out, masks_dir, camera, f, &exact, &mesh)) {
      iou.push_back(NAN);
      continue;
    }
    RasterizeSilhouette(camera, mesh.V, mesh.F, RasterOptions(), &model);
    const double inter = cv::countNonZero(exact & model), uni = cv::countNonZero(exact | model);
    iou.push_back(inter / std::max(1.0, uni));
  }
  return iou;
}

/// Body regions the template's IoU loss is split into, by the standard joint whose segment a
/// vertex belongs to (SkinnedMesh::labels): left and right together.
const std::vector<std::string>& RegionNames() {
  static const std::vector<std::string> names = {"head+neck", "torso",  "upper arms", "forearms",
                                                 "hands",     "thighs", "shins",      "feet"};
  return names;
}

/// The region (index into RegionNames) of a standard joint's segment.
int RegionOfJoint(int joint) {
  // pelvis spine chest neck head, shoulder elbow wrist (left, right), hip knee ankle toe (l, r)
  static constexpr int kRegion[kNumStandardJoints] = {1, 1, 1, 0, 0, 2, 3, 4, 2, 3,
                                                      4, 5, 6, 7, 7, 5, 6, 7, 7};
  return kRegion[joint];
}

/// Where the template's silhouette differs from the exact masks, summed over frames: pixels
/// the model covers outside the mask (extra) and mask pixels it misses, each given to a body
/// region: an extra pixel to the region of the model's visible face there, a missed pixel to the
/// region of the nearest model pixel (a distance transform over the label image).
struct RegionLoss {
  std::vector<double> extra = std::vector<double>(8, 0.0), missed = std::vector<double>(8, 0.0);
  double union_px = 0;
};

/// Adds one camera's frames (template_mesh/NNNNNN.ply under `out`, vertex labels `labels` of the
/// template the meshes share) to `loss`.
void AddRegionLoss(const fs::path& out, const fs::path& masks_dir, const Camera& camera,
                   const std::vector<int>& frames, const std::vector<int>& labels,
                   RegionLoss* loss) {
  RasterBuffers buffers;
  cv::Mat exact;
  TriMesh mesh;
  for (int f : frames) {
    if (!ReadScoredFrame(out, masks_dir, camera, f, &exact, &mesh) ||
        static_cast<size_t>(mesh.V.rows()) != labels.size())
      continue;
    Eigen::VectorXi face_region(mesh.F.rows());
    for (int t = 0; t < mesh.F.rows(); ++t) face_region(t) = RegionOfJoint(labels[mesh.F(t, 0)]);
    Rasterize(camera, mesh.V, mesh.F, face_region, RasterOptions(), &buffers);
    const cv::Mat model = buffers.triangle_id >= 0;
    cv::Mat distance, nearest;  // nearest: 1-based index of the nearest model pixel
    cv::distanceTransform(~model, distance, nearest, cv::DIST_L2, cv::DIST_MASK_5,
                          cv::DIST_LABEL_PIXEL);
    std::vector<int> region_of_index(1, 7);
    for (int y = 0; y < model.rows; ++y)
      for (int x = 0; x < model.cols; ++x)
        if (model.at<uchar>(y, x)) region_of_index.push_back(buffers.label.at<int16_t>(y, x));
    for (int y = 0; y < model.rows; ++y)
      for (int x = 0; x < model.cols; ++x) {
        const bool in_model = model.at<uchar>(y, x), in_mask = exact.at<uchar>(y, x);
        loss->union_px += in_model || in_mask;
        if (in_model && !in_mask) loss->extra[buffers.label.at<int16_t>(y, x)] += 1;
        const int k = nearest.at<int>(y, x);
        if (!in_model && in_mask && k < static_cast<int>(region_of_index.size()))
          loss->missed[region_of_index[k]] += 1;
      }
  }
}

/// "IoU lost by region" lines: each region's extra and missed pixels as shares of the union.
void PrintRegionLoss(const RegionLoss& loss) {
  std::printf("  template IoU lost by region (extra + missed, %% of the union):");
  for (size_t r = 0; r < RegionNames().size(); ++r)
    std::printf(" %s %.1f+%.1f", RegionNames()[r].c_str(),
                100 * loss.extra[r] / std::max(1.0, loss.union_px),
                100 * loss.missed[r] / std::max(1.0, loss.union_px));
  std::printf("\n");
}

/// The rig's camera called `name` (throws std::invalid_argument when there is none).
const Camera& CameraNamed(const Rig& rig, const std::string& name) {
  const int c = rig.Find(name);
  if (c < 0) throw std::invalid_argument("no camera " + name + " in the rig");
  return rig.cameras[c];
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  int n = 0;
  for (double x : v)
    if (std::isfinite(x)) s += x, ++n;
  return n ? s / n : NAN;
}

/// The take folder of a blender_dev take, read as a bare folder of videos with its clean plates.
bool OpenTake(const fs::path& dir, Take* take, Rig* rig, std::string* error) {
  if (!ReadRig((dir / "rig.yaml").string(), rig, error)) return false;
  ReadTakeOptions ro;
  ro.verify_frames = false;
  if (!ReadTake(dir.string(), ro, take, error)) return false;
  for (TakeCamera& tc : take->cameras) {
    const fs::path plate = dir / "background" / (tc.name + ".png");
    if (fs::exists(plate)) tc.background = plate.string();
  }
  return true;
}

/// The region split of the template's IoU loss over every camera of a run (labels of
/// OUT/template_adapted.json when the shape was adapted, else of `body`).
void PrintRegionLossOfRun(const fs::path& out, const fs::path& masks_dir, const Rig& rig,
                          const TrackReport& report, const SkinnedMesh& body) {
  std::vector<int> labels = body.labels;
  SkinnedMesh adapted;
  std::string error;
  if (fs::exists(out / "template_adapted.json") &&
      ReadSkinnedMesh((out / "template_adapted.ply").string(),
                      (out / "template_adapted.json").string(), &adapted, &error))
    labels = adapted.labels;
  RegionLoss loss;
  for (const std::string& cam : report.cameras)
    AddRegionLoss(out, masks_dir, CameraNamed(rig, cam), report.frames, labels, &loss);
  PrintRegionLoss(loss);
}

struct RunResult {
  TrackReport report;
  std::map<int, Eigen::MatrixX3d> joints;
};

bool Run(const Take& take, const Rig& rig, const SkinnedMesh& body, TakeTrackOptions options,
         const fs::path& out, RunResult* result, std::string* error) {
  fs::create_directories(out);
  if (!TrackTake(take, rig, body, options, out.string(), &result->report, error)) return false;
  const SkinnedMesh& used = body;
  return ReadJointsCsv((out / "joints.csv").string(), used.skeleton.names, &result->joints, error);
}

void PrintLimbFigures(const std::vector<int>& frames, const std::vector<double>& e) {
  double mean = 0, worst = 0;
  int worst_frame = -1, lost = 0, span = 0, longest = 0;
  for (size_t k = 0; k < e.size(); ++k) {
    mean += e[k] / e.size();
    if (e[k] > worst) worst = e[k], worst_frame = frames[k];
    const bool is_lost = e[k] * 1000 > kLostMm;
    lost += is_lost;
    span = is_lost ? span + 1 : 0;
    longest = std::max(longest, span);
  }
  std::printf(
      "  limb joints: mean %.1f mm, worst frame %d: %.1f mm, frames lost (> %.0f mm) %d, "
      "longest lost span %d\n",
      1000 * mean, worst_frame, 1000 * worst, kLostMm, lost, longest);
  std::printf("  per frame (mm):");
  for (size_t k = 0; k < e.size(); ++k) std::printf(" %.0f", 1000 * e[k]);
  std::printf("\n");
}

// The silhouette stage alone (mvcap silhouettes' defaults) against the exact masks.
int ScoreSilhouetteStage(const Take& take, const Rig& rig, const fs::path& masks_dir,
                         const fs::path& out, const SilhouetteOptions& options) {
  std::string error;
  std::vector<SilhouetteTakeStats> stats;
  fs::create_directories(out);
  const auto t0 = std::chrono::steady_clock::now();
  if (!ExtractTakeSilhouettes(take, &rig, options, 25, out.string(), &stats, &error)) {
    std::fprintf(stderr, "error: %s\n", error.c_str());
    return 1;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("  silhouettes: %.2f s for %lld frames x %zu cameras\n", s,
              static_cast<long long>(take.frame_count), take.cameras.size());
  std::printf("  %-6s %10s %8s %8s\n", "camera", "sil. IoU", "sil. FP", "missed");
  for (const TakeCamera& tc : take.cameras) {
    SilhouetteScore sc;
    if (!ScoreSilhouettes(masks_dir, out, tc.name, 0, &sc)) continue;
    std::printf("  %-6s %10.4f %7.1f%% %7.1f%%\n", tc.name.c_str(), sc.iou, 100 * sc.false_positive,
                100 * sc.missed);
  }
  return 0;
}

int RunTake(const SuiteOptions& suite, const std::string& name) {
  if (name == "fixture") {  // our own performance take: silhouettes against its exact ones
    const fs::path data = MVCAP_TESTDATA_DIR;
    Take take;
    Rig rig;
    std::string error;
    if (!ReadTake((data / "performance").string(), ReadTakeOptions(), &take, &error) ||
        !ReadRig((data / "rig.yaml").string(), &rig, &error)) {
      std::fprintf(stderr, "error: %s\n", error.c_str());
      return 1;
    }
    std::printf("\n== fixture (testdata/performance): silhouettes only\n");
    return ScoreSilhouetteStage(take, rig, data / "performance_gt" / "silhouettes",
                                suite.out / "fixture" / "silhouettes_only",
                                suite.track.silhouettes);
  }
  const fs::path dir = suite.data / name;
  std::string error;
  Take take;
  Rig rig;
  std::map<int, Eigen::MatrixX3d> truth;
  if (!OpenTake(dir, &take, &rig, &error) || !ReadGroundTruthJoints(dir, &truth, &error)) {
    std::fprintf(stderr, "error: %s\n", error.c_str());
    return 1;
  }
  std::printf("\n== %s: %zu cameras, %lld frames at %.1f fps\n", name.c_str(), take.cameras.size(),
              static_cast<long long>(take.frame_count), take.cameras[0].fps);
  if (suite.silhouettes_only)
    return ScoreSilhouetteStage(take, rig, dir / "masks", suite.out / name / "silhouettes_only",
                                suite.track.silhouettes);
  const SkinnedMesh body = GenerateBody(BodyParams::Template());
  TakeTrackOptions options = suite.track;
  options.write_meshes = true;  // scored against the exact masks
  options.write_overlays = std::getenv("MVCAP_OVERLAYS") != nullptr;
  options.write_masks = true;
  options.max_frames = suite.frames;
  RunResult all;
  if (!Run(take, rig, body, options, suite.out / name / "all", &all, &error)) {
    std::fprintf(stderr, "error: %s: %s\n", name.c_str(), error.c_str());
    return 1;
  }
  const TrackReport& r = all.report;
  const auto extra = [&](const char* key) { return r.extra.count(key) ? r.extra.at(key) : 0.0; };
  std::printf(
      "  tracked %zu frames, %.2f frames/s (silhouettes + fit), re-initializations %g, "
      "recoveries %g, frames replaced by the backward pass %g, arm refits %g\n",
      r.frames.size(), r.fps, extra("reinitializations"), extra("recoveries"),
      extra("backward_frames"), extra("arm_refits"));
  for (const std::string& note : r.notes)
    if (note.find("shape") != std::string::npos || note.find("surface") != std::string::npos)
      std::printf("  %s\n", note.c_str());
  PrintLimbFigures(r.frames, LimbErrors(r.frames, all.joints, truth));
  PrintSegmentLengths(r.frames, all.joints, truth);
  std::printf("  %-6s %9s %9s %9s %10s %8s %8s\n", "camera", "IoU exact", "exact min", "IoU sil.",
              "sil. IoU", "sil. FP", "missed");
  for (size_t c = 0; c < r.cameras.size(); ++c) {
    SilhouetteScore s;
    const bool scored =
        ScoreSilhouettes(dir / "masks", suite.out / name / "all", r.cameras[c], 0, &s);
    const std::vector<double> exact = TemplateMaskIoU(suite.out / name / "all", dir / "masks",
                                                      CameraNamed(rig, r.cameras[c]), r.frames);
    double exact_min = 1;
    for (double v : exact)
      if (std::isfinite(v)) exact_min = std::min(exact_min, v);
    std::printf("  %-6s %9.4f %9.4f %9.4f %10.4f %7.1f%% %7.1f%%\n", r.cameras[c].c_str(),
                Mean(exact), exact_min, r.MeanIoU(static_cast<int>(c)), scored ? s.iou : NAN,
                scored ? 100 * s.false_positive : NAN, scored ? 100 * s.missed : NAN);
  }
  PrintRegionLossOfRun(suite.out / name / "all", dir / "masks", rig, r, body);
  for (const auto& [k, v] : r.timings_s) std::printf("  time %s: %.2f s\n", k.c_str(), v);
  if (suite.held_out.empty()) return 0;
  for (const TakeCamera& tc : take.cameras)
    if (tc.name != suite.held_out) options.cameras.push_back(tc.name);
  options.write_masks = false;
  RunResult held;
  if (!Run(take, rig, body, options, suite.out / name / ("without_" + suite.held_out), &held,
           &error)) {
    std::fprintf(stderr, "error: %s (held out %s): %s\n", name.c_str(), suite.held_out.c_str(),
                 error.c_str());
    return 1;
  }
  const TrackReport& h = held.report;
  const auto it = std::find(h.cameras.begin(), h.cameras.end(), suite.held_out);
  if (it != h.cameras.end())
    std::printf(
        "  held-out %s: IoU against the exact masks %.4f, against its silhouettes %.4f "
        "(fitted to the other %zu cameras)\n",
        suite.held_out.c_str(),
        Mean(TemplateMaskIoU(suite.out / name / ("without_" + suite.held_out), dir / "masks",
                             CameraNamed(rig, suite.held_out), h.frames)),
        h.MeanIoU(static_cast<int>(it - h.cameras.begin())), h.cameras.size() - 1);
  std::printf("  without %s:", suite.held_out.c_str());
  PrintLimbFigures(h.frames, LimbErrors(h.frames, held.joints, truth));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  KeepFreedMemoryForReuse();  // as mvcap's main does
  SuiteOptions suite;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "usage: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--data")
      suite.data = next();
    else if (a == "--out")
      suite.out = next();
    else if (a == "--take")
      suite.takes.push_back(next());
    else if (a == "--frames")
      suite.frames = std::stoi(next());
    else if (a == "--held-out")
      suite.held_out = next();
    else if (a == "--no-held-out")
      suite.held_out.clear();
    else if (a == "--adapt-shape")
      suite.track.adapt_shape = true;
    else if (a == "--no-adapt-shape")
      suite.track.adapt_shape = false;
    else if (a == "--no-recovery")
      suite.track.tracker.recovery_hypotheses = false;
    else if (a == "--no-refine-surface")
      suite.track.refine_surface = false;
    else if (a == "--silhouettes-only")
      suite.silhouettes_only = true;
    else if (a == "--interpenetration")
      suite.track.tracker.interpenetration_weight = std::stod(next());
    else if (a == "--hidden-arm-share")
      suite.track.tracker.hidden_arm_share = std::stod(next());
    else if (a == "--shadow-ncc")
      suite.track.silhouettes.shadow_ncc_min = std::stod(next());
    else if (a == "--shadow-ncc-covered")
      suite.track.silhouettes.shadow_ncc_covered = std::stod(next());
    else if (a == "--no-floor-shadow")
      suite.track.silhouettes.floor_shadow.enabled = false;
    else if (a == "--shape-min-scale")
      suite.track.shape.min_scale = std::stod(next());
    else if (a == "--shape-frames")
      suite.track.shape_frames = std::stoi(next());
    else if (a == "--surface-pose-rounds")
      suite.track.surface.pose_rounds = std::stoi(next());
    else if (a == "--surface-rounds")
      suite.track.surface.rounds = std::stoi(next());
    else if (a == "--surface-max-offset")
      suite.track.surface.max_offset_m = std::stod(next());
    else if (a == "--refine-iterations")
      suite.track.tracker.refine_iterations = std::stoi(next());
    else if (a == "--full-iterations")
      suite.track.tracker.full_iterations = std::stoi(next());
    else if (a == "--contour-points")
      suite.track.tracker.contour_points = std::stoi(next());
    else if (a == "--model-points")
      suite.track.tracker.model_points = std::stoi(next());
    else if (a == "--ceres")
      suite.track.tracker.solver = TrackerOptions::Solver::kCeres;
    else {
      std::fprintf(stderr,
                   "usage: tracking_suite [--data DIR] [--out DIR] [--take NAME]... "
                   "[--frames N] [--held-out CAM | --no-held-out] [--[no-]adapt-shape] "
                   "[--no-recovery] [--no-refine-surface] [--silhouettes-only] [--no-floor-shadow] "
                   "[--shadow-ncc X] [--interpenetration W] [--hidden-arm-share S] [--ceres] "
                   "[--shape-min-scale S] [--shape-frames N] [--surface-rounds N] "
                   "[--surface-max-offset M] [--surface-pose-rounds N] [--refine-iterations N] "
                   "[--full-iterations N] [--contour-points N] [--model-points N]\n");
      return 2;
    }
  }
  if (!fs::is_directory(suite.data)) {
    std::printf("skipped: %s is absent (the development takes live in ../shared/data)\n",
                suite.data.string().c_str());
    return 0;
  }
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  if (suite.takes.empty())
    for (const auto& e : fs::directory_iterator(suite.data))  // hidden: takes being written
      if (e.path().filename().string()[0] != '.' && fs::exists(e.path() / "rig.yaml"))
        suite.takes.push_back(e.path().filename().string());
  std::sort(suite.takes.begin(), suite.takes.end());
  int status = 0;
  for (const std::string& t : suite.takes) status |= RunTake(suite, t);
  return status;
}
