// The real-video measurement of tracking (not a pass/fail test): tracks the studio template
// through ../shared/data/video/pose2sim_single (4 portrait cameras, 100 frames at 60 fps, no
// clean plate, other people in the background, Qualisys calibration) and prints
//  - how the rig was made to match the decoded videos,
//  - per camera: the silhouettes' mean area and the mean IoU of the tracked template,
//  - frames tracked / initialized / re-initialized,
//  - per joint: the mean (median, max) distance of our joints to Pose2Sim's TRC keypoints,
//  - a check of the TRC axes and of the silhouettes: the fraction of projected TRC keypoints
//    that fall inside our silhouettes, per camera.
//
// Usage: pose2sim_real [DATA_DIR [OUT_DIR]]
//   DATA_DIR defaults to ../shared/data/video/pose2sim_single (relative to the source tree);
//   OUT_DIR to /tmp/mvcap_pose2sim (joints.csv, report.json, overlay/ and silhouettes/ videos).
// Prints "skipped: ..." and exits 0 when the data are absent.
//
// Decisions (see README.md, "Real video: Pose2Sim"):
//  - Rig: the .qca.txt through calibration/rig_convert (ReadRigAs, kQualisysQca). cam01 and cam02
//    decode at 1080x1920 while the calibration (and its own calibration images) are 1088x1920;
//    registering the first video frame against the 1088-wide extrinsic photo shows a horizontal
//    shift growing linearly from 0 px at the left edge to 7 px at the right: the videos were
//    scaled to 1080, not cropped. So a camera whose decoded width differs (same height, < 2%)
//    gets fx and cx scaled by width_video / width_calibration (tracking/rig_video_fit.h; pixel
//    centres kept: cx' = (cx + 0.5) s - 0.5); distortion is in normalized coordinates and stays.
//  - Take: the videos/ folder loads as a take as it is (docs/conventions.md: a folder holding
//    only one video per camera; frame index as time at the container's 60 fps).
//  - Background: the most stable run of 8 of every 2nd frame (tracking/stable_background.h), not
//    TrackTake's temporal median, which keeps the performer where they stand still; then every
//    silhouette is cut to the 3-of-4-view hull (tracking/hull_consistency.h).
//  - TRC: Pose2Sim writes Y-up TRCs from its Z-up calibration world by (X, Y, Z)_trc =
//    (y, z, x)_world; the program checks this by projecting the keypoints into the silhouettes
//    under that and the identity mapping and reports both.

#include <Eigen/Core>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "calibration/rig_convert.h"
#include "capture/take.h"
#include "deform/trc.h"
#include "studio/body_generator.h"
#include "tracking/background_model.h"
#include "tracking/hull_consistency.h"
#include "tracking/pose_tracker.h"
#include "tracking/rig_video_fit.h"
#include "tracking/silhouette.h"
#include "tracking/stable_background.h"
#include "tracking/take_tracker.h"
#include "tracking/track_io.h"

namespace fs = std::filesystem;
using namespace mvcap;

