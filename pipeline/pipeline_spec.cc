#include "pipeline/pipeline_spec.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <set>
#include <sstream>

#include "core/yaml_file.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

const std::vector<std::string> kInputRoles = {"take", "rig", "template", "scan", "markers"};

/// A scalar node as text: strings as they are, integers without a decimal point, reals with
/// enough digits to read back the same double.
std::string ScalarText(const cv::FileNode& node) {
  if (node.isString()) return static_cast<std::string>(node);
  if (node.isInt()) return std::to_string(static_cast<int>(node));
  if (node.isReal()) {
    const double v = static_cast<double>(node);
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
  }
  return "";
}

std::string Resolve(const fs::path& base, const std::string& value) {
  if (value.empty()) return "";
  const fs::path p(value);
  return (p.is_absolute() ? p : base / p).lexically_normal().string();
}

/// Applies the keys of `node` (the file's top level or one `takes` entry) over `take`.
bool ApplyNode(const cv::FileNode& node, const fs::path& base, const std::string& where,
               TakeSpec* take, std::string* error) {
  if (!node["name"].empty()) take->name = ScalarText(node["name"]);
  if (!node["out"].empty()) take->out_dir = Resolve(base, ScalarText(node["out"]));
  for (const std::string& role : kInputRoles)
    if (!node[role].empty()) take->inputs[role] = Resolve(base, ScalarText(node[role]));
  if (!node["first_frame"].empty()) take->first_frame = static_cast<int>(node["first_frame"]);
  if (!node["frames"].empty()) take->frames = static_cast<int>(node["frames"]);
  const cv::FileNode stages = node["stages"];
  if (!stages.empty()) {
    std::vector<std::string> names;
    if (stages.isSeq()) {
      for (const cv::FileNode& s : stages) names.push_back(ScalarText(s));
    } else {
      std::stringstream ss(ScalarText(stages));
      std::string item;
      while (std::getline(ss, item, ','))
        if (!item.empty()) names.push_back(item);
    }
    std::vector<StageSpec> kept;
    for (const std::string& n : names) {
      const auto& known = PipelineStageNames();
      if (std::find(known.begin(), known.end(), n) == known.end()) {
        *error = where + ": stages: unknown stage '" + n + "' (track, animate, texture)";
        return false;
      }
      const StageSpec* old = take->Stage(n);
      kept.push_back(old ? *old : StageSpec{n, {}});
    }
    take->stages = kept;
  }
  for (StageSpec& stage : take->stages) {
    const cv::FileNode s = node[stage.name];
    if (s.empty()) continue;
    if (!s["chunk_frames"].empty()) stage.chunk_frames = static_cast<int>(s["chunk_frames"]);
    if (!s["overlap_frames"].empty()) stage.overlap_frames = static_cast<int>(s["overlap_frames"]);
    if (stage.chunk_frames < 0 || stage.overlap_frames < 0) {
      *error = where + ": " + stage.name + ": chunk_frames and overlap_frames must be >= 0";
      return false;
    }
    const cv::FileNode options = s["options"];
    if (!options.empty() && !options.isMap()) {
      *error = where + ": " + stage.name + ".options must be a map of option: value";
      return false;
    }
    for (const cv::FileNode& o : options) {
      const std::string key = o.name(), value = ScalarText(o);
      auto it = std::find_if(stage.options.begin(), stage.options.end(),
                             [&](const auto& kv) { return kv.first == key; });
      if (it != stage.options.end())
        it->second = value;
      else
        stage.options.emplace_back(key, value);
    }
  }
  return true;
}

bool CheckTake(const TakeSpec& take, const std::string& where, std::string* error) {
  const auto need = [&](const std::string& role, const std::string& why) {
    if (!take.Input(role).empty()) return true;
    *error = where + ": take '" + take.name + "' has no '" + role + "' (" + why + ")";
    return false;
  };
  if (take.stages.empty()) {
    *error = where + ": take '" + take.name + "' runs no stage (stages: [track, animate, texture])";
    return false;
  }
  if (take.out_dir.empty()) {
    *error = where + ": no 'out' folder";
    return false;
  }
  if (!need("take", "every stage reads it") || !need("rig", "track and texture need it"))
    return false;
  if (take.Stage("animate") && !need("scan", "animate deforms it")) return false;
  if (take.first_frame < 0 || take.frames < 0) {
    *error = where + ": take '" + take.name + "': first_frame and frames must be >= 0";
    return false;
  }
  return true;
}

}  // namespace

