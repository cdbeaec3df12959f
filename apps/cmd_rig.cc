// `mvcap rig convert --in A --out B [--from FMT] [--to FMT] [--image-size WxH]`: rig interchange.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "calibration/rig_convert.h"

namespace mvcap {
namespace {

RigFormat FormatFor(const std::string& path, const std::string& name, const char* what) {
  if (!name.empty()) {
    const auto f = ParseRigFormat(name);
    if (!f)
      throw CommandError{std::string(what) + ": unknown format '" + name +
                         "' (mvcap, easymocap, toml, qualisys)"};
    return *f;
  }
  const auto f = GuessRigFormat(path);
  if (!f) throw CommandError{path + ": cannot tell the rig format from the name; pass --" + what};
  return *f;
}

// Writes the rig through staged files: an EasyMocap folder's intri.yml and extri.yml are written
// into a staging folder first and each renamed into place only when both are complete (other
// files in the folder stay).
void WriteRigStaged(const std::string& out, RigFormat format, const Rig& rig) {
  namespace fs = std::filesystem;
  std::string error;
  StagedFiles staged;
  if (format != RigFormat::kEasyMocap) {
    if (!WriteRigAs(staged.Stage(out), format, rig, &error)) throw CommandError{error};
    CommitOutput(staged);
    return;
  }
  const std::string intri = staged.Stage((fs::path(out) / "intri.yml").string());
  const std::string extri = staged.Stage((fs::path(out) / "extri.yml").string());
  const std::string dir = StagingPathFor((fs::path(out) / "easymocap").string());
  struct RemoveDir {
    std::string path;
    ~RemoveDir() {
      std::error_code ec;
      fs::remove_all(path, ec);
    }
  } remove_dir{dir};
  if (!WriteRigAs(dir, format, rig, &error)) throw CommandError{error};
  std::error_code ec;
  fs::rename(fs::path(dir) / "intri.yml", intri, ec);
  if (!ec) fs::rename(fs::path(dir) / "extri.yml", extri, ec);
  if (ec) throw CommandError{out + ": cannot stage intri.yml / extri.yml: " + ec.message()};
  CommitOutput(staged);
}

}  // namespace

void RegisterRigCommand(CLI::App& app) {
  CLI::App* rig_cmd = app.add_subcommand("rig", "Rig files");
  rig_cmd->require_subcommand(1);
  auto in = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  auto from = std::make_shared<std::string>(), to = std::make_shared<std::string>();
  auto size = std::make_shared<std::string>();
  CLI::App* cmd = rig_cmd->add_subcommand("convert",
                                          "Convert between rig.yaml, EasyMocap intri/extri.yml, "
                                          "anipose/caliscope TOML, Qualisys .qca.txt");
  cmd->add_option("--in", *in,
                  "Input: rig.yaml, EasyMocap folder or intri.yml, camera_array.toml, .qca.txt")
      ->required();
  cmd->add_option("--out", *out, "Output: rig.yaml, EasyMocap folder, .toml")->required();
  cmd->add_option("--from", *from,
                  "Input format (mvcap, easymocap, toml, qualisys; default: from the name)");
  cmd->add_option("--to", *to, "Output format (mvcap, easymocap, toml; default: from the name)");
  cmd->add_option("--image-size", *size,
                  "WxH for inputs that do not store it (EasyMocap without H_/W_)");
  cmd->callback([=] {
    RigConvertOptions options;
    if (!size->empty() &&
        (std::sscanf(size->c_str(), "%dx%d", &options.image_width, &options.image_height) != 2 ||
         options.image_width <= 0 || options.image_height <= 0))
      UsageError("--image-size must be WxH, e.g. 1920x1080");
    const RigFormat fin = FormatFor(*in, *from, "from");
    const RigFormat fout = FormatFor(*out, *to, "to");
    if (fout == RigFormat::kQualisysQca)
      UsageError(*out + ": writing Qualisys .qca is not supported");
    RefuseOutputOverInputs({"--out", *out}, {{"--in", *in}});
    Rig rig;
    std::string error;
    if (!ReadRigAs(*in, fin, options, &rig, &error)) throw CommandError{error};
    WriteRigStaged(*out, fout, rig);
    spdlog::info("{} cameras: {} -> {}", rig.cameras.size(), *in, *out);
  });
}

}  // namespace mvcap