namespace {

// Pose2Sim keypoint -> our standard joint (only where they denote the same anatomical point
// closely enough to compare: hip, knee and ankle centres, shoulders, elbows, wrists, neck, head).
const std::vector<std::pair<std::string, std::string>>& KeypointMap() {
  static const std::vector<std::pair<std::string, std::string>> map = {
      {"RHip", "right_hip"},
      {"LHip", "left_hip"},
      {"RKnee", "right_knee"},
      {"LKnee", "left_knee"},
      {"RAnkle", "right_ankle"},
      {"LAnkle", "left_ankle"},
      {"RShoulder", "right_shoulder"},
      {"LShoulder", "left_shoulder"},
      {"RElbow", "right_elbow"},
      {"LElbow", "left_elbow"},
      {"RWrist", "right_wrist"},
      {"LWrist", "left_wrist"},
      {"Neck", "neck"},
      {"Head", "head"},
      {"RBigToe", "right_toe"},
      {"LBigToe", "left_toe"}};
  return map;
}

Eigen::Vector3d WorldFromTrc(const Eigen::Vector3d& p, bool pose2sim_axes) {
  // (X, Y, Z)_trc = (y, z, x)_world  =>  world = (Z, X, Y)_trc.
  return pose2sim_axes ? Eigen::Vector3d(p.z(), p.x(), p.y()) : p;
}

// Own tracking loop (instead of TrackTake) so the masks can be made multi-view consistent
// before the fit: stable-background silhouettes -> HullConsistency -> PoseTracker::Track.
// Fills `joints` (frame -> #J x 3), `iou` [camera][frame], writes OUT/silhouettes/<cam>.avi and a
// few overlay PNGs. Returns false with a message on a decode failure.
bool TrackConsistent(const Take& take, const Rig& rig, const SkinnedMesh& body,
                     const std::vector<cv::Mat>& backgrounds, const TrackerOptions& topts,
                     const SilhouetteOptions& sopts, int max_frames, const fs::path& out,
                     std::map<int, Eigen::MatrixX3d>* joints, std::vector<std::vector<double>>* iou,
                     std::vector<std::string>* cam_names, int* reinit, int* usable,
                     std::string* error) {
  std::vector<Camera> cams;
  std::vector<cv::VideoCapture> caps;
  std::vector<SilhouetteExtractor> extractors;
  std::vector<cv::VideoWriter> writers;
  fs::create_directories(out / "silhouettes");
  for (size_t t = 0; t < take.cameras.size(); ++t) {
    const int r = rig.Find(take.cameras[t].name);
    if (r < 0) continue;
    cams.push_back(rig.cameras[r]);
    cam_names->push_back(take.cameras[t].name);
    caps.emplace_back(take.VideoPath(static_cast<int>(t)));
    if (!caps.back().isOpened()) {
      *error = take.VideoPath(static_cast<int>(t)) + ": cannot open";
      return false;
    }
    extractors.emplace_back(BackgroundFromPlate(backgrounds[t]), sopts);
    writers.emplace_back((out / "silhouettes" / (take.cameras[t].name + ".avi")).string(),
                         cv::VideoWriter::fourcc('F', 'F', 'V', '1'), take.cameras[t].fps,
                         cv::Size(cams.back().image_width, cams.back().image_height), false);
  }
  std::vector<cv::Mat> frames(cams.size()), masks(cams.size());
  auto read = [&]() {
    for (size_t c = 0; c < cams.size(); ++c) {
      if (!caps[c].read(frames[c])) return false;
      extractors[c].Extract(frames[c], &masks[c]);
    }
    return true;
  };
  // The box: a coarse hull of frame 0 over the whole floor (every view agreeing), grown
  // (tracking/hull_consistency.h, HullBoxOptions' defaults: +-1.1 m around the median, floor to
  // 2.3 m).
  if (!read()) {
    *error = "cannot decode frame 0";
    return false;
  }
  HullBox box;
  if (!FindHullBox(cams, masks, HullBoxOptions{}, 0, &box, error)) return false;
  std::printf(
      "hull: frame 0 performer near (%.2f, %.2f) m (%d coarse voxels), top of the 4-view "
      "hull at %.2f m (6 cm voxels)\n",
      box.centre_xy_m.x(), box.centre_xy_m.y(), box.coarse_voxels, box.top_m);
  HullConsistencyOptions hopts;  // 3 cm voxels, masks at 1/4, max(2, N - 1) views
  hopts.keep = VideoSilhouetteOptions();
  hopts.close_px = std::getenv("MVCAP_CLOSE_PX") ? std::atoi(std::getenv("MVCAP_CLOSE_PX")) : 20;
  hopts.hole_fraction =
      std::getenv("MVCAP_HULL_HOLES") ? std::atof(std::getenv("MVCAP_HULL_HOLES")) : 0.1;
  const HullConsistency hull(cams, box.box, hopts);
  PoseTracker tracker(body, cams, topts);
  iou->assign(cams.size(), {});
  std::vector<double> removed_sum(cams.size(), 0.0);
  int n = 0;
  for (int f = 0; max_frames < 0 || f < max_frames; ++f) {
    if (f > 0 && !read()) break;
    const std::vector<double> removed = hull.Apply(&masks);
    for (size_t c = 0; c < cams.size(); ++c) {
      removed_sum[c] += removed[c];
      writers[c].write(masks[c]);
    }
    const TrackFrameSummary s = tracker.Track(masks);
    if (s.termination == TrackTermination::kReinitialized) ++*reinit;
    if (s.IsSolutionUsable()) ++*usable;
    for (size_t c = 0; c < cams.size(); ++c) (*iou)[c].push_back(s.iou[c]);
    (*joints)[f] = tracker.Joints();
    if (f % 33 == 0) {
      // Overlay PNGs for checking by eye: silhouette (cyan) and model (red) outlines.
      const Eigen::MatrixX3d V = tracker.Vertices();
      for (size_t c = 0; c < cams.size(); ++c) {
        cv::Mat model = cv::Mat::zeros(masks[c].size(), CV_8U);
        for (Eigen::Index i = 0; i < body.mesh.F.rows(); ++i) {
          std::vector<cv::Point> tri;
          for (int k = 0; k < 3; ++k) {
            const auto px = cams[c].Project(V.row(body.mesh.F(i, k)).transpose());
            if (px) tri.emplace_back(static_cast<int>(px->x()), static_cast<int>(px->y()));
          }
          if (tri.size() == 3) cv::fillConvexPoly(model, tri, 255);
        }
        cv::Mat img = DrawOutline(frames[c], masks[c], cv::Scalar(255, 255, 0));
        img = DrawOutline(img, model, cv::Scalar(0, 0, 255));
        char name[64];
        std::snprintf(name, sizeof name, "overlay_%s_%03d.png", cam_names->at(c).c_str(), f);
        cv::imwrite((out / name).string(), img);
      }
    }
    ++n;
  }
  for (size_t c = 0; c < cams.size(); ++c)
    std::printf(
        "hull: %s: silhouette area changed by %+.1f%% on average (closing and hole filling "
        "add, the cut to the other views' hull removes)\n",
        cam_names->at(c).c_str(), -100.0 * removed_sum[c] / std::max(1, n));
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path data =
      argc > 1 ? fs::path(argv[1]) : fs::path(MVCAP_SHARED_DATA_DIR) / "video" / "pose2sim_single";
  const fs::path out = argc > 2 ? fs::path(argv[2]) : fs::path("/tmp/mvcap_pose2sim");
  const fs::path qca = data / "calibration" / "Calib.qca.txt";
  const fs::path trc_path = data / "reference_outputs" / "S00_P00_T01_BalancingTrial_0-100.trc";
  if (!fs::exists(qca) || !fs::exists(data / "videos") || !fs::exists(trc_path)) {
    std::printf("skipped: %s is absent (the real Pose2Sim data live in ../shared/data)\n",
                data.string().c_str());
    return 0;
  }
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress lines as they come
  std::string error;
  Rig rig;
  if (!ReadRigAs(qca.string(), RigFormat::kQualisysQca, RigConvertOptions{}, &rig, &error)) {
    std::fprintf(stderr, "error: %s\n", error.c_str());
    return 1;
  }
  Take take;
  ReadTakeOptions ro;
  ro.verify_frames = false;
  if (!ReadTake((data / "videos").string(), ro, &take, &error)) {
    std::fprintf(stderr, "error: %s\n", error.c_str());
    return 1;
  }
  std::printf("take: %zu cameras, %d frames at %.1f fps\n", take.cameras.size(),
              static_cast<int>(take.frame_count), take.cameras.empty() ? 0.0 : take.cameras[0].fps);
  std::vector<std::string> fit_notes;
  if (!FitRigToTake(take, RigVideoFitOptions{}, &rig, &fit_notes, &error)) {
    std::fprintf(stderr, "error: %s\n", error.c_str());
    return 1;
  }
  for (const std::string& n : fit_notes) std::printf("rig: %s\n", n.c_str());
  for (const Camera& c : rig.cameras) {
    const Eigen::Vector3d C = c.CenterInWorld();
    std::printf("rig: %s %dx%d fx %.1f centre (%.2f, %.2f, %.2f) m\n", c.name.c_str(),
                c.image_width, c.image_height, c.fx(), C.x(), C.y(), C.z());
  }

  const double template_height_m = std::getenv("MVCAP_TEMPLATE_HEIGHT")
                                       ? std::atof(std::getenv("MVCAP_TEMPLATE_HEIGHT"))
                                       : BodyParams::Template().height_m;
  BodyParams bp = BodyParams::Template();
  bp.height_m = template_height_m;
  const SkinnedMesh body = GenerateBody(bp);
  fs::create_directories(out / "background");
  const bool stable = !std::getenv("MVCAP_MEDIAN_BACKGROUND");
  for (TakeCamera& tc : take.cameras) {
    if (!stable) break;
    const fs::path png = out / "background" / (tc.name + ".png");
    if (std::getenv("MVCAP_REUSE_BACKGROUND") && fs::exists(png)) {
      tc.background = png.string();
      continue;
    }
    cv::Mat bg;  // every 2nd frame, runs of 8 (StableBackgroundOptions' defaults)
    if (!StableBackgroundFromVideo((data / "videos" / tc.video).string(), StableBackgroundOptions{},
                                   &bg, &error)) {
      std::fprintf(stderr, "error: %s\n", error.c_str());
      return 1;
    }
    cv::imwrite(png.string(), bg);
    tc.background = png.string();  // absolute: Take::BackgroundPath uses it as it is
  }
  std::printf("background: %s\n", stable ? "most stable run of 8 of every 2nd frame (written to "
                                           "OUT/background/, used as plates)"
                                         : "temporal median (TrackTake's own)");
  TakeTrackOptions options;
  options.write_masks = true;
  options.write_overlays = std::getenv("MVCAP_OVERLAYS") != nullptr;
  // These silhouettes never reach the default 0.75 IoU in 2 of 4 views, so the tracker would
  // re-initialize on every frame and lose the motion prior: 0.3 (override: MVCAP_FAILURE_IOU).
  options.tracker.failure_iou = 0.3;
  if (std::getenv("MVCAP_FAILURE_IOU"))
    options.tracker.failure_iou = std::atof(std::getenv("MVCAP_FAILURE_IOU"));
  options.write_meshes = false;
  if (std::getenv("MVCAP_MAX_FRAMES"))
    options.max_frames = std::atoi(std::getenv("MVCAP_MAX_FRAMES"));
  TrackReport report;
  fs::create_directories(out);
  const bool hull_mode =
      !(std::getenv("MVCAP_MODE") && std::string(std::getenv("MVCAP_MODE")) == "take");
  std::printf(
      "tracking with the studio template (%.2f m) into %s (%s) ...\n", template_height_m,
      out.string().c_str(),
      hull_mode ? "own loop: silhouettes cut to the 3-of-4-view hull, PoseTracker" : "TrackTake");
  if (!hull_mode) {
    if (!TrackTake(take, rig, body, options, out.string(), &report, &error)) {
      std::fprintf(stderr, "error: %s\n", error.c_str());
      return 1;
    }
    std::printf("tracked %zu frames at %.2f frames/s\n", report.frames.size(), report.fps);
    for (const auto& [k, v] : report.extra) std::printf("  %s: %g\n", k.c_str(), v);
    for (const auto& [k, v] : report.timings_s) std::printf("  time %s: %.2f s\n", k.c_str(), v);
    for (const std::string& n : report.notes) std::printf("  note: %s\n", n.c_str());
  } else {
    if (!stable) {
      std::fprintf(stderr, "error: the hull mode needs the stable background\n");
      return 1;
    }
    std::vector<cv::Mat> plates;
    for (int t = 0; t < static_cast<int>(take.cameras.size()); ++t)
      plates.push_back(cv::imread(take.BackgroundPath(t), cv::IMREAD_COLOR));
    SilhouetteOptions sopts = VideoSilhouetteOptions();
    if (std::getenv("MVCAP_HOLE_FRACTION"))
      sopts.max_hole_fraction = std::atof(std::getenv("MVCAP_HOLE_FRACTION"));
    std::map<int, Eigen::MatrixX3d> joints;
    int reinit = 0, usable = 0;
    const auto t0 = std::chrono::steady_clock::now();
    if (!TrackConsistent(take, rig, body, plates, options.tracker, sopts, options.max_frames, out,
                         &joints, &report.iou, &report.cameras, &reinit, &usable, &error)) {
      std::fprintf(stderr, "error: %s\n", error.c_str());
      return 1;
    }
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::vector<int> frames;
    std::vector<Eigen::MatrixX3d> jv;
    for (const auto& [f, J] : joints) {
      frames.push_back(f);
      jv.push_back(J);
    }
    report.frames = frames;
    std::vector<std::string> names;
    for (int j = 0; j < kNumStandardJoints; ++j) names.push_back(StandardJointName(j));
    if (!WriteJointsCsv((out / "joints.csv").string(), frames, jv, names, &error)) {
      std::fprintf(stderr, "error: %s\n", error.c_str());
      return 1;
    }
    std::printf(
        "tracked %zu frames (%d with a usable fit) in %.1f s (%.2f frames/s incl. decode, "
        "silhouettes, hull, fit, IoU), %d re-initializations\n",
        frames.size(), usable, secs, frames.size() / secs, reinit);
  }

  // Silhouettes (as TrackTake wrote them) and the TRC.
  std::map<std::string, std::vector<cv::Mat>> masks;
  for (const std::string& cam : report.cameras) {
    std::vector<cv::Mat> m;
    if (ReadMaskVideo((out / "silhouettes" / (cam + ".avi")).string(), &m)) masks[cam] = m;
  }
  TrcData trc;
  std::string warning;
  if (!ReadTrc(trc_path.string(), TrcReadOptions{}, &trc, &warning, &error)) {
    std::fprintf(stderr, "error: %s\n", error.c_str());
    return 1;
  }
  std::printf("\nper camera (frames tracked %zu of %d):\n", report.frames.size(),
              static_cast<int>(take.frame_count));
  std::printf("  %-6s %9s %9s %8s %16s %16s\n", "camera", "mean IoU", "min IoU", "sil. px",
              "TRC in sil. P2S", "TRC in sil. id");
  for (size_t c = 0; c < report.cameras.size(); ++c) {
    const std::string& name = report.cameras[c];
    double lo = 1;
    for (double v : report.iou[c])
      if (std::isfinite(v)) lo = std::min(lo, v);
    double area = 0;
    int inside[2] = {0, 0}, total[2] = {0, 0};
    const auto it = masks.find(name);
    const int r = rig.Find(name);
    if (it != masks.end() && r >= 0) {
      for (const cv::Mat& m : it->second) area += cv::countNonZero(m);
      area /= std::max<size_t>(1, it->second.size());
      for (int f = 0; f < trc.num_frames() && f < static_cast<int>(it->second.size()); ++f)
        for (int k = 0; k < static_cast<int>(trc.marker_names.size()); ++k)
          for (int axes = 0; axes < 2; ++axes) {
            const Eigen::Vector3d p = trc.positions[f].row(k).transpose();
            if (!p.allFinite()) continue;
            const auto px = rig.cameras[r].Project(WorldFromTrc(p, axes == 0));
            ++total[axes];
            if (!px) continue;
            const int u = static_cast<int>(std::lround(px->x())),
                      v = static_cast<int>(std::lround(px->y()));
            const cv::Mat& m = it->second[f];
            if (u >= 0 && v >= 0 && u < m.cols && v < m.rows && m.at<uchar>(v, u)) ++inside[axes];
          }
    }
    std::printf("  %-6s %9.4f %9.4f %8.0f %15.1f%% %15.1f%%\n", name.c_str(),
                report.MeanIoU(static_cast<int>(c)), lo, area,
                100.0 * inside[0] / std::max(1, total[0]),
                100.0 * inside[1] / std::max(1, total[1]));
  }

  // Joints against the TRC (frame f of the take = TRC row f: both start at frame 0 of the trial).
  std::vector<std::string> names;
  for (int j = 0; j < kNumStandardJoints; ++j) names.push_back(StandardJointName(j));
  std::map<int, Eigen::MatrixX3d> joints;
  if (!ReadJointsCsv((out / "joints.csv").string(), names, &joints, &error)) {
    std::fprintf(stderr, "error: %s\n", error.c_str());
    return 1;
  }
  std::printf("\nper joint: distance of our joint to the TRC keypoint, m (%zu frames)\n",
              joints.size());
  std::printf("  %-10s %-15s %7s %7s %7s\n", "keypoint", "joint", "mean", "median", "max");
  std::vector<double> all, same_point;
  for (const auto& [kp, jn] : KeypointMap()) {
    int k = -1;
    for (size_t i = 0; i < trc.marker_names.size(); ++i)
      if (trc.marker_names[i] == kp) k = static_cast<int>(i);
    const int j = FindStandardJoint(jn);
    if (k < 0 || j < 0) continue;
    std::vector<double> d;
    for (const auto& [f, J] : joints) {
      if (f < 0 || f >= trc.num_frames()) continue;
      const Eigen::Vector3d p = trc.positions[f].row(k).transpose();
      if (!p.allFinite()) continue;
      d.push_back((WorldFromTrc(p, true) - J.row(j).transpose()).norm());
    }
    if (d.empty()) continue;
    std::vector<double> s = d;
    std::sort(s.begin(), s.end());
    double mean = 0;
    for (double v : d) mean += v / d.size();
    all.insert(all.end(), d.begin(), d.end());
    if (kp != "Head" && kp != "RBigToe" && kp != "LBigToe")
      same_point.insert(same_point.end(), d.begin(), d.end());
    std::printf("  %-10s %-15s %7.3f %7.3f %7.3f\n", kp.c_str(), jn.c_str(), mean, s[s.size() / 2],
                s.back());
  }
  double mean = 0, mean_same = 0;
  for (double v : all) mean += v / std::max<size_t>(1, all.size());
  for (double v : same_point) mean_same += v / std::max<size_t>(1, same_point.size());
  std::printf("  %-26s %7.3f  (over %zu joint-frames)\n", "all mapped joints", mean, all.size());
  // Pose2Sim's Head is the top of the head (our head joint is its base, ~19 cm lower on the
  // template) and BigToe the toe tip (our toe joint is the ball of the foot): not the same points.
  std::printf("  %-26s %7.3f  (over %zu joint-frames)\n", "without Head and BigToes", mean_same,
              same_point.size());
  return 0;
}
