#include "calibration/rig_convert.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <pugixml.hpp>
#include <sstream>
#include <stdexcept>
#include <toml.hpp>

#include "core/atomic_file.h"
#include "core/yaml_file.h"

namespace mvcap {
namespace fs = std::filesystem;
namespace {

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A rotation vector's matrix; NaN everywhere when the vector is not finite (ToRotation refuses it).
Eigen::Matrix3d Rodrigues(const Eigen::Vector3d& r) {
  if (!r.allFinite()) return Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const double a = r.norm();
  if (a < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, r / a).toRotationMatrix();
}

Eigen::Vector3d RodriguesVector(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

// Checks and orthonormalizes a read rotation matrix (files store ~15 digits).
bool ToRotation(const Eigen::Matrix3d& R, Eigen::Matrix3d* out) {
  if (!R.allFinite() || !((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() <= 1e-4) ||
      !(R.determinant() > 0))
    return false;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  *out = svd.matrixU() * svd.matrixV().transpose();
  return true;
}

// An image side read as a number: rounded, or 0 (refused later) when it is not finite or not in
// 1..kMaxRigImageSide, so no out-of-range value reaches the int conversion.
int ImageSide(double v) {
  if (!(v >= 1 && v <= kMaxRigImageSide)) return 0;
  return static_cast<int>(std::lround(v));
}

bool FinishCamera(const std::string& path, Camera* cam, std::string* error) {
  try {
    cam->Check();
  } catch (const std::invalid_argument& e) {
    *error = path + ": " + e.what();
    return false;
  }
  return true;
}

// ---------------- EasyMocap ----------------

bool ReadMatNode(const cv::FileStorage& f, const std::string& key, cv::Mat* m) {
  const cv::FileNode n = f[key];
  if (n.empty() || !MatFits(n, 64)) return false;  // K, R, T, dist: a few numbers
  try {
    n >> *m;
  } catch (const cv::Exception&) {
    return false;
  }
  if (m->empty()) return false;
  m->convertTo(*m, CV_64F);
  return true;
}

bool ReadEasyMocapFiles(const std::string& path, const RigConvertOptions& options, Rig* rig,
                        std::string* error) {
  const fs::path dir = fs::is_directory(path) ? fs::path(path) : fs::path(path).parent_path();
  const std::string intri = (dir / "intri.yml").string(), extri = (dir / "extri.yml").string();
  cv::FileStorage fi, fe;
  if (!OpenYamlFile(intri, &fi, error) || !OpenYamlFile(extri, &fe, error)) return false;
  std::vector<std::string> names;
  const cv::FileNode nn = fi["names"];
  if (nn.empty() || !nn.isSeq()) {
    *error = intri + ": missing 'names' list";
    return false;
  }
  for (const cv::FileNode& n : nn) names.push_back(static_cast<std::string>(n));
  rig->cameras.clear();
  for (const std::string& name : names) {
    Camera cam;
    cam.name = name;
    cv::Mat K, dist, R, Rot, T;
    if (!ReadMatNode(fi, "K_" + name, &K) || K.rows != 3 || K.cols != 3) {
      *error = intri + ": camera " + name + ": missing or malformed K_" + name;
      return false;
    }
    if (!ReadMatNode(fi, "dist_" + name, &dist)) dist = cv::Mat::zeros(1, 5, CV_64F);
    cv::cv2eigen(K, cam.K);
    cam.K(0, 1) = 0;  // skew is not modelled
    cam.dist.assign(dist.begin<double>(), dist.end<double>());
    if (cam.dist.size() > 8) cam.dist.resize(8);
    while (!cam.dist.empty() && cam.dist.size() != 4 && cam.dist.size() != 5 &&
           cam.dist.size() != 8)
      cam.dist.push_back(0.0);
    Eigen::Matrix3d Re;
    if (ReadMatNode(fe, "Rot_" + name, &Rot) && Rot.rows == 3 && Rot.cols == 3) {
      cv::cv2eigen(Rot, Re);
    } else if (ReadMatNode(fe, "R_" + name, &R) && R.total() == 3) {
      Re = Rodrigues(Eigen::Vector3d(R.at<double>(0), R.at<double>(1), R.at<double>(2)));
    } else {
      *error = extri + ": camera " + name + ": missing Rot_" + name + " and R_" + name;
      return false;
    }
    if (!ReadMatNode(fe, "T_" + name, &T) || T.total() != 3) {
      *error = extri + ": camera " + name + ": missing or malformed T_" + name;
      return false;
    }
    if (!ToRotation(Re, &Re)) {
      *error = extri + ": camera " + name + ": rotation is not a rotation matrix";
      return false;
    }
    cam.cam_from_world =
        Rigid3d(Re, Eigen::Vector3d(T.at<double>(0), T.at<double>(1), T.at<double>(2)));
    const cv::FileNode h = fi["H_" + name], w = fi["W_" + name];
    if (!h.empty() && !w.empty()) {
      cam.image_width = w.isInt() ? static_cast<int>(w) : ImageSide(static_cast<double>(w));
      cam.image_height = h.isInt() ? static_cast<int>(h) : ImageSide(static_cast<double>(h));
    } else {
      cam.image_width = options.image_width;
      cam.image_height = options.image_height;
    }
    if (cam.image_width <= 0 || cam.image_height <= 0) {
      *error = intri + ": camera " + name + ": no H_/W_ image size; pass --image-size WxH";
      return false;
    }
    if (!FinishCamera(intri, &cam, error)) return false;
    rig->cameras.push_back(cam);
  }
  if (rig->cameras.empty()) {
    *error = intri + ": no cameras";
    return false;
  }
  return true;
}

// OpenCV's parser throws more than cv::Exception on malformed files (see ReadRig).
bool ReadEasyMocap(const std::string& path, const RigConvertOptions& options, Rig* rig,
                   std::string* error) {
  try {
    return ReadEasyMocapFiles(path, options, rig, error);
  } catch (const std::exception& e) {
    rig->cameras.clear();
    std::string what = e.what();
    *error =
        path + ": intri.yml / extri.yml are not readable (" + what.substr(0, what.find('\n')) + ")";
    return false;
  }
}

bool WriteEasyMocap(const std::string& path, const Rig& rig, std::string* error) {
  std::error_code ec;
  fs::create_directories(path, ec);
  const std::string intri = (fs::path(path) / "intri.yml").string();
  const std::string extri = (fs::path(path) / "extri.yml").string();
  const std::string ti = TemporaryPathFor(intri), te = TemporaryPathFor(extri);
  try {
    cv::FileStorage fi(ti, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    cv::FileStorage fe(te, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fi.isOpened() || !fe.isOpened()) {
      *error = path + ": cannot write intri.yml / extri.yml";
      return false;
    }
    fi << "names"
       << "[";
    fe << "names"
       << "[";
    for (const Camera& c : rig.cameras) {
      fi << c.name;
      fe << c.name;
    }
    fi << "]";
    fe << "]";
    for (const Camera& c : rig.cameras) {
      cv::Mat K, dist(1, static_cast<int>(c.dist.size()), CV_64F), Rot, T, R;
      cv::eigen2cv(c.K, K);
      for (size_t k = 0; k < c.dist.size(); ++k)
        dist.at<double>(0, static_cast<int>(k)) = c.dist[k];
      const Eigen::Matrix3d Re = c.cam_from_world.rotation.toRotationMatrix();
      cv::eigen2cv(Re, Rot);
      cv::eigen2cv(c.cam_from_world.translation, T);
      cv::eigen2cv(RodriguesVector(Re), R);
      fi << "K_" + c.name << K << "dist_" + c.name << dist << "H_" + c.name << c.image_height
         << "W_" + c.name << c.image_width;
      fe << "R_" + c.name << R << "Rot_" + c.name << Rot << "T_" + c.name << T;
    }
  } catch (const cv::Exception& e) {
    DiscardTemporary(ti);
    DiscardTemporary(te);
    *error = path + ": cannot write EasyMocap files (" + e.msg + ")";
    return false;
  }
  return RenameIntoPlace(ti, intri, error) && RenameIntoPlace(te, extri, error);
}

// ---------------- TOML (anipose / caliscope) ----------------

using TomlValue = toml::basic_value<toml::discard_comments, std::map, std::vector>;

double Num(const TomlValue& v) {
  if (v.is_integer()) return static_cast<double>(v.as_integer());
  return v.as_floating();
}

std::vector<double> NumArray(const TomlValue& v) {
  std::vector<double> out;
  for (const TomlValue& e : v.as_array()) out.push_back(Num(e));
  return out;
}

bool ReadToml(const std::string& path, Rig* rig, std::string* error) {
  TomlValue root;
  try {
    root = toml::parse<toml::discard_comments, std::map, std::vector>(path);
  } catch (const std::exception& e) {
    std::string what = e.what();
    *error = path + ": not a valid TOML file (" + what.substr(0, what.find('\n')) + ")";
    return false;
  }
  rig->cameras.clear();
  // Camera tables at the top level ([cam_0], anipose and caliscope's camera_array.toml) or under
  // [cameras.N] (caliscope's config.toml; numeric keys become "cam_N").
  std::vector<std::pair<std::string, const TomlValue*>> tables;
  for (const auto& [key, table] : root.as_table()) {
    if (!table.is_table()) continue;
    if (table.contains("matrix")) {
      tables.emplace_back(key, &table);
    } else if (key == "cameras") {
      for (const auto& [sub, t] : table.as_table())
        if (t.is_table() && t.contains("matrix"))
          tables.emplace_back(
              sub.find_first_not_of("0123456789") == std::string::npos ? "cam_" + sub : sub, &t);
    }
  }
  for (const auto& [key, table_ptr] : tables) {
    const TomlValue& table = *table_ptr;
    Camera cam;
    cam.name = table.contains("name") && table.at("name").is_string()
                   ? table.at("name").as_string().str
                   : key;
    const std::string label = path + ": camera " + cam.name + ": ";
    try {
      const std::vector<double> size = NumArray(table.at("size"));
      if (size.size() != 2) throw std::runtime_error("'size' must be [width, height]");
      cam.image_width = ImageSide(size[0]);
      cam.image_height = ImageSide(size[1]);
      const auto& m = table.at("matrix").as_array();
      if (m.size() != 3) throw std::runtime_error("'matrix' must be 3x3");
      for (int r = 0; r < 3; ++r) {
        const std::vector<double> row = NumArray(m[r]);
        if (row.size() != 3) throw std::runtime_error("'matrix' must be 3x3");
        for (int c = 0; c < 3; ++c) cam.K(r, c) = row[c];
      }
      cam.K(0, 1) = 0;
      cam.dist =
          table.contains("distortions") ? NumArray(table.at("distortions")) : std::vector<double>();
      while (!cam.dist.empty() && cam.dist.size() != 4 && cam.dist.size() != 5 &&
             cam.dist.size() != 8)
        cam.dist.push_back(0.0);
      if (cam.dist.size() > 8) throw std::runtime_error("too many distortion coefficients");
      const auto& rot = table.at("rotation").as_array();
      Eigen::Matrix3d R;
      if (rot.size() == 3 && rot[0].is_array()) {
        for (int r = 0; r < 3; ++r) {
          const std::vector<double> row = NumArray(rot[r]);
          if (row.size() != 3) throw std::runtime_error("'rotation' must be 3 or 3x3");
          for (int c = 0; c < 3; ++c) R(r, c) = row[c];
        }
      } else {
        const std::vector<double> rv = NumArray(table.at("rotation"));
        if (rv.size() != 3) throw std::runtime_error("'rotation' must be 3 or 3x3");
        R = Rodrigues(Eigen::Vector3d(rv[0], rv[1], rv[2]));
      }
      if (!ToRotation(R, &R)) throw std::runtime_error("'rotation' is not a rotation");
      const std::vector<double> t = NumArray(table.at("translation"));
      if (t.size() != 3) throw std::runtime_error("'translation' must have 3 numbers");
      cam.cam_from_world = Rigid3d(R, Eigen::Vector3d(t[0], t[1], t[2]));
    } catch (const std::exception& e) {
      std::string what = e.what();
      *error = label + what.substr(0, what.find('\n'));
      return false;
    }
    if (!FinishCamera(path, &cam, error)) return false;
    rig->cameras.push_back(cam);
  }
  if (rig->cameras.empty()) {
    *error = path + ": no camera tables (with 'matrix') found";
    return false;
  }
  return true;
}

std::string Num17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  std::string s = buf;
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

bool WriteToml(const std::string& path, const Rig& rig, std::string* error) {
  std::ostringstream os;
  for (const Camera& c : rig.cameras) {
    os << "[" << toml::format_key(c.name) << "]\n";
    os << "name = \"" << c.name << "\"\n";
    os << "size = [ " << c.image_width << ", " << c.image_height << ",]\n";
    os << "matrix = [";
    for (int r = 0; r < 3; ++r)
      os << " [ " << Num17(c.K(r, 0)) << ", " << Num17(c.K(r, 1)) << ", " << Num17(c.K(r, 2))
         << ",],";
    os << "]\n";
    os << "distortions = [";
    for (double d : c.dist) os << " " << Num17(d) << ",";
    os << "]\n";
    const Eigen::Vector3d rv = RodriguesVector(c.cam_from_world.rotation.toRotationMatrix());
    const Eigen::Vector3d& t = c.cam_from_world.translation;
    os << "rotation = [ " << Num17(rv.x()) << ", " << Num17(rv.y()) << ", " << Num17(rv.z())
       << ",]\n";
    os << "translation = [ " << Num17(t.x()) << ", " << Num17(t.y()) << ", " << Num17(t.z())
       << ",]\n";
    os << "fisheye = false\n\n";
  }
  os << "[metadata]\nadjusted = false\nerror = 0.0\n";
  return WriteFileAtomic(path, os.str(), error);
}

// ---------------- Qualisys ----------------

bool ReadQca(const std::string& path, Rig* rig, std::string* error) {
  pugi::xml_document doc;
  const pugi::xml_parse_result res = doc.load_file(path.c_str());
  if (!res) {
    *error = path + ": not a readable XML file (" + res.description() + ")";
    return false;
  }
  rig->cameras.clear();
  int index = 0;
  for (pugi::xml_node node : doc.child("calibration").child("cameras").children("camera")) {
    Camera cam;
    cam.name = node.attribute("serial").as_string();
    if (cam.name.empty()) cam.name = "cam" + std::to_string(index);
    const std::string label = path + ": camera " + cam.name + ": ";
    const pugi::xml_node fov = node.child("fov_video");
    const pugi::xml_node in = node.child("intrinsic");
    const pugi::xml_node tr = node.child("transform");
    if (!fov || !in || !tr) {
      *error = label + "missing fov_video, intrinsic or transform";
      return false;
    }
    const double left = fov.attribute("left").as_double(), top = fov.attribute("top").as_double();
    cam.image_width = ImageSide(fov.attribute("right").as_double() - left + 1);
    cam.image_height = ImageSide(fov.attribute("bottom").as_double() - top + 1);
    if (!in.attribute("focalLengthU")) {
      *error = label + "intrinsic has no focalLengthU (only the mm focal length)";
      return false;
    }
    constexpr double kSensorUnitsPerPixel = 64.0;
    cam.K = Eigen::Matrix3d::Identity();
    cam.K(0, 0) = in.attribute("focalLengthU").as_double() / kSensorUnitsPerPixel;
    cam.K(1, 1) = in.attribute("focalLengthV").as_double() / kSensorUnitsPerPixel;
    cam.K(0, 2) = in.attribute("centerPointU").as_double() / kSensorUnitsPerPixel - left;
    cam.K(1, 2) = in.attribute("centerPointV").as_double() / kSensorUnitsPerPixel - top;
    cam.dist = {in.attribute("radialDistortion1").as_double(),
                in.attribute("radialDistortion2").as_double(),
                in.attribute("tangentalDistortion1").as_double(),
                in.attribute("tangentalDistortion2").as_double(),
                in.attribute("radialDistortion3").as_double()};
    Eigen::Matrix3d M;
    const char* keys[3][3] = {{"r11", "r12", "r13"}, {"r21", "r22", "r23"}, {"r31", "r32", "r33"}};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        if (!tr.attribute(keys[r][c])) {
          *error = label + "transform lacks " + keys[r][c];
          return false;
        }
        M(r, c) = tr.attribute(keys[r][c]).as_double();
      }
    const Eigen::Vector3d position_mm(tr.attribute("x").as_double(), tr.attribute("y").as_double(),
                                      tr.attribute("z").as_double());
    if (!ToRotation(M, &M)) {
      *error = label + "transform is not a rotation";
      return false;
    }
    // qualisys_cam_from_world = [M | -M C]; the OpenCV camera is that frame turned 180 deg about x.
    const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, -1).asDiagonal();
    const Eigen::Vector3d centre = position_mm / 1000.0;
    const Eigen::Matrix3d R = flip * M;
    cam.cam_from_world = Rigid3d(R, -R * centre);
    if (!FinishCamera(path, &cam, error)) return false;
    rig->cameras.push_back(cam);
    ++index;
  }
  if (rig->cameras.empty()) {
    *error = path + ": no calibration/cameras/camera elements";
    return false;
  }
  return true;
}

}  // namespace

std::optional<RigFormat> ParseRigFormat(const std::string& name) {
  if (name == "mvcap") return RigFormat::kMvcapYaml;
  if (name == "easymocap") return RigFormat::kEasyMocap;
  if (name == "toml") return RigFormat::kCameraArrayToml;
  if (name == "qualisys") return RigFormat::kQualisysQca;
  return std::nullopt;
}

std::optional<RigFormat> GuessRigFormat(const std::string& path) {
  const std::string file = fs::path(path).filename().string();
  if (EndsWith(file, ".toml")) return RigFormat::kCameraArrayToml;
  if (EndsWith(file, ".qca.txt") || EndsWith(file, ".qca")) return RigFormat::kQualisysQca;
  if (file == "intri.yml" || file == "extri.yml") return RigFormat::kEasyMocap;
  if (fs::is_directory(path)) return RigFormat::kEasyMocap;
  if (EndsWith(file, ".yaml") || EndsWith(file, ".yml")) return RigFormat::kMvcapYaml;
  return std::nullopt;
}

namespace {

bool ReadRigFormat(const std::string& path, RigFormat format, const RigConvertOptions& options,
                   Rig* rig, std::string* error) {
  switch (format) {
    case RigFormat::kMvcapYaml:
      return ReadRig(path, rig, error);
    case RigFormat::kEasyMocap:
      return ReadEasyMocap(path, options, rig, error);
    case RigFormat::kCameraArrayToml:
      return ReadToml(path, rig, error);
    case RigFormat::kQualisysQca:
      return ReadQca(path, rig, error);
  }
  *error = path + ": unknown rig format";
  return false;
}

}  // namespace

bool ReadRigAs(const std::string& path, RigFormat format, const RigConvertOptions& options,
               Rig* rig, std::string* error) {
  if (!ReadRigFormat(path, format, options, rig, error)) return false;
  std::string what;
  if (!CheckRigValues(*rig, &what)) {
    *error = path + ": " + what;
    rig->cameras.clear();
    return false;
  }
  return true;
}

bool WriteRigAs(const std::string& path, RigFormat format, const Rig& rig, std::string* error) {
  for (const Camera& c : rig.cameras) c.Check();
  switch (format) {
    case RigFormat::kMvcapYaml:
      return WriteRig(path, rig, error);
    case RigFormat::kEasyMocap:
      return WriteEasyMocap(path, rig, error);
    case RigFormat::kCameraArrayToml:
      return WriteToml(path, rig, error);
    case RigFormat::kQualisysQca:
      *error = path + ": writing Qualisys .qca is not supported";
      return false;
  }
  *error = path + ": unknown rig format";
  return false;
}

}  // namespace mvcap
