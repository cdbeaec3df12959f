// `mvcap rig convert --in A --out B [--from FMT] [--to FMT] [--image-size WxH]`: rig interchange.

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>

#include "apps/commands.h"
#include "calibration/rig_convert.h"

namespace mvcap {
namespace {

RigFormat FormatFor(const std::string& path, const std::string& name, const char* what) {
  if (!name.empty()) {
    const auto f = ParseRigFormat(name);
    if (!f) throw CommandError{std::string(what) + ": unknown format '" + name +
                               "' (mvcap, easymocap, toml, qualisys)"};
    return *f;
  }
  const auto f = GuessRigFormat(path);
  if (!f) throw CommandError{path + ": cannot tell the rig format from the name; pass --" + what};
  return *f;
}

}  // namespace

void RegisterRigCommand(CLI::App& app) {
  CLI::App* rig_cmd = app.add_subcommand("rig", "Rig files");
  rig_cmd->require_subcommand(1);
  auto in = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  auto from = std::make_shared<std::string>(), to = std::make_shared<std::string>();
  auto size = std::make_shared<std::string>();
  CLI::App* cmd = rig_cmd->add_subcommand(
      "convert", "Convert between rig.yaml, EasyMocap intri/extri.yml, anipose/caliscope TOML, Qualisys .qca.txt");
  cmd->add_option("--in", *in, "Input: rig.yaml, EasyMocap folder or intri.yml, camera_array.toml, .qca.txt")->required();
  cmd->add_option("--out", *out, "Output: rig.yaml, EasyMocap folder, .toml")->required();
  cmd->add_option("--from", *from, "Input format (mvcap, easymocap, toml, qualisys; default: from the name)");
  cmd->add_option("--to", *to, "Output format (mvcap, easymocap, toml; default: from the name)");
  cmd->add_option("--image-size", *size, "WxH for inputs that do not store it (EasyMocap without H_/W_)");
  cmd->callback([=] {
    RigConvertOptions options;
    if (!size->empty() && std::sscanf(size->c_str(), "%dx%d", &options.image_width, &options.image_height) != 2)
      throw CommandError{"--image-size must be WxH, e.g. 1920x1080"};
    const RigFormat fin = FormatFor(*in, *from, "from");
    const RigFormat fout = FormatFor(*out, *to, "to");
    Rig rig;
    std::string error;
    if (!ReadRigAs(*in, fin, options, &rig, &error)) throw CommandError{error};
    const std::filesystem::path parent =
        fout == RigFormat::kEasyMocap ? std::filesystem::path(*out) : std::filesystem::path(*out).parent_path();
    std::error_code ec;
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    if (!WriteRigAs(*out, fout, rig, &error)) throw CommandError{error};
    spdlog::info("{} cameras: {} -> {}", rig.cameras.size(), *in, *out);
  });
}

}  // namespace mvcap