const std::vector<std::string>& PipelineStageNames() {
  static const std::vector<std::string> names = {"track", "animate", "texture"};
  return names;
}

bool StageSpec::Has(const std::string& option) const {
  for (const auto& [key, value] : options)
    if (key == option) return value != "false";
  return false;
}

const StageSpec* TakeSpec::Stage(const std::string& stage_name) const {
  for (const StageSpec& s : stages)
    if (s.name == stage_name) return &s;
  return nullptr;
}

std::string TakeSpec::Input(const std::string& role) const {
  const auto it = inputs.find(role);
  return it == inputs.end() ? "" : it->second;
}

bool ReadPipelineFile(const std::string& path, std::vector<TakeSpec>* takes, std::string* error) {
  takes->clear();
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot read the pipeline file";
    return false;
  }
  std::stringstream text;
  text << in.rdbuf();
  std::string yaml = text.str();
  int header_lines = 0;
  if (yaml.rfind("%YAML", 0) != 0) {
    yaml = "%YAML:1.0\n" + yaml;
    header_lines = 1;
  }
  cv::FileStorage fs_in;
  if (!OpenYamlText(yaml, path, &fs_in, error, header_lines)) return false;
  const fs::path base = fs::absolute(path).parent_path();
  TakeSpec defaults;
  defaults.name = fs::path(path).stem().string();
  for (const std::string& n : PipelineStageNames()) defaults.stages.push_back(StageSpec{n, {}});
  try {
    if (!ApplyNode(fs_in.root(), base, path, &defaults, error)) return false;
    const cv::FileNode list = fs_in["takes"];
    if (list.empty()) {
      takes->push_back(defaults);
    } else {
      if (!list.isSeq()) {
        *error = path + ": takes must be a list";
        return false;
      }
      int index = 0;
      for (const cv::FileNode& entry : list) {
        TakeSpec take = defaults;
        take.name = defaults.name + "_" + std::to_string(index++);
        if (!ApplyNode(entry, base, path, &take, error)) return false;
        takes->push_back(take);
      }
    }
  } catch (const cv::Exception& e) {
    *error = path + ": " + e.err;
    return false;
  }
  std::set<std::string> names;
  for (TakeSpec& take : *takes) {
    if (!names.insert(take.name).second) {
      *error = path + ": two takes are named '" + take.name + "'";
      return false;
    }
    if (take.name.find_first_of("/ \t") != std::string::npos) {
      *error = path + ": take name '" + take.name + "' must not contain '/' or spaces";
      return false;
    }
    take.out_dir = (fs::path(take.out_dir) / take.name).string();
    if (!CheckTake(take, path, error)) return false;
  }
  return true;
}

nlohmann::json TakeSpecToJson(const TakeSpec& take) {
  nlohmann::json stages = nlohmann::json::array();
  for (const StageSpec& s : take.stages) {
    nlohmann::json options = nlohmann::json::array();
    for (const auto& [k, v] : s.options) options.push_back({k, v});
    stages.push_back({{"name", s.name},
                      {"options", options},
                      {"chunk_frames", s.chunk_frames},
                      {"overlap_frames", s.overlap_frames}});
  }
  return {{"name", take.name},     {"out_dir", take.out_dir},
          {"inputs", take.inputs}, {"first_frame", take.first_frame},
          {"frames", take.frames}, {"stages", stages}};
}

TakeSpec TakeSpecFromJson(const nlohmann::json& j) {
  TakeSpec take;
  take.name = j.at("name").get<std::string>();
  take.out_dir = j.at("out_dir").get<std::string>();
  take.inputs = j.at("inputs").get<std::map<std::string, std::string>>();
  take.first_frame = j.at("first_frame").get<int>();
  take.frames = j.at("frames").get<int>();
  for (const nlohmann::json& s : j.at("stages")) {
    StageSpec stage;
    stage.name = s.at("name").get<std::string>();
    for (const nlohmann::json& kv : s.at("options"))
      stage.options.emplace_back(kv.at(0).get<std::string>(), kv.at(1).get<std::string>());
    stage.chunk_frames = s.at("chunk_frames").get<int>();
    stage.overlap_frames = s.at("overlap_frames").get<int>();
    take.stages.push_back(stage);
  }
  return take;
}

}  // namespace mvcap
