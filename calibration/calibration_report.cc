#include "calibration/calibration_report.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"

namespace mvcap {
namespace {

nlohmann::json UncertaintyJson(const CalibrationUncertainty& u) {
  nlohmann::json j = {{"computed", u.computed}};
  if (!u.computed) {
    j["message"] = u.message;
    return j;
  }
  j["method"] =
      "covariance of the final bundle adjustment from its Huber-weighted Jacobian (board poses "
      "eliminated); sigma^2 = sum of squared inlier residuals / (residuals - free parameters); "
      "rotation and "
      "centre relative to the gauge camera; projection std is the worst-direction standard "
      "deviation of a world point at the working distance, fixed in the gauge frame";
  j["covariance"] =
      u.frame_clustered
          ? "frame-clustered sandwich A^-1 (sum over frames of J_f^T r_f r_f^T J_f) A^-1 "
            "(no sigma^2: the residuals of each frame say how large and correlated its "
            "errors are); iid_* fields: (J^T J)^-1 scaled by sigma^2"
          : "(J^T J)^-1 scaled by sigma^2";
  j["sigma_px"] = u.sigma_px;
  j["residuals"] = u.residuals;
  j["free_parameters"] = u.free_parameters;
  j["gauge_camera"] = u.gauge_camera;
  j["cameras"] = nlohmann::json::array();
  for (const CameraUncertainty& c : u.cameras) {
    nlohmann::json cam = {{"name", c.name},
                          {"fx_std_px", c.fx_std_px},
                          {"fy_std_px", c.fy_std_px},
                          {"cx_std_px", c.cx_std_px},
                          {"cy_std_px", c.cy_std_px},
                          {"dist_std", c.dist_std},
                          {"focal_std_percent", c.focal_std_percent},
                          {"rotation_std_deg", c.rotation_std_deg},
                          {"centre_std_mm", c.centre_std_mm},
                          {"time_offset_std_ms", c.time_offset_std_ms},
                          {"intrinsics_fixed", c.intrinsics_fixed},
                          {"intrinsics_std_source", c.intrinsics_std_source},
                          {"working_distance_m", c.working_distance_m},
                          {"median_tilt_deg", c.median_tilt_deg},
                          {"coverage", c.coverage},
                          {"projection_std_median_px", c.projection_std_median_px},
                          {"iid_fx_std_px", c.iid_fx_std_px},
                          {"iid_focal_std_percent", c.iid_focal_std_percent},
                          {"iid_rotation_std_deg", c.iid_rotation_std_deg},
                          {"iid_centre_std_mm", c.iid_centre_std_mm},
                          {"projection_std_max_px", c.projection_std_max_px}};
    cam["projection_std_map"] = {
        {"cols", c.map_cols}, {"rows", c.map_rows}, {"values_px", c.projection_std_px}};
    j["cameras"].push_back(cam);
  }
  j["warnings"] = u.warnings;
  return j;
}

nlohmann::json CrossValidationJson(const CrossValidationSummary& cv) {
  nlohmann::json j = {
      {"computed", cv.computed},
      {"message", cv.computed ? "" : cv.message},
      {"split",
       cv.split == CrossValidationSplit::kHalvesInTime ? "halves in time" : "alternate frames"},
      {"split_frame", cv.split_frame},
      {"halves_in_time_message", cv.halves_in_time_message},
      {"block_frames", cv.block_frames},
      {"cameras", nlohmann::json::array()}};
  for (const CameraCrossValidation& c : cv.cameras) {
    nlohmann::json z = nlohmann::json::object();
    for (size_t k = 0; k < c.z.size(); ++k) z[c.quantities[k]] = c.z[k];
    j["cameras"].push_back({{"name", c.name},
                            {"ratio", c.ratio},
                            {"consistent", c.consistent},
                            {"scale", c.scale},
                            {"fx_px", {c.first_fx, c.second_fx}},
                            {"z", z}});
  }
  return j;
}

}  // namespace

bool WriteCalibrationReport(const std::string& path, const Rig& rig, const RigCalibrationSummary& s,
                            std::string* error, const CrossValidationSummary* cross_validation) {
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
                          {"intrinsics_rms_px", st.intrinsics_rms_px},
                          {"intrinsics_source", st.intrinsics_source}};
    if (s.time_offsets_estimated) cam["time_offset_ms"] = st.time_offset_ms;
    if (s.rolling_shutter_estimated) {
      cam["readout_ms"] = st.readout_ms;
      cam["readout_std_ms"] = st.readout_std_ms;
    }
    cam["systematic_rms_px"] = st.systematic_rms_px;
    nlohmann::json mean_px = nlohmann::json::array();
    for (const Eigen::Vector2d& r : st.residual_map_px) mean_px.push_back({r.x(), r.y()});
    cam["residual_map"] = {{"cols", st.residual_map_cols},
                           {"rows", st.residual_map_rows},
                           {"mean_residual_px", mean_px},
                           {"corners", st.residual_map_count}};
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
    j["pairs"].push_back(
        {{"a", s.cameras[p.a].name},
         {"b", s.cameras[p.b].name},
         {"co_observations", p.co_observations},
         {"in_spanning_tree", p.in_spanning_tree},
         {"rms_px", p.rms_px},
         {"rotation_deg", p.rotation_deg},
         {"baseline_m", p.baseline_m},
         {"frame_candidates", p.candidates.candidates},
         {"frame_candidates_agreeing", p.candidates.inliers},
         {"frame_candidates_median_rotation_deg", p.candidates.median_rotation_deg},
         {"frame_candidates_median_translation_mm", p.candidates.median_translation_mm}});
  j["bundle_adjustment"] = {{"termination", s.TerminationText()},
                            {"termination_code", TerminationName(s.termination)},
                            {"initial_poses", s.initial_poses_source},
                            {"initial_cost", s.initial_cost},
                            {"final_cost", s.final_cost},
                            {"iterations", s.iterations},
                            {"num_residuals", s.num_residuals},
                            {"solve_time_s", s.solve_time_s},
                            {"ceres", s.ceres_brief_report}};
  j["uncertainty"] = UncertaintyJson(s.uncertainty);
  if (s.board_warp_estimated)
    j["board_warp"] = {
        {"model", "z += w_x (1 - u^2) + w_y (1 - v^2), u, v in [-1, 1] across the board"},
        {"w_m", {s.board_warp_m.x(), s.board_warp_m.y()}},
        {"w_std_m", {s.board_warp_std_m.x(), s.board_warp_std_m.y()}}};
  if (cross_validation) j["cross_validation"] = CrossValidationJson(*cross_validation);
  j["weakest_camera"] = s.weakest_camera >= 0 ? s.cameras[s.weakest_camera].name : "";
  j["brief_report"] = s.BriefReport();
  return WriteFileAtomic(path, j.dump(2) + "\n", error);
}

