#include "calibration/rig.h"

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <stdexcept>

#include "core/atomic_file.h"
#include "core/yaml_file.h"

namespace mvcap {
namespace {

// The largest matrix a rig file holds (K, R: 9; dist: 14 coefficients at most).
constexpr int kMaxMatElements = 64;

}  // namespace

bool MatFits(const cv::FileNode& node, int max_elements) {
  if (!node.isMap()) return false;
  const cv::FileNode rows = node["rows"], cols = node["cols"];
  if (!rows.isInt() || !cols.isInt()) return false;
  const int r = static_cast<int>(rows), c = static_cast<int>(cols);
  return r >= 0 && c >= 0 && static_cast<int64_t>(r) * c <= max_elements;
}

namespace {

bool ReadMat(const cv::FileNode& node, const char* key, int rows, int cols, cv::Mat* out,
             std::string* what) {
  const cv::FileNode n = node[key];
  if (n.empty()) {
    *what = std::string("missing key '") + key + "'";
    return false;
  }
  if (!MatFits(n, kMaxMatElements)) {
    *what = std::string("'") + key + "' is not an opencv-matrix of at most " +
            std::to_string(kMaxMatElements) + " elements";
    return false;
  }
  cv::Mat m;
  try {
    n >> m;
  } catch (const cv::Exception&) {
    *what = std::string("'") + key + "' is not an opencv-matrix";
    return false;
  }
  if (m.empty() || (rows > 0 && m.rows != rows) || (cols > 0 && m.cols != cols)) {
    *what = std::string("'") + key + "' has the wrong size (" + std::to_string(m.rows) + "x" +
            std::to_string(m.cols) + ")";
    return false;
  }
  m.convertTo(*out, CV_64F);
  return true;
}

bool AllFinite(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

bool CheckRigValues(const Rig& rig, std::string* what) {
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const Camera& cam = rig.cameras[i];
    const std::string label = "camera '" + cam.name + "': ";
    if (cam.name.empty()) {
      *what = "camera #" + std::to_string(i) + ": empty name";
      return false;
    }
    for (size_t k = 0; k < i; ++k)
      if (rig.cameras[k].name == cam.name) {
        *what = label + "listed twice (camera names must be unique)";
        return false;
      }
    if (cam.image_width <= 0 || cam.image_height <= 0 || cam.image_width > kMaxRigImageSide ||
        cam.image_height > kMaxRigImageSide) {
      *what = label + "image size " + std::to_string(cam.image_width) + "x" +
              std::to_string(cam.image_height) + " is not in 1.." +
              std::to_string(kMaxRigImageSide);
      return false;
    }
    if (!cam.K.allFinite()) {
      *what = label + "'K' holds a non-finite number";
      return false;
    }
    if (!AllFinite(cam.dist)) {
      *what = label + "'dist' holds a non-finite number";
      return false;
    }
    if (!cam.cam_from_world.translation.allFinite()) {
      *what = label + "'t' holds a non-finite number";
      return false;
    }
    const Eigen::Matrix3d R = cam.cam_from_world.rotation.toRotationMatrix();
    if (!R.allFinite() || !((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() <= 1e-4) ||
        !(R.determinant() > 0)) {
      *what = label + "'R' is not a rotation matrix";
      return false;
    }
  }
  return true;
}

int Rig::Find(const std::string& name) const {
  for (size_t i = 0; i < cameras.size(); ++i)
    if (cameras[i].name == name) return static_cast<int>(i);
  return -1;
}

namespace {

bool ReadRigFile(const std::string& path, Rig* rig, std::string* error) {
  rig->cameras.clear();
  if (!std::filesystem::exists(path)) {
    *error = path + ": rig file does not exist";
    return false;
  }
  cv::FileStorage fs;
  if (!OpenYamlFile(path, &fs, error)) return false;
  const cv::FileNode cams = fs["cameras"];
  if (cams.empty() || !cams.isSeq()) {
    *error = path + ": missing 'cameras' sequence";
    return false;
  }
  int index = 0;
  for (const cv::FileNode& node : cams) {
    Camera cam;
    std::string what;
    cam.name = node["name"].empty() ? std::string() : static_cast<std::string>(node["name"]);
    const std::string label =
        cam.name.empty() ? ("camera #" + std::to_string(index)) : ("camera '" + cam.name + "'");
    if (cam.name.empty()) {
      *error = path + ": " + label + ": missing key 'name'";
      return false;
    }
    if (node["image_width"].empty() || node["image_height"].empty()) {
      *error = path + ": " + label + ": missing key 'image_width' or 'image_height'";
      return false;
    }
    if (!node["image_width"].isInt() || !node["image_height"].isInt()) {
      *error = path + ": " + label + ": 'image_width' and 'image_height' must be integers";
      return false;
    }
    cam.image_width = static_cast<int>(node["image_width"]);
    cam.image_height = static_cast<int>(node["image_height"]);
    cv::Mat K, dist, R, t;
    if (!ReadMat(node, "K", 3, 3, &K, &what) || !ReadMat(node, "dist", 0, 0, &dist, &what) ||
        !ReadMat(node, "R", 3, 3, &R, &what) || !ReadMat(node, "t", 0, 0, &t, &what)) {
      *error = path + ": " + label + ": " + what;
      return false;
    }
    if (t.total() != 3) {
      *error = path + ": " + label + ": 't' must have 3 elements";
      return false;
    }
    if (dist.rows != 1 && dist.cols != 1) {
      *error = path + ": " + label + ": 'dist' must be 1xN";
      return false;
    }
    cv::cv2eigen(K, cam.K);
    cam.dist.assign(dist.begin<double>(), dist.end<double>());
    Eigen::Matrix3d R_e;
    cv::cv2eigen(R, R_e);
    if (!R_e.allFinite() ||
        !((R_e * R_e.transpose() - Eigen::Matrix3d::Identity()).norm() <= 1e-6) ||
        !(R_e.determinant() > 0)) {
      *error = path + ": " + label + ": 'R' is not a rotation matrix";
      return false;
    }
    cam.cam_from_world =
        Rigid3d(R_e, Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2)));
    try {
      cam.Check();
    } catch (const std::invalid_argument& e) {
      *error = path + ": " + e.what();
      return false;
    }
    rig->cameras.push_back(std::move(cam));
    ++index;
  }
  if (rig->cameras.empty()) {
    *error = path + ": 'cameras' is empty";
    return false;
  }
  std::string what;
  if (!CheckRigValues(*rig, &what)) {
    *error = path + ": " + what;
    rig->cameras.clear();
    return false;
  }
  return true;
}

}  // namespace

bool ReadRig(const std::string& path, Rig* rig, std::string* error) {
  if (ReadYamlCatching(
          path, "rig", [&] { return ReadRigFile(path, rig, error); }, error))
    return true;
  rig->cameras.clear();  // whatever the reader had read before it failed
  return false;
}

bool WriteRig(const std::string& path, const Rig& rig, std::string* error) {
  for (const Camera& cam : rig.cameras) cam.Check();
  const auto write = [&](cv::FileStorage& fs) {
    fs << "cameras"
       << "[";
    for (const Camera& cam : rig.cameras) {
      cv::Mat K, R, t;
      cv::eigen2cv(cam.K, K);
      cv::eigen2cv(Eigen::Matrix3d(cam.cam_from_world.rotation.toRotationMatrix()), R);
      cv::eigen2cv(cam.cam_from_world.translation, t);
      cv::Mat dist(1, static_cast<int>(cam.dist.size()), CV_64F);
      for (size_t i = 0; i < cam.dist.size(); ++i)
        dist.at<double>(0, static_cast<int>(i)) = cam.dist[i];
      fs << "{"
         << "name" << cam.name << "image_width" << cam.image_width << "image_height"
         << cam.image_height << "K" << K << "dist" << dist << "R" << R << "t" << t << "}";
    }
    fs << "]";
  };
  return WriteYamlFile(path, "rig", write, error);
}

}  // namespace mvcap
