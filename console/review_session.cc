#include "console/review_session.h"

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "calibration/camera.h"
#include "deform/animation_io.h"
#include "deform/mesh_io.h"
#include "deform/skeleton.h"

namespace mvcap {
namespace fs = std::filesystem;

namespace {

bool ReadJsonFile(const fs::path& path, nlohmann::json* j, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    if (error) *error = path.string() + ": cannot read";
    return false;
  }
  try {
    *j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    if (error) *error = path.string() + ": not JSON (" + e.what() + ")";
    return false;
  }
  return true;
}

/// joints.csv (frame,joint,x,y,z) as one 19 x 3 matrix per listed frame (NaN where missing).
bool ReadJointsCsv(const fs::path& path, const std::vector<int>& frames,
                   std::vector<Eigen::MatrixX3d>* joints, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    if (error) *error = path.string() + ": cannot read";
    return false;
  }
  std::map<int, int> position;
  for (size_t i = 0; i < frames.size(); ++i) position[frames[i]] = static_cast<int>(i);
  joints->assign(frames.size(), Eigen::MatrixX3d::Constant(kNumStandardJoints, 3, std::nan("")));
  std::string line;
  std::getline(in, line);
  for (int row = 2; std::getline(in, line); ++row) {
    std::stringstream fields(line);
    std::string frame, name, x, y, z;
    if (!std::getline(fields, frame, ',') || !std::getline(fields, name, ',') ||
        !std::getline(fields, x, ',') || !std::getline(fields, y, ',') ||
        !std::getline(fields, z, ',')) {
      if (error)
        *error = path.string() + ": line " + std::to_string(row) + ": expected frame,joint,x,y,z";
      return false;
    }
    const int j = FindStandardJoint(name);
    auto it = position.find(std::atoi(frame.c_str()));
    if (j < 0 || it == position.end()) continue;
    (*joints)[it->second].row(j) =
        Eigen::RowVector3d(std::atof(x.c_str()), std::atof(y.c_str()), std::atof(z.c_str()));
  }
  return true;
}

fs::path MeshPath(const fs::path& track_dir, int frame) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.ply", frame);
  return track_dir / "template_mesh" / name;
}

void DrawSkeleton(const Camera& camera, const Eigen::MatrixX3d& joints, double scale,
                  cv::Mat* image) {
  std::vector<std::optional<cv::Point>> px(joints.rows());
  for (int j = 0; j < joints.rows(); ++j) {
    if (!joints.row(j).allFinite()) continue;
    const auto p = camera.Project(joints.row(j).transpose());
    if (p)
      px[j] = cv::Point(static_cast<int>(std::lround((*p)(0) * scale)),
                        static_cast<int>(std::lround((*p)(1) * scale)));
  }
  for (int j = 0; j < joints.rows(); ++j) {
    const int parent = StandardJointParent(j);
    if (parent >= 0 && px[j] && px[parent])
      cv::line(*image, *px[j], *px[parent], cv::Scalar(0, 255, 255), 2, cv::LINE_AA);
  }
  for (const auto& p : px)
    if (p) cv::circle(*image, *p, 3, cv::Scalar(0, 0, 255), cv::FILLED, cv::LINE_AA);
}

}  // namespace

ReviewSession::~ReviewSession() = default;