cv::Mat ResidualMapImage(const CameraCalibrationStats& st, int width, int height,
                         double arrow_px_per_px) {
  cv::Mat out(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
  if (st.residual_map_cols == 0) return out;
  const double cw = static_cast<double>(width) / st.residual_map_cols;
  const double ch = static_cast<double>(height) / st.residual_map_rows;
  for (int r = 0; r < st.residual_map_rows; ++r)
    for (int c = 0; c < st.residual_map_cols; ++c) {
      const size_t cell = static_cast<size_t>(r) * st.residual_map_cols + c;
      if (st.residual_map_count[cell] == 0) continue;
      const cv::Point2d centre((c + 0.5) * cw, (r + 0.5) * ch);
      const Eigen::Vector2d d = arrow_px_per_px * st.residual_map_px[cell];
      const int grey = std::min(255, 60 + 20 * st.residual_map_count[cell]);
      cv::rectangle(out, cv::Point2d(c * cw + 1, r * ch + 1),
                    cv::Point2d((c + 1) * cw - 1, (r + 1) * ch - 1),
                    cv::Scalar(grey / 4, grey / 4, grey / 4), cv::FILLED);
      cv::arrowedLine(out, centre, centre + cv::Point2d(d.x(), d.y()), cv::Scalar(0, 255, 255), 2,
                      cv::LINE_AA, 0, 0.2);
    }
  char label[160];
  std::snprintf(label, sizeof(label), "%s: mean residual per cell x %.0f, systematic RMS %.3f px",
                st.name.c_str(), arrow_px_per_px, st.systematic_rms_px);
  const double font = std::max(0.5, width / 1600.0);
  cv::putText(out, label, cv::Point(10, static_cast<int>(30 * font)), cv::FONT_HERSHEY_SIMPLEX,
              font, cv::Scalar(255, 255, 255), std::max(1, static_cast<int>(2 * font)),
              cv::LINE_AA);
  return out;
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
  for (const Camera& c : rig.cameras)
    up += c.cam_from_world.rotation.conjugate() * Eigen::Vector3d(0, -1, 0);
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
    cv::arrowedLine(img, to_px(flat(centre)), to_px(flat(centre) + 0.08 * extent * d2), colour, 2,
                    cv::LINE_AA, 0, 0.3);
    cv::circle(img, to_px(flat(centre)), 5, colour, cv::FILLED);
    cv::putText(img, cam.name, to_px(flat(centre)) + cv::Point(8, -8), cv::FONT_HERSHEY_SIMPLEX,
                0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(img, "top view (world z up when the rig has a floor), 1 m grid; red = weakest camera",
              cv::Point(10, size_px - 10), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1);
  return img;
}

bool WriteImageAtomic(const std::string& path, const cv::Mat& image, std::string* error) {
  const std::string tmp = TemporaryPathKeepingExtension(path);
  bool ok = false;
  try {
    ok = cv::imwrite(tmp, image);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) {
    DiscardTemporary(tmp);
    *error = path + ": cannot write image";
    return false;
  }
  return RenameIntoPlace(tmp, path, error);
}

}  // namespace mvcap
