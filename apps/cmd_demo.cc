// `mvcap demo --out DIR`: runs every stage on the embedded fixtures (testdata/) through the same
// subcommands a user runs (calibrate, track, animate, texture), compares each stage with the
// fixtures' ground truth, and writes DIR/summary.json with each stage's figures and
// DIR/contact_sheet.png of the 8 views.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "apps/commands.h"
#include "apps/log.h"
#include "apps/outputs.h"
#include "calibration/rig.h"
#include "calibration/rig_comparison.h"
#include "capture/take.h"
#include "capture/take_reader.h"
#include "core/atomic_file.h"
#include "core/clock.h"
#include "deform/mesh_io.h"
#include "deform/skinned_mesh.h"
#include "studio/fixture_poses.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

using Clock = SteadyClock;

struct DemoOptions {
  std::string fixtures = MVCAP_DEFAULT_TESTDATA_DIR;
  std::string out;
  int track_frames = 0;  ///< 0 = all
};

/// Tiles one frame of every camera into a labelled grid (4 columns).
cv::Mat ContactSheet(const std::vector<cv::Mat>& images, const std::vector<std::string>& names) {
  const int cols = std::min<int>(4, static_cast<int>(images.size()));
  const int rows = (static_cast<int>(images.size()) + cols - 1) / cols;
  const int w = images[0].cols, h = images[0].rows;
  cv::Mat sheet(rows * h, cols * w, CV_8UC3, cv::Scalar(0, 0, 0));
  for (size_t i = 0; i < images.size(); ++i) {
    const int x = static_cast<int>(i % cols) * w, y = static_cast<int>(i / cols) * h;
    cv::Mat tile;
    cv::resize(images[i], tile, cv::Size(w, h));
    tile.copyTo(sheet(cv::Rect(x, y, w, h)));
    cv::putText(sheet, names[i], cv::Point(x + 8, y + 24), cv::FONT_HERSHEY_SIMPLEX, 0.7,
                cv::Scalar(0, 255, 255), 2);
  }
  return sheet;
}

void WriteJsonAtomic(const fs::path& path, const nlohmann::json& j) {
  std::string error;
  if (!WriteFileAtomic(path.string(), j.dump(2) + "\n", &error)) throw CommandError{error};
}

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw CommandError{path.string() + ": stage report is missing"};
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw CommandError{path.string() + ": broken stage report"};
  }
}

std::string Quote(const std::string& s) { return "\"" + s + "\""; }

/// Runs one mvcap subcommand in-process (the same code path as the command line).
void RunStage(const std::string& name, const std::string& command_line) {
  spdlog::info("demo: {}: mvcap {}", name, command_line);
  CLI::App app{"mvcap"};
  RegisterCalibrateCommand(app);
  RegisterTrackCommand(app);
  RegisterAnimateCommand(app);
  RegisterTextureCommand(app);
  try {
    app.parse(command_line, false);
  } catch (const CLI::ParseError& e) {
    throw CommandError{"demo stage " + name + ": bad arguments: " + e.what()};
  } catch (const CommandError& e) {
    throw CommandError{"demo stage " + name + ": " + e.message};
  }
}

/// Calibrated rig against the ground truth (calibration/rig_comparison.h) as JSON, with the
/// calibration accuracy targets and whether each is met.
nlohmann::json CompareRigsJson(const Rig& truth, const Rig& est) {
  RigComparison cmp;
  try {
    cmp = CompareRigs(truth, est);
  } catch (const std::invalid_argument& e) {
    throw CommandError{e.what()};
  }
  nlohmann::json cams = nlohmann::json::array();
  for (const CameraComparison& c : cmp.cameras)
    cams.push_back({{"name", c.name},
                    {"focal_error_percent", c.focal_error_percent},
                    {"principal_point_error_px", c.principal_point_error_px},
                    {"centre_error_mm", c.centre_error_mm},
                    {"rotation_error_deg", c.rotation_error_deg}});
  // The calibration accuracy targets on the synthetic fixture.
  constexpr double kFocalPercent = 0.2, kPrincipalPx = 1.0, kCentreMm = 3.0, kRotationDeg = 0.05;
  const nlohmann::json targets = {
      {"focal_error_percent",
       {{"target", kFocalPercent}, {"met", cmp.max_focal_error_percent <= kFocalPercent}}},
      {"principal_point_error_px",
       {{"target", kPrincipalPx}, {"met", cmp.max_principal_point_error_px <= kPrincipalPx}}},
      {"centre_error_mm", {{"target", kCentreMm}, {"met", cmp.max_centre_error_mm <= kCentreMm}}},
      {"rotation_error_deg",
       {{"target", kRotationDeg}, {"met", cmp.max_rotation_error_deg <= kRotationDeg}}},
      {"all_met", cmp.Within(kFocalPercent, kPrincipalPx, kCentreMm, kRotationDeg)}};
  return {{"cameras", cams},
          {"scale_to_truth", cmp.scale_to_truth},
          {"max_focal_error_percent", cmp.max_focal_error_percent},
          {"max_principal_point_error_px", cmp.max_principal_point_error_px},
          {"max_centre_error_mm", cmp.max_centre_error_mm},
          {"max_rotation_error_deg", cmp.max_rotation_error_deg},
          {"targets", targets}};
}

