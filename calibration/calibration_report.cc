#include "calibration/calibration_report.h"
#include "capture/atomic_file.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace mvcap {

bool WriteCalibrationReport(const std::string& path, const Rig& rig,
                            const RigCalibrationSummary& s, std::string* error) {
  nlohmann::json j;
  j["rms_px"] = s.rms_px;
  j["cameras"] = nlohmann::json::array();
  for (size_t c = 0; c < s.cameras.size(); ++c) {
    const CameraCalibrationStats& st = s.cameras[c];
    nlohmann::json cam = {{"name", st.name},
                          {"rms_px", st.rms_px},
                          {"frames_used", st.frames_used},
                          {"frames_rejected", st.frames_rejected},
                          {"coverage", st.coverage},
                          {"observations", st.observations},
                          {"outliers", st.outliers},
                          {"intrinsics_rms_px", st.intrinsics_rms_px}};
    if (s.time_offsets_estimated) cam["time_offset_ms"] = st.time_offset_ms;
    if (c < rig.cameras.size()) {
      const Camera& k = rig.cameras[c];
      const Eigen::Vector3d centre = k.CenterInWorld();
      cam["fx"] = k.fx();
      cam["fy"] = k.fy();
      cam["cx"] = k.cx();
      cam["cy"] = k.cy();
      cam["centre_in_world"] = {centre.x(), centre.y(), centre.z()};
    }
    j["cameras"].push_back(cam);
  }
  j["pairs"] = nlohmann::json::array();
  for (const CameraPairStats& p : s.pairs)
    j["pairs"].push_back({{"a", s.cameras[p.a].name},
                          {"b", s.cameras[p.b].name},
                          {"co_observations", p.co_observations},
                          {"in_spanning_tree", p.in_spanning_tree},
                          {"rms_px", p.rms_px}});
  j["bundle_adjustment"] = {{"termination", s.termination},
                            {"initial_cost", s.initial_cost},
                            {"final_cost", s.final_cost},
                            {"iterations", s.iterations},
                            {"num_residuals", s.num_residuals},
                            {"solve_time_s", s.solve_time_s},
                            {"ceres", s.ceres_brief_report}};
  j["weakest_camera"] = s.weakest_camera >= 0 ? s.cameras[s.weakest_camera].name : "";
  j["brief_report"] = s.BriefReport();
  const std::string tmp = TemporaryPathFor(path);
  {
    std::ofstream os(tmp);
    os << j.dump(2) << "\n";
    if (!os) {
      *error = path + ": cannot write report";
      std::filesystem::remove(tmp);
      return false;
    }
  }
  return RenameIntoPlace(tmp, path, error);
}

cv::Mat CoverageHeatMap(const TakeDetections& d, int camera) {
  const int w = d.image_widths.at(camera), h = d.image_heights.at(camera);
  cv::Mat counts(h, w, CV_32F, cv::Scalar(0));
  for (const BoardDetection& det : d.per_camera.at(camera)) {
    if (!det.ok()) continue;
    for (const Eigen::Vector2d& p : det.corners_px) {
      const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
      if (x >= 0 && y >= 0 && x < w && y < h) counts.at<float>(y, x) += 1;
    }
  }
  const double sigma = std::max(w, h) / 60.0;
  cv::GaussianBlur(counts, counts, cv::Size(0, 0), sigma);
  double maxv = 0;
  cv::minMaxLoc(counts, nullptr, &maxv);
  cv::Mat u8;
  counts.convertTo(u8, CV_8U, maxv > 0 ? 255.0 / maxv : 0);
  cv::Mat colour;
  cv::applyColorMap(u8, colour, cv::COLORMAP_JET);
  colour.setTo(cv::Scalar(0, 0, 0), u8 == 0);
  cv::putText(colour, d.camera_names[camera], cv::Point(10, 30), cv::FONT_HERSHEY_SIMPLEX, 1.0,
              cv::Scalar(255, 255, 255), 2);
  return colour;
}

