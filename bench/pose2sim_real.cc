// The real-video measurement of issue 5 (not a pass/fail test): tracks the studio template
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
//    gets fx and cx scaled by width_video / width_calibration (pixel centres kept:
//    cx' = (cx + 0.5) s - 0.5); distortion is in normalized coordinates and stays.
//  - Take: the videos/ folder loads as a take as it is (docs/conventions.md: a folder holding
//    only one video per camera; frame index as time at the container's 60 fps).
//  - Background: the temporal median of the take (no plate), as TrackTake does.
//  - TRC: Pose2Sim writes Y-up TRCs from its Z-up calibration world by (X, Y, Z)_trc =
//    (y, z, x)_world; the program checks this by projecting the keypoints into the silhouettes
//    under that and the identity mapping and reports both.

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "calibration/rig_convert.h"
#include "capture/take.h"
#include "deform/trc.h"
#include "studio/body_generator.h"
#include "tracking/take_tracker.h"
#include "tracking/track_io.h"

namespace fs = std::filesystem;
using namespace mvcap;

namespace {

// Rescales a camera's intrinsics to a decoded video of another width (same height): the video
// is the calibrated image resampled horizontally. Returns a note, "" when nothing changed.
std::string FitCameraToVideo(Camera* cam, int video_width, int video_height) {
  if (cam->image_width == video_width && cam->image_height == video_height) return "";
  if (cam->image_height != video_height ||
      std::abs(video_width - cam->image_width) > 0.02 * cam->image_width)
    return "";  // TrackTake reports the mismatch
  const double s = static_cast<double>(video_width) / cam->image_width;
  char note[256];
  std::snprintf(note, sizeof note,
                "%s: calibration %dx%d, video %dx%d: fx %.2f -> %.2f, cx %.2f -> %.2f (x scale %.5f)",
                cam->name.c_str(), cam->image_width, cam->image_height, video_width, video_height,
                cam->K(0, 0), cam->K(0, 0) * s, cam->K(0, 2), (cam->K(0, 2) + 0.5) * s - 0.5, s);
  cam->K(0, 0) *= s;
  cam->K(0, 2) = (cam->K(0, 2) + 0.5) * s - 0.5;
  cam->image_width = video_width;
  return note;
}

// Pose2Sim keypoint -> our standard joint (only where they denote the same anatomical point
// closely enough to compare: hip, knee and ankle centres, shoulders, elbows, wrists, neck, head).
const std::vector<std::pair<std::string, std::string>>& KeypointMap() {
  static const std::vector<std::pair<std::string, std::string>> map = {
      {"RHip", "right_hip"},        {"LHip", "left_hip"},          {"RKnee", "right_knee"},
      {"LKnee", "left_knee"},       {"RAnkle", "right_ankle"},     {"LAnkle", "left_ankle"},
      {"RShoulder", "right_shoulder"}, {"LShoulder", "left_shoulder"}, {"RElbow", "right_elbow"},
      {"LElbow", "left_elbow"},     {"RWrist", "right_wrist"},     {"LWrist", "left_wrist"},
      {"Neck", "neck"},             {"Head", "head"},              {"RBigToe", "right_toe"},
      {"LBigToe", "left_toe"}};
  return map;
}

Eigen::Vector3d WorldFromTrc(const Eigen::Vector3d& p, bool pose2sim_axes) {
  // (X, Y, Z)_trc = (y, z, x)_world  =>  world = (Z, X, Y)_trc.
  return pose2sim_axes ? Eigen::Vector3d(p.z(), p.x(), p.y()) : p;
}

bool ReadMaskVideo(const std::string& path, std::vector<cv::Mat>* frames) {
  cv::VideoCapture cap(path);
  if (!cap.isOpened()) return false;
  cv::Mat f;
  while (cap.read(f)) {
    cv::Mat g;
    if (f.channels() == 3) cv::cvtColor(f, g, cv::COLOR_BGR2GRAY); else g = f.clone();
    frames->push_back(g > 127);
  }
  return !frames->empty();
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path data = argc > 1 ? fs::path(argv[1])
                                 : fs::path(MVCAP_SHARED_DATA_DIR) / "video" / "pose2sim_single";
  const fs::path out = argc > 2 ? fs::path(argv[2]) : fs::path("/tmp/mvcap_pose2sim");
  const fs::path qca = data / "calibration" / "Calib.qca.txt";
  const fs::path trc_path = data / "reference_outputs" / "S00_P00_T01_BalancingTrial_0-100.trc";
  if (!fs::exists(qca) || !fs::exists(data / "videos") || !fs::exists(trc_path)) {
    std::printf("skipped: %s is absent (the real Pose2Sim data live in ../shared/data)\n",
                data.string().c_str());
    return 0;
  }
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
  std::printf("take: %zu cameras, %d frames at %.1f fps\n", take.cameras.size(), static_cast<int>(take.frame_count),
              take.cameras.empty() ? 0.0 : take.cameras[0].fps);
  for (const TakeCamera& tc : take.cameras) {
    const int r = rig.Find(tc.name);
    if (r < 0) continue;
    const std::string note = FitCameraToVideo(&rig.cameras[r], tc.width, tc.height);
    if (!note.empty()) std::printf("rig: %s\n", note.c_str());
  }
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
  TakeTrackOptions options;
  options.write_masks = true;
  options.write_overlays = true;
  options.write_meshes = false;
  if (std::getenv("MVCAP_MAX_FRAMES")) options.max_frames = std::atoi(std::getenv("MVCAP_MAX_FRAMES"));
  TrackReport report;
  fs::create_directories(out);
  std::printf("tracking with the studio template (%.2f m) into %s ...\n", template_height_m,
              out.string().c_str());
  if (!TrackTake(take, rig, body, options, out.string(), &report, &error)) {
    std::fprintf(stderr, "error: %s\n", error.c_str());
    return 1;
  }
  std::printf("tracked %zu frames at %.2f frames/s\n", report.frames.size(), report.fps);
  for (const auto& [k, v] : report.extra) std::printf("  %s: %g\n", k.c_str(), v);
  for (const auto& [k, v] : report.timings_s) std::printf("  time %s: %.2f s\n", k.c_str(), v);
  for (const std::string& n : report.notes) std::printf("  note: %s\n", n.c_str());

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
  std::printf("\nper camera (frames tracked %zu of %d):\n", report.frames.size(), static_cast<int>(take.frame_count));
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
            const int u = static_cast<int>(std::lround(px->x())), v = static_cast<int>(std::lround(px->y()));
            const cv::Mat& m = it->second[f];
            if (u >= 0 && v >= 0 && u < m.cols && v < m.rows && m.at<uchar>(v, u)) ++inside[axes];
          }
    }
    std::printf("  %-6s %9.4f %9.4f %8.0f %15.1f%% %15.1f%%\n", name.c_str(), report.MeanIoU(static_cast<int>(c)), lo,
                area, 100.0 * inside[0] / std::max(1, total[0]), 100.0 * inside[1] / std::max(1, total[1]));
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
  std::vector<double> all;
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
    std::printf("  %-10s %-15s %7.3f %7.3f %7.3f\n", kp.c_str(), jn.c_str(), mean, s[s.size() / 2],
                s.back());
  }
  double mean = 0;
  for (double v : all) mean += v / std::max<size_t>(1, all.size());
  std::printf("  %-26s %7.3f  (over %zu joint-frames)\n", "all mapped joints", mean, all.size());
  return 0;
}