/// joints.csv (frame,joint,x,y,z) as frame -> joint -> position.
std::map<int, std::map<std::string, Eigen::Vector3d>> ReadJoints(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw CommandError{path.string() + ": cannot read joints"};
  std::map<int, std::map<std::string, Eigen::Vector3d>> out;
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string frame, joint, x, y, z;
    if (!std::getline(ss, frame, ',') || !std::getline(ss, joint, ',') ||
        !std::getline(ss, x, ',') || !std::getline(ss, y, ',') || !std::getline(ss, z))
      throw CommandError{path.string() + ": malformed row '" + line + "'"};
    out[std::stoi(frame)][joint] = Eigen::Vector3d(std::stod(x), std::stod(y), std::stod(z));
  }
  return out;
}

nlohmann::json CompareJoints(const fs::path& truth_csv, const fs::path& est_csv) {
  const auto truth = ReadJoints(truth_csv);
  const auto est = ReadJoints(est_csv);
  double sum = 0, worst_frame = 0;
  int count = 0;
  for (const auto& [frame, joints] : est) {
    auto t = truth.find(frame);
    if (t == truth.end()) continue;
    double frame_sum = 0;
    int frame_count = 0;
    for (const auto& [name, p] : joints) {
      auto tj = t->second.find(name);
      if (tj == t->second.end()) continue;
      frame_sum += (p - tj->second).norm();
      ++frame_count;
    }
    if (frame_count == 0) continue;
    sum += frame_sum;
    count += frame_count;
    worst_frame = std::max(worst_frame, frame_sum / frame_count);
  }
  if (count == 0) throw CommandError{est_csv.string() + ": no joints to compare with the truth"};
  return {{"mean_joint_error_mm", 1000.0 * sum / count},
          {"worst_frame_mean_error_mm", 1000.0 * worst_frame},
          {"frames_compared", est.size()}};
}

/// Writes the ground-truth geometry of the performance as a mesh sequence: the template skinned
/// with performance_gt/poses.json, DIR/NNNNNN.ply.
void WriteGroundTruthMeshes(const fs::path& fx, const fs::path& dir) {
  std::string error;
  SkinnedMesh body;
  if (!ReadSkinnedMesh((fx / "bodies" / "template.ply").string(),
                       (fx / "bodies" / "template.json").string(), &body, &error))
    throw CommandError{error};
  std::vector<FixturePose> poses;
  if (!ReadFixturePoses((fx / "performance_gt" / "poses.json").string(), &poses, &error))
    throw CommandError{error};
  fs::create_directories(dir);
  for (const FixturePose& p : poses) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.ply", p.frame);
    if (!WriteMesh((dir / name).string(), TriMesh{SkinVertices(body, p.pose), body.mesh.F}, &error))
      throw CommandError{error};
  }
}