cv::Mat TopDownPlot(const Rig& rig, const RigCalibrationSummary& s, int size_px) {
  cv::Mat img(size_px, size_px, CV_8UC3, cv::Scalar(255, 255, 255));
  // "Up": world z, unless the cameras' mean up direction (their -y axes) says otherwise (a rig
  // whose world is camera 0's frame, y down).
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const Camera& c : rig.cameras) up += c.cam_from_world.rotation.conjugate() * Eigen::Vector3d(0, -1, 0);
  up = up.norm() > 1e-9 ? up.normalized() : Eigen::Vector3d::UnitZ();
  if (up.z() > std::cos(30 * M_PI / 180)) up = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX() - up * up.x();
  if (e1.norm() < 1e-6) e1 = Eigen::Vector3d::UnitY() - up * up.y();
  e1.normalize();
  const Eigen::Vector3d e2 = up.cross(e1);
  auto flat = [&](const Eigen::Vector3d& p) { return Eigen::Vector2d(p.dot(e1), p.dot(e2)); };
  std::vector<Eigen::Vector2d> pts;
  for (const Camera& c : rig.cameras) pts.push_back(flat(c.CenterInWorld()));
  for (const Rigid3d& b : s.world_from_board) pts.push_back(flat(b.translation));
  if (pts.empty()) return img;
  Eigen::Vector2d lo = pts[0], hi = pts[0];
  for (const auto& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double extent = std::max(0.5, (hi - lo).maxCoeff()) * 1.2;
  const Eigen::Vector2d mid = 0.5 * (lo + hi);
  auto to_px = [&](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(size_px / 2 + (p.x() - mid.x()) / extent * size_px),
                     static_cast<int>(size_px / 2 - (p.y() - mid.y()) / extent * size_px));
  };
  // 1 m grid.
  for (int g = static_cast<int>(std::floor(mid.x() - extent)); g <= mid.x() + extent; ++g)
    cv::line(img, to_px({double(g), mid.y() - extent}), to_px({double(g), mid.y() + extent}),
             cv::Scalar(230, 230, 230), 1);
  for (int g = static_cast<int>(std::floor(mid.y() - extent)); g <= mid.y() + extent; ++g)
    cv::line(img, to_px({mid.x() - extent, double(g)}), to_px({mid.x() + extent, double(g)}),
             cv::Scalar(230, 230, 230), 1);
  for (const Rigid3d& b : s.world_from_board)
    cv::circle(img, to_px(flat(b.translation)), 2, cv::Scalar(180, 180, 180), cv::FILLED);
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const Camera& cam = rig.cameras[c];
    const Eigen::Vector3d centre = cam.CenterInWorld();
    const Eigen::Vector3d dir = cam.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitZ();
    Eigen::Vector2d d2 = flat(dir);
    if (d2.norm() > 1e-9) d2.normalize();
    const bool weakest = static_cast<int>(c) == s.weakest_camera;
    const cv::Scalar colour = weakest ? cv::Scalar(0, 0, 220) : cv::Scalar(200, 80, 0);
    cv::arrowedLine(img, to_px(flat(centre)), to_px(flat(centre) + 0.08 * extent * d2),
                    colour, 2, cv::LINE_AA, 0, 0.3);
    cv::circle(img, to_px(flat(centre)), 5, colour, cv::FILLED);
    cv::putText(img, cam.name, to_px(flat(centre)) + cv::Point(8, -8), cv::FONT_HERSHEY_SIMPLEX,
                0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(img, "top view (world z up when the rig has a floor), 1 m grid; red = weakest camera",
              cv::Point(10, size_px - 10), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1);
  return img;
}

bool WriteImageAtomic(const std::string& path, const cv::Mat& image, std::string* error) {
  const std::filesystem::path p(path);
  const std::string tmp = (p.parent_path() / (p.stem().string() + ".tmp-" + std::to_string(::getpid()) +
                                              p.extension().string())).string();
  bool ok = false;
  try {
    ok = cv::imwrite(tmp, image);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) {
    std::filesystem::remove(tmp);
    *error = path + ": cannot write image";
    return false;
  }
  return RenameIntoPlace(tmp, path, error);
}

}  // namespace mvcap