std::unique_ptr<ReviewSession> ReviewSession::Open(const std::string& results_dir,
                                                   const std::string& rig_path,
                                                   std::string* error) {
  std::unique_ptr<ReviewSession> s(new ReviewSession());
  const fs::path results(results_dir);
  const fs::path track =
      fs::exists(results / "tracking" / "report.json") ? results / "tracking" : results;
  s->track_dir_ = track.string();
  nlohmann::json report;
  if (!ReadJsonFile(track / "report.json", &report, error)) return nullptr;
  try {
    s->frames_ = report.at("frame_indices").get<std::vector<int>>();
    s->cameras_ = report.at("cameras").get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception&) {
    if (error)
      *error = (track / "report.json").string() + ": not a track report (frame_indices, cameras)";
    return nullptr;
  }
  if (!ReadJointsCsv(track / "joints.csv", s->frames_, &s->joints_, error)) return nullptr;
  const fs::path rig =
      !rig_path.empty() ? fs::path(rig_path) : results / "calibration" / "rig.yaml";
  if (!rig_path.empty() || fs::exists(rig)) {
    if (!ReadRig(rig.string(), &s->rig_, error)) return nullptr;
    s->has_rig_ = true;
  }
  for (const std::string& name : s->cameras_) {
    auto capture = std::make_unique<cv::VideoCapture>();
    const fs::path video = track / "overlay" / (name + ".avi");
    if (fs::exists(video)) capture->open(video.string(), cv::CAP_FFMPEG);
    s->overlays_.push_back(std::move(capture));
    s->overlay_next_.push_back(0);
  }
  const fs::path glb = results / "animation" / "animation.glb";
  if (fs::exists(glb)) {
    Eigen::MatrixX3d rest;
    if (!ReadGlbMorphFrames(glb.string(), &rest, &s->scan_F_, &s->scan_frames_, error))
      return nullptr;
  }
  nlohmann::json joints = nlohmann::json::array();
  for (const Eigen::MatrixX3d& J : s->joints_) {
    nlohmann::json frame = nlohmann::json::array();
    for (int j = 0; j < J.rows(); ++j)
      frame.push_back(J.row(j).allFinite() ? nlohmann::json{J(j, 0), J(j, 1), J(j, 2)}
                                           : nlohmann::json());
    joints.push_back(frame);
  }
  nlohmann::json reinit = nlohmann::json::array();
  const nlohmann::json states = report.value("state", nlohmann::json::array());
  for (size_t i = 0; i < states.size() && i < s->frames_.size(); ++i)
    if (states[i] == "reinitialized" || states[i] == "recovered") reinit.push_back(s->frames_[i]);
  std::vector<std::string> names, parents_unused;
  std::vector<int> parents;
  for (int j = 0; j < kNumStandardJoints; ++j) {
    names.push_back(StandardJointName(j));
    parents.push_back(StandardJointParent(j));
  }
  s->info_ = {
      {"cameras", s->cameras_},
      {"frames", s->frames_},
      {"fps", report.value("timeline", nlohmann::json::object()).value("fps", 25.0)},
      {"iou", report.value("iou", nlohmann::json::object())},
      {"state", states},
      {"reinitialized", reinit},
      {"joints", joints},
      {"joint_names", names},
      {"joint_parents", parents},
      {"has_template_mesh", fs::exists(MeshPath(track, s->frames_.empty() ? 0 : s->frames_[0]))},
      {"has_scan", !s->scan_frames_.empty()},
      {"rig", s->has_rig_}};
  return s;
}

bool ReviewSession::FrameJpeg(int camera, int index, int width, std::vector<unsigned char>* jpeg) {
  if (camera < 0 || camera >= static_cast<int>(cameras_.size()) || index < 0 ||
      index >= static_cast<int>(frames_.size()))
    return false;
  cv::Mat image;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    cv::VideoCapture& video = *overlays_[camera];
    if (!video.isOpened()) return false;
    if (overlay_next_[camera] != index) video.set(cv::CAP_PROP_POS_FRAMES, index);
    if (!video.read(image) || image.empty()) return false;
    overlay_next_[camera] = index + 1;
  }
  double scale = 1;
  if (width > 0 && width < image.cols) {
    scale = static_cast<double>(width) / image.cols;
    cv::resize(image, image, cv::Size(width, std::max(1, static_cast<int>(image.rows * scale))), 0,
               0, cv::INTER_AREA);
  }
  if (has_rig_) {
    const int c = rig_.Find(cameras_[camera]);
    if (c >= 0) DrawSkeleton(rig_.cameras[c], joints_[index], scale, &image);
  }
  return cv::imencode(".jpg", image, *jpeg, {cv::IMWRITE_JPEG_QUALITY, 80});
}

bool ReviewSession::Mesh(bool scan, int index, Eigen::MatrixX3d* V, Eigen::MatrixX3i* F) {
  if (index < 0 || index >= static_cast<int>(frames_.size())) return false;
  if (scan) {
    if (index >= static_cast<int>(scan_frames_.size())) return false;
    *V = scan_frames_[index];
    *F = scan_F_;
    return true;
  }
  TriMesh mesh;
  std::string error;
  if (!ReadMesh(MeshPath(track_dir_, frames_[index]).string(), &mesh, &error)) return false;
  *V = mesh.V;
  *F = mesh.F;
  return true;
}

}  // namespace mvcap
