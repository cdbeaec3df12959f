// `mvcap demo`: runs every stage that exists on the embedded fixtures (testdata/) and writes
// DIR/summary.json with each stage's figures and DIR/contact_sheet.png of the views.

#include <CLI/CLI.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include "apps/commands.h"
#include "apps/log.h"
#include "calibration/rig.h"
#include "capture/take.h"
#include "capture/take_reader.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

struct DemoOptions {
  std::string fixtures = MVCAP_DEFAULT_TESTDATA_DIR;
  std::string out;
};

/// Tiles one frame of every camera into a labelled grid (4 columns).
cv::Mat ContactSheet(const std::vector<cv::Mat>& images, const std::vector<std::string>& names) {
  const int cols = std::min<int>(4, static_cast<int>(images.size()));
  const int rows = (static_cast<int>(images.size()) + cols - 1) / cols;
  const int w = images[0].cols, h = images[0].rows;
  cv::Mat sheet(rows * h, cols * w, CV_8UC3, cv::Scalar(0, 0, 0));
  for (size_t i = 0; i < images.size(); ++i) {
    cv::Mat tile;
    cv::resize(images[i], tile, cv::Size(w, h));
    tile.copyTo(sheet(cv::Rect(static_cast<int>(i % cols) * w, static_cast<int>(i / cols) * h, w, h)));
    cv::putText(sheet, names[i], cv::Point(static_cast<int>(i % cols) * w + 8,
                                           static_cast<int>(i / cols) * h + 24),
                cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 255, 255), 2);
  }
  return sheet;
}

void WriteJsonAtomic(const fs::path& path, const nlohmann::json& j) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    out << j.dump(2) << "\n";
    if (!out) throw CommandError{path.string() + ": cannot write"};
  }
  fs::rename(tmp, path);
}

void RunDemo(const DemoOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  std::error_code ec;
  fs::create_directories(opt.out, ec);
  if (ec) throw CommandError{opt.out + ": cannot create output folder: " + ec.message()};
  nlohmann::json summary;
  summary["fixtures"] = opt.fixtures;

  // Stage: rig and take reading (foundation).
  std::string error;
  Rig rig;
  const std::string rig_path = (fs::path(opt.fixtures) / "rig.yaml").string();
  if (!ReadRig(rig_path, &rig, &error)) throw CommandError{error};
  Take take;
  const std::string take_dir = (fs::path(opt.fixtures) / "performance").string();
  if (!ReadTake(take_dir, ReadTakeOptions(), &take, &error)) throw CommandError{error};
  auto reader = TakeReader::Open(take, &error);
  if (!reader) throw CommandError{error};
  std::vector<cv::Mat> first;
  std::vector<cv::Mat> images;
  Progress progress("reading performance take", take.frame_count);
  int64_t frames = 0;
  while (reader->Read(&images, &error)) {
    if (frames == 0) {
      for (const cv::Mat& m : images) first.push_back(m.clone());
    }
    ++frames;
    progress.Advance();
  }
  progress.Finish();
  if (!error.empty()) throw CommandError{error};
  std::vector<std::string> names;
  for (const TakeCamera& c : take.cameras) names.push_back(c.name);
  const fs::path sheet_path = fs::path(opt.out) / "contact_sheet.png";
  const fs::path sheet_tmp = fs::path(opt.out) / "contact_sheet.tmp.png";
  if (!cv::imwrite(sheet_tmp.string(), ContactSheet(first, names)))
    throw CommandError{sheet_path.string() + ": cannot write"};
  fs::rename(sheet_tmp, sheet_path);
  summary["take"] = {{"cameras", take.cameras.size()},
                     {"frames_decoded", frames},
                     {"frame_count", take.frame_count},
                     {"width", take.cameras[0].width},
                     {"height", take.cameras[0].height},
                     {"rig_cameras", rig.cameras.size()}};
  summary["contact_sheet"] = sheet_path.filename().string();
  summary["total_s"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  WriteJsonAtomic(fs::path(opt.out) / "summary.json", summary);
  spdlog::info("demo: wrote {} and {}", (fs::path(opt.out) / "summary.json").string(),
               sheet_path.string());
}

}  // namespace

void RegisterDemoCommand(CLI::App& app) {
  auto opt = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand("demo", "Run every stage on the embedded fixtures");
  cmd->add_option("--fixtures", opt->fixtures, "Fixture folder (testdata/)")->capture_default_str();
  cmd->add_option("--out", opt->out, "Output folder")->required();
  cmd->callback([opt] { RunDemo(*opt); });
}

}  // namespace mvcap