/// One texture run's figures and the texture targets on them (held-out PSNR within 2 dB of the
/// ceiling and 4 dB above the baseline, 99% coverage, seams within 2 grey levels).
nlohmann::json TextureFigures(const nlohmann::json& r) {
  nlohmann::json out = {{"coverage", r["coverage"]},
                        {"seams", r["seams"]},
                        {"atlas", r["atlas"]},
                        {"timings_s", r["timings_s"]},
                        {"colour_correction", r["colour_correction"]}};
  if (!r.contains("render")) return out;
  const nlohmann::json& h = r["render"];
  out["held_out"] = h;
  constexpr double kCeilingDb = 2.0, kBaselineDb = 4.0, kCoverage = 0.99, kSeamGrey = 2.0;
  out["targets"] = {
      {"within_2db_of_ceiling", h.value("below_ceiling_db", 1e9) <= kCeilingDb},
      {"4db_above_baseline", h.value("above_baseline_db", -1e9) >= kBaselineDb},
      {"coverage_99", r["coverage"].get<double>() >= kCoverage},
      {"seam_jump_within_2_grey", r["seams"]["seam_jump_grey"].get<double>() <=
                                      r["seams"]["in_chart_jump_grey"].get<double>() + kSeamGrey}};
  return out;
}

/// Stage 0: decodes every frame of the performance take (a broken video fails here) and writes
/// OUT/contact_sheet.png of the first frame's views; returns the take's figures.
nlohmann::json DemoReadTake(const fs::path& fx, const fs::path& out) {
  const auto t = Clock::now();
  std::string error;
  Take take;
  if (!ReadTake((fx / "performance").string(), ReadTakeOptions(), &take, &error))
    throw CommandError{error};
  auto reader = TakeReader::Open(take, &error);
  if (!reader) throw CommandError{error};
  std::vector<cv::Mat> first, images;
  int64_t frames = 0;
  {
    Progress progress("reading performance take", take.frame_count);
    while (reader->Read(&images, &error)) {
      if (frames == 0)
        for (const cv::Mat& m : images) first.push_back(m.clone());
      ++frames;
      progress.Advance();
    }
  }
  if (!error.empty()) throw CommandError{error};
  std::vector<std::string> names;
  for (const TakeCamera& c : take.cameras) names.push_back(c.name);
  const fs::path sheet_tmp = out / "contact_sheet.tmp.png";
  if (!cv::imwrite(sheet_tmp.string(), ContactSheet(first, names)))
    throw CommandError{(out / "contact_sheet.png").string() + ": cannot write"};
  fs::rename(sheet_tmp, out / "contact_sheet.png");
  return {{"cameras", take.cameras.size()},
          {"frames_decoded", frames},
          {"width", take.cameras[0].width},
          {"height", take.cameras[0].height},
          {"seconds", Seconds(t)}};
}

/// Stage 1: `mvcap calibrate` on the calibration take into OUT/calibration (floor frame 0);
/// returns its RMS and its comparison with `truth_rig`, and logs the latter against the targets.
nlohmann::json DemoCalibration(const fs::path& fx, const fs::path& out, const Rig& truth_rig) {
  const auto t = Clock::now();
  std::string error;
  const fs::path calib = out / "calibration";
  fs::create_directories(calib);
  RunStage("calibration", "calibrate --take " + Quote((fx / "calibration").string()) + " --board " +
                              Quote((fx / "board.yaml").string()) + " --out " +
                              Quote((calib / "rig.yaml").string()) + " --report " +
                              Quote((calib / "report.json").string()) + " --floor-frame 0");
  Rig calibrated;
  if (!ReadRig((calib / "rig.yaml").string(), &calibrated, &error)) throw CommandError{error};
  const nlohmann::json calib_report = ReadJson(calib / "report.json");
  nlohmann::json calibration = {{"rms_px", calib_report.value("rms_px", -1.0)},
                                {"versus_truth", CompareRigsJson(truth_rig, calibrated)},
                                {"seconds", Seconds(t)}};
  const nlohmann::json& v = calibration["versus_truth"];
  spdlog::info(
      "demo: calibration vs truth: focal {:.3f}% (target 0.2), principal point {:.2f} px "
      "(1), centre {:.2f} mm (3), rotation {:.3f} deg (0.05): {}",
      v["max_focal_error_percent"].get<double>(), v["max_principal_point_error_px"].get<double>(),
      v["max_centre_error_mm"].get<double>(), v["max_rotation_error_deg"].get<double>(),
      v["targets"]["all_met"].get<bool>() ? "all targets met" : "NOT all targets met");
  return calibration;
}

