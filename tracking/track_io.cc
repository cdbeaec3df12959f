#include "tracking/track_io.h"

#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"

namespace mvcap {
namespace {

bool WriteText(const std::string& path, const std::string& text, std::string* error) {
  std::string ignored;
  return WriteFileAtomic(path, text, error ? error : &ignored);
}

// world (z up) -> BVH (y up): (x, y, z) -> (x, z, -y).
Eigen::Matrix3d BvhFromWorld() {
  Eigen::Matrix3d C;
  C << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return C;
}

void WriteJoint(std::ostream& os, const Skeleton& s, const std::vector<std::vector<int>>& children,
                const Eigen::MatrixX3d& rest, int j, int depth, std::vector<int>* order) {
  const std::string ind(depth * 2, ' ');
  const Eigen::Matrix3d C = BvhFromWorld();
  order->push_back(j);
  if (s.parents[j] < 0) {
    os << "ROOT Hips\n";
  } else {
    os << ind << "JOINT " << s.names[j] << "\n";
  }
  os << ind << "{\n";
  const Eigen::Vector3d off =
      s.parents[j] < 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(C * s.rest_offsets[j]);
  os << ind << "  OFFSET " << off.x() << " " << off.y() << " " << off.z() << "\n";
  if (s.parents[j] < 0) {
    os << ind << "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
  } else {
    os << ind << "  CHANNELS 3 Zrotation Xrotation Yrotation\n";
  }
  if (children[j].empty()) {
    // End Site: continue the bone by a tenth of a metre (straight up for the root's chain).
    Eigen::Vector3d dir =
        s.parents[j] < 0 ? Eigen::Vector3d(0, 0, 1) : Eigen::Vector3d(s.rest_offsets[j]);
    if (dir.norm() < 1e-9) dir = Eigen::Vector3d(0, 0, 1);
    const Eigen::Vector3d end = C * (0.1 * dir.normalized());
    os << ind << "  End Site\n"
       << ind << "  {\n"
       << ind << "    OFFSET " << end.x() << " " << end.y() << " " << end.z() << "\n"
       << ind << "  }\n";
  }
  for (int c : children[j]) WriteJoint(os, s, children, rest, c, depth + 1, order);
  os << ind << "}\n";
}

}  // namespace

bool WriteJointsCsv(const std::string& path, const std::vector<int>& frames,
                    const std::vector<Eigen::MatrixX3d>& joints,
                    const std::vector<std::string>& names, std::string* error) {
  if (frames.size() != joints.size())
    throw std::invalid_argument("WriteJointsCsv: frames and joints differ in size");
  std::ostringstream os;
  os << "frame,joint,x,y,z\n" << std::setprecision(9);
  for (size_t i = 0; i < frames.size(); ++i) {
    if (joints[i].rows() != static_cast<Eigen::Index>(names.size()))
      throw std::invalid_argument("WriteJointsCsv: joint count differs from names");
    for (size_t j = 0; j < names.size(); ++j)
      os << frames[i] << "," << names[j] << "," << joints[i](j, 0) << "," << joints[i](j, 1) << ","
         << joints[i](j, 2) << "\n";
  }
  return WriteText(path, os.str(), error);
}

bool ReadJointsCsv(const std::string& path, const std::vector<std::string>& names,
                   std::map<int, Eigen::MatrixX3d>* joints, std::string* error) {
  std::ifstream f(path);
  if (!f) {
    if (error) *error = path + ": cannot open";
    return false;
  }
  std::string line;
  std::getline(f, line);
  if (line.rfind("frame,joint,x,y,z", 0) != 0) {
    if (error) *error = path + ": header is not frame,joint,x,y,z";
    return false;
  }
  std::map<std::string, int> index;
  for (size_t j = 0; j < names.size(); ++j) index[names[j]] = static_cast<int>(j);
  std::map<int, Eigen::MatrixX3d> out;
  std::map<int, std::vector<bool>> seen;
  int row = 1;
  while (std::getline(f, line)) {
    ++row;
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string fs, name, xs, ys, zs;
    if (!std::getline(ss, fs, ',') || !std::getline(ss, name, ',') || !std::getline(ss, xs, ',') ||
        !std::getline(ss, ys, ',') || !std::getline(ss, zs)) {
      if (error) *error = path + ": row " + std::to_string(row) + " does not have 5 fields";
      return false;
    }
    auto it = index.find(name);
    if (it == index.end()) continue;
    try {
      const int frame = std::stoi(fs);
      auto& m = out[frame];
      if (m.rows() == 0) {
        m = Eigen::MatrixX3d::Constant(names.size(), 3, std::nan(""));
        seen[frame].assign(names.size(), false);
      }
      m.row(it->second) << std::stod(xs), std::stod(ys), std::stod(zs);
      seen[frame][it->second] = true;
    } catch (const std::exception&) {
      if (error) *error = path + ": row " + std::to_string(row) + " has a malformed number";
      return false;
    }
  }
  for (const auto& [frame, s] : seen)
    for (size_t j = 0; j < s.size(); ++j)
      if (!s[j]) {
        if (error) *error = path + ": frame " + std::to_string(frame) + " lacks joint " + names[j];
        return false;
      }
  *joints = std::move(out);
  return true;
}

bool WriteBvh(const std::string& path, const Skeleton& skeleton, const std::vector<Pose>& poses,
              double frame_time_s, std::string* error) {
  skeleton.Check();
  if (skeleton.num_joints() == 0 || skeleton.parents[0] >= 0)
    throw std::invalid_argument("WriteBvh: the skeleton's first joint must be the root");
  if (!(frame_time_s > 0)) throw std::invalid_argument("WriteBvh: frame_time_s must be > 0");
  const int nj = skeleton.num_joints();
  std::vector<std::vector<int>> children(nj);
  for (int j = 1; j < nj; ++j) children[skeleton.parents[j]].push_back(j);
  std::ostringstream os;
  os << std::setprecision(8);
  os << "HIERARCHY\n";
  std::vector<int> order;
  WriteJoint(os, skeleton, children, skeleton.RestPositions(), 0, 0, &order);
  os << "MOTION\nFrames: " << poses.size() << "\nFrame Time: " << frame_time_s << "\n";
  const Eigen::Matrix3d C = BvhFromWorld();
  for (const Pose& pose : poses) {
    if (static_cast<int>(pose.local_rotations.size()) != nj)
      throw std::invalid_argument("WriteBvh: a pose has the wrong number of joints");
    bool first = true;
    for (int j : order) {
      if (skeleton.parents[j] < 0) {
        const Eigen::Vector3d p = C * (skeleton.rest_offsets[j] + pose.root_translation);
        os << p.x() << " " << p.y() << " " << p.z();
        first = false;
      }
      const Eigen::Matrix3d R =
          C * pose.local_rotations[j].normalized().toRotationMatrix() * C.transpose();
      const Eigen::Vector3d e = R.eulerAngles(2, 0, 1) * (180.0 / M_PI);  // R = Rz Rx Ry
      os << (first ? "" : " ") << e[0] << " " << e[1] << " " << e[2];
      first = false;
    }
    os << "\n";
  }
  return WriteText(path, os.str(), error);
}

double TrackReport::MeanIoU(int camera) const {
  double sum = 0;
  int n = 0;
  for (double v : iou.at(camera))
    if (std::isfinite(v)) sum += v, ++n;
  return n ? sum / n : std::nan("");
}

bool WriteTrackReport(const std::string& path, const TrackReport& r, std::string* error) {
  nlohmann::json j;
  j["format"] = "mvcap-track-report";
  j["version"] = 1;
  j["frames"] = r.frames.size();
  j["frame_indices"] = r.frames;
  j["cameras"] = r.cameras;
  nlohmann::json iou = nlohmann::json::object(), mean = nlohmann::json::object();
  for (size_t c = 0; c < r.cameras.size(); ++c) {
    nlohmann::json list = nlohmann::json::array();
    for (double v : r.iou.at(c))
      list.push_back(std::isfinite(v) ? nlohmann::json(v) : nlohmann::json());
    iou[r.cameras[c]] = list;
    const double m = r.MeanIoU(static_cast<int>(c));
    mean[r.cameras[c]] = std::isfinite(m) ? nlohmann::json(m) : nlohmann::json();
  }
  j["iou"] = iou;
  j["mean_iou"] = mean;
  if (!r.confidence.empty()) {
    nlohmann::json conf = nlohmann::json::array();
    for (double v : r.confidence)
      conf.push_back(std::isfinite(v) ? nlohmann::json(v) : nlohmann::json());
    j["confidence"] = conf;
  }
  if (!r.states.empty()) j["state"] = r.states;
  j["fps"] = r.fps;
  j["timeline"] = {{"fps", r.timeline_fps},
                   {"first_frame", r.frames.empty() ? 0 : r.frames.front()},
                   {"frames", r.frames.size()}};
  j["timings_s"] = r.timings_s;
  j["notes"] = r.notes;
  for (const auto& [k, v] : r.extra) j[k] = v;
  return WriteText(path, j.dump(2) + "\n", error);
}

bool ReadMaskVideo(const std::string& path, std::vector<cv::Mat>* frames) {
  cv::VideoCapture cap(path);
  if (!cap.isOpened()) return false;
  cv::Mat f;
  while (cap.read(f)) {
    cv::Mat g;
    if (f.channels() == 3)
      cv::cvtColor(f, g, cv::COLOR_BGR2GRAY);
    else
      g = f.clone();
    frames->push_back(g > 127);
  }
  return !frames->empty();
}

cv::Mat DrawOutline(const cv::Mat& image, const cv::Mat& model_mask, const cv::Scalar& colour) {
  cv::Mat out = image.clone();
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(model_mask, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  cv::drawContours(out, contours, -1, colour, 1);
  return out;
}

}  // namespace mvcap