/// Stage 2: `mvcap track` of the template through the performance into `track` (ground-truth
/// rig, so the joints compare directly with the studio's truth); returns the joint errors, the
/// mean IoU per camera and the speed.
nlohmann::json DemoTracking(const DemoOptions& opt, const fs::path& fx, const fs::path& track) {
  const auto t = Clock::now();
  std::string track_cmd = "track --take " + Quote((fx / "performance").string()) + " --rig " +
                          Quote((fx / "rig.yaml").string()) + " --template " +
                          Quote((fx / "bodies" / "template.json").string()) + " --out " +
                          Quote(track.string());
  if (opt.track_frames > 0) track_cmd += " --max-frames " + std::to_string(opt.track_frames);
  RunStage("tracking", track_cmd);
  const nlohmann::json track_report = ReadJson(track / "report.json");
  nlohmann::json tracking =
      CompareJoints(fx / "performance_gt" / "joints.csv", track / "joints.csv");
  nlohmann::json mean_iou;
  if (track_report.contains("iou"))
    for (const auto& [cam, values] : track_report["iou"].items()) {
      double s = 0;
      for (double v : values) s += v;
      mean_iou[cam] = values.empty() ? 0.0 : s / values.size();
    }
  tracking["mean_iou"] = mean_iou;
  tracking["fps"] = track_report.value("fps", 0.0);
  tracking["seconds"] = Seconds(t);
  return tracking;
}

/// Stage 3: `mvcap animate --preserve-volume` of the scan driven by the tracked template
/// (`track`/template_mesh) into OUT/animation; returns its report.
nlohmann::json DemoAnimation(const fs::path& fx, const fs::path& out, const fs::path& track) {
  const auto t = Clock::now();
  const fs::path anim = out / "animation";
  RunStage("animation", "animate --scan " + Quote((fx / "bodies" / "scan.ply").string()) +
                            " --template-seq " + Quote((track / "template_mesh").string()) +
                            " --template-skin " +
                            Quote((fx / "bodies" / "template.json").string()) + " --out " +
                            Quote(anim.string()) + " --format glb --preserve-volume");
  nlohmann::json anim_report = ReadJson(anim / "report.json");
  anim_report.erase("edge_length_distortion");
  anim_report["seconds"] = Seconds(t);
  return anim_report;
}

// Every stage, writing into `out_dir` (the staging folder of --out: a stage that fails leaves an
// existing --out untouched).
void RunDemoInto(const DemoOptions& opt, const fs::path& out) {
  const auto t0 = Clock::now();
  const fs::path fx(opt.fixtures);
  nlohmann::json summary;
  summary["fixtures"] = fs::absolute(fx).string();
  std::string error;
  Rig truth_rig;
  if (!ReadRig((fx / "rig.yaml").string(), &truth_rig, &error)) throw CommandError{error};
  const fs::path sheet_tmp = out / "contact_sheet.tmp.png";
  summary["take"] = DemoReadTake(fx, out);
  summary["contact_sheet"] = "contact_sheet.png";
  summary["calibration"] = DemoCalibration(fx, out, truth_rig);
  const fs::path track = out / "tracking";
  summary["tracking"] = DemoTracking(opt, fx, track);
  summary["animation"] = DemoAnimation(fx, out, track);
  auto t = Clock::now();

  // Stage 4: textures of the tracked template (and of the ground-truth geometry) from 7 cameras,
  // rendered into the held-out cam07 against the ceiling and the baseline.
  const fs::path tex = out / "texture";
  WriteGroundTruthMeshes(fx, tex / "gt_mesh");
  const std::string seven = "cam00,cam01,cam02,cam03,cam04,cam05,cam06";
  nlohmann::json texture;
  std::map<std::string, fs::path> runs;
  for (const std::string geometry : {"tracked", "ground_truth"})
    for (const std::string mode : {"static", "dynamic"}) {
      const fs::path seq = geometry == "tracked" ? track / "template_mesh" : tex / "gt_mesh";
      const fs::path dir = tex / (geometry + "_" + mode);
      RunStage(
          "texture",
          "texture --take " + Quote((fx / "performance").string()) + " --rig " +
              Quote((fx / "rig.yaml").string()) + " --mesh-seq " + Quote(seq.string()) +
              " --cameras " + seven + " --" + mode + " --atlas-size 1024 --render cam07" +
              " --no-frame-images --silhouette-cache " + Quote((tex / "silhouettes").string()) +
              " --out " + Quote(dir.string()) +
              (opt.track_frames > 0 ? " --max-frames " + std::to_string(opt.track_frames) : ""));
      texture[geometry][mode] = TextureFigures(ReadJson(dir / "report.json"));
      runs[geometry + "_" + mode] = dir;
    }
  texture["seconds"] = Seconds(t);
  summary["texture"] = texture;
  {
    // Contact sheet: a row under the 8 views with the real cam07 and the textured renders.
    auto first_png = [](const fs::path& dir) {
      std::vector<fs::path> files;
      for (const auto& e : fs::directory_iterator(dir / "render_cam07")) files.push_back(e.path());
      std::sort(files.begin(), files.end());
      if (files.empty()) throw CommandError{(dir / "render_cam07").string() + ": no renders"};
      return cv::imread(files[0].string());
    };
    const cv::Mat side = first_png(runs["tracked_static"]);  // rendered | real, side by side
    const int w = side.cols / 2;
    std::vector<cv::Mat> row = {side(cv::Rect(w, 0, w, side.rows)).clone(),
                                side(cv::Rect(0, 0, w, side.rows)).clone()};
    for (const std::string k : {"tracked_dynamic", "ground_truth_static"}) {
      const cv::Mat s = first_png(runs[k]);
      row.push_back(s(cv::Rect(0, 0, w, s.rows)).clone());
    }
    const cv::Mat strip =
        ContactSheet(row, {"cam07 (real, held out)", "textured: tracked, static",
                           "textured: tracked, dynamic", "textured: ground truth, static"});
    cv::Mat sheet = cv::imread((out / "contact_sheet.png").string());
    cv::Mat strip_resized;
    cv::resize(strip, strip_resized, cv::Size(sheet.cols, strip.rows * sheet.cols / strip.cols));
    cv::Mat both;
    cv::vconcat(sheet, strip_resized, both);
    if (!cv::imwrite(sheet_tmp.string(), both))
      throw CommandError{(out / "contact_sheet.png").string() + ": cannot write"};
    fs::rename(sheet_tmp, out / "contact_sheet.png");
  }
  {
    const nlohmann::json& ts = texture["tracked"]["static"]["held_out"];
    const nlohmann::json& td = texture["tracked"]["dynamic"]["held_out"];
    spdlog::info(
        "demo: texture, held-out cam07 on the tracked template: static {:.2f} dB / SSIM {:.3f}, "
        "dynamic {:.2f} dB / {:.3f} (ceiling {:.2f} dB, baseline {:.2f} dB)",
        ts["textured"]["psnr_db"].get<double>(), ts["textured"]["ssim"].get<double>(),
        td["textured"]["psnr_db"].get<double>(), td["textured"]["ssim"].get<double>(),
        ts["ceiling"]["psnr_db"].get<double>(), ts["baseline"]["psnr_db"].get<double>());
  }

  summary["total_s"] = Seconds(t0);
  WriteJsonAtomic(out / "summary.json", summary);
}

void RunDemo(const DemoOptions& opt) {
  RefuseOutputOverInputs({"--out", opt.out}, {{"--fixtures", opt.fixtures}});
  WriteOutputFolder(opt.out, [&](const std::string& dir) { RunDemoInto(opt, dir); });
  spdlog::info("demo: wrote {} and {}", (fs::path(opt.out) / "summary.json").string(),
               (fs::path(opt.out) / "contact_sheet.png").string());
}

}  // namespace

void RegisterDemoCommand(CLI::App& app) {
  auto opt = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand("demo", "Run every stage on the embedded fixtures");
  cmd->add_option("--fixtures", opt->fixtures, "Fixture folder (testdata/)")->capture_default_str();
  cmd->add_option("--out", opt->out, "Output folder")->required();
  cmd->add_option("--track-frames", opt->track_frames, "Track only the first N frames (0 = all)")
      ->capture_default_str()
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  cmd->callback([opt] { RunDemo(*opt); });
}

}  // namespace mvcap
