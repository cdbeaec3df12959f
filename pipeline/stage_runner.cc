#include "pipeline/stage_runner.h"

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <random>

#include "core/clock.h"
#include "pipeline/chunk_merge.h"
#include "pipeline/content_hash.h"
#include "pipeline/manifest.h"
#include "pipeline/subprocess.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

/// Content digests of input files and folders, cached per process by (path, size, mtime) of
/// every file: a batch checks each input once.
bool InputDigest(const std::string& path, std::string* digest, std::string* error) {
  static std::mutex mutex;
  static std::map<std::string, std::pair<std::string, std::string>>
      cache;  // path -> (stamp, digest)
  std::string stamp;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    for (auto it = fs::recursive_directory_iterator(path, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
      if (it->is_regular_file())
        stamp += it->path().string() + ":" + std::to_string(it->file_size()) + ":" +
                 std::to_string(it->last_write_time().time_since_epoch().count()) + ";";
  } else if (fs::is_regular_file(path, ec)) {
    stamp = std::to_string(fs::file_size(path)) + ":" +
            std::to_string(fs::last_write_time(path).time_since_epoch().count());
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    const auto it = cache.find(path);
    if (!stamp.empty() && it != cache.end() && it->second.first == stamp) {
      *digest = it->second.second;
      return true;
    }
  }
  std::vector<HashedFile> files;
  if (!HashTree(path, &files, error)) return false;
  *digest = DigestOf(files);
  std::lock_guard<std::mutex> lock(mutex);
  cache[path] = {stamp, *digest};
  return true;
}

/// A skinned-mesh JSON sidecar names its PLY beside it; both are inputs.
std::vector<std::string> WithSidecar(const std::string& path) {
  if (path.empty()) return {};
  const fs::path p(path);
  if (p.extension() == ".json") return {path, fs::path(path).replace_extension(".ply").string()};
  if (p.extension() == ".ply" && fs::exists(fs::path(path).replace_extension(".json")))
    return {path, fs::path(path).replace_extension(".json").string()};
  return {path};
}

/// The input files of a stage by role (hashed into its key).
std::map<std::string, std::vector<std::string>> StageInputs(const TakeSpec& take,
                                                            const std::string& planned_stage) {
  std::map<std::string, std::vector<std::string>> inputs;
  const std::string stage = PipelineStageOf(planned_stage);
  if (stage == "track" || stage == "texture") {
    inputs["take"] = {take.Input("take")};
    inputs["rig"] = {take.Input("rig")};
  }
  if (stage == "track" && !take.Input("template").empty())
    inputs["template"] = WithSidecar(take.Input("template"));
  if (stage == "animate") {
    inputs["scan"] = {take.Input("scan")};
    if (!take.Input("markers").empty()) inputs["markers"] = {take.Input("markers")};
    if (!take.Input("template").empty()) inputs["template"] = WithSidecar(take.Input("template"));
  }
  return inputs;
}

void AppendOptions(const StageSpec& spec, std::vector<std::string>* args) {
  for (const auto& [key, value] : spec.options) {
    if (value == "false") continue;
    args->push_back("--" + key);
    if (!value.empty() && value != "true") args->push_back(value);
  }
}

/// The file a track chunk leaves for the next (tracking/tracker_state_io.h).
constexpr const char* kTrackerStateFile = "tracker_state.json";

std::string TrackChunk0Dir(const TakeSpec& take, const StagePlan& plan) {
  return PartOutputDir(take, plan, 0);
}

/// Upstream manifests a part reads: (name, manifest path, output folder).
struct Upstream {
  std::string name, manifest, dir;
};

std::vector<Upstream> UpstreamOf(const TakeSpec& take, const StagePlan& plan, int part) {
  std::vector<Upstream> ups;
  for (const std::string& stage : plan.upstream)
    ups.push_back({stage, (fs::path(take.out_dir) / "manifests" / (stage + ".json")).string(),
                   StageOutputDir(take, stage)});
  if (part != kMergePart)
    for (int dep : plan.PartDependencies(part))
      ups.push_back({PartName(plan.stage, dep), PartManifestPath(take, plan, dep),
                     PartOutputDir(take, plan, dep)});
  return ups;
}

std::string StripErrorPrefix(const std::string& line) {
  const std::string prefix = "mvcap: error: ";
  return line.rfind(prefix, 0) == 0 ? line.substr(prefix.size()) : line;
}

std::string StagingDir(const TakeSpec& take, const StagePlan& plan, int part) {
  static std::mt19937_64 rng(std::random_device{}());
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  return (fs::path(take.out_dir) / ".staging" /
          (PartName(plan.stage, part) + "." + std::to_string(::getpid()) + "-" +
           std::to_string(rng() % 1000000)))
      .string();
}

/// Moves a finished staging folder onto the part's output folder: the old manifest goes first,
/// then the old outputs, then the rename. False with `error` on a filesystem failure.
bool Publish(const std::string& staging, const std::string& out_dir,
             const std::string& manifest_path, std::string* error) {
  std::error_code ec;
  fs::remove(manifest_path, ec);
  fs::remove_all(out_dir, ec);
  fs::create_directories(fs::path(out_dir).parent_path(), ec);
  fs::rename(staging, out_dir, ec);
  if (ec) *error = out_dir + ": cannot rename " + staging + " to it (" + ec.message() + ")";
  return !ec;
}

PartResult Failure(const TakeSpec& take, const StagePlan& plan, int part,
                   const std::string& reason) {
  PartResult r;
  r.outcome = PartOutcome::kFailed;
  r.message = "take " + take.name + ": " +
              (plan.chunked() ? PartName(plan.stage, part) : plan.stage) + ": " + reason;
  return r;
}

}  // namespace

std::string PartResult::BriefReport() const {
  switch (outcome) {
    case PartOutcome::kUpToDate:
      return "up to date";
    case PartOutcome::kDone:
      return "done in " + std::to_string(seconds) + " s";
    case PartOutcome::kFailed:
      return "FAILED: " + message;
  }
  return "";
}

bool StageArguments(const TakeSpec& take, const StagePlan& plan, int part,
                    std::vector<std::string>* args, std::string* error) {
  if (part == kMergePart && plan.stage != "texture")
    throw std::invalid_argument("StageArguments: a merge runs no subcommand (but texture's)");
  const StageSpec* spec = take.Stage(PipelineStageOf(plan.stage));
  if (!spec)
    throw std::invalid_argument("StageArguments: take " + take.name + " has no stage " +
                                plan.stage);
  const ChunkRange& range = plan.chunks.at(part == kMergePart ? 0 : part);
  const std::string track_dir = StageOutputDir(take, "track");
  *args = {plan.stage};
  if (plan.stage == "track") {
    *args = {"track", "--take", take.Input("take"), "--rig", take.Input("rig")};
    if (part > 0 && plan.adapted_template) {
      args->insert(
          args->end(),
          {"--template", (fs::path(TrackChunk0Dir(take, plan)) / "template_adapted.json").string(),
           "--no-adapt-shape"});
    } else if (!take.Input("template").empty()) {
      args->insert(args->end(), {"--template", take.Input("template")});
    }
    args->insert(args->end(), {"--first-frame", std::to_string(range.first), "--max-frames",
                               std::to_string(range.end - range.first)});
    if (plan.chained_chunks && part > 0)
      args->insert(args->end(),
                   {"--continue-from",
                    (fs::path(PartOutputDir(take, plan, part - 1)) / kTrackerStateFile).string()});
    if (plan.chained_chunks && part > 0 && spec->Has("hull-cut"))
      args->insert(args->end(),
                   {"--hull-box",
                    (fs::path(PartOutputDir(take, plan, part - 1)) / "hull_box.json").string()});
    if (plan.chained_chunks && part + 1 < static_cast<int>(plan.chunks.size()))
      args->insert(args->end(), {"--save-state-after", std::to_string(range.own_end - 1)});
  } else if (PipelineStageOf(plan.stage) == "animate") {
    const bool precompute = plan.stage == kAnimatePrecomputeStage;
    if (take.Input("scan").empty()) {
      *error = "take " + take.name + ": animate needs a scan";
      return false;
    }
    std::string skin = take.Input("template");
    if (fs::path(skin).extension() != ".json")
      skin = (fs::path(track_dir) / "template_adapted.json").string();
    *args = {"animate",
             "--scan",
             take.Input("scan"),
             "--template-seq",
             (fs::path(track_dir) / "template_mesh").string(),
             "--template-skin",
             skin};
    if (!take.Input("markers").empty())
      args->insert(args->end(), {"--markers", take.Input("markers")});
    const bool chunk = plan.chunked() || precompute;
    if (chunk || !spec->Has("format")) args->insert(args->end(), {"--format", "ply"});
    if (chunk && spec->Has("format")) {
      *error =
          "take " + take.name + ": animate: chunks write PLY frames; leave out the format option";
      return false;
    }
    if (chunk)
      args->insert(args->end(),
                   {"--frames", std::to_string(range.first) + ":" + std::to_string(range.end)});
    if (precompute) args->push_back("--precompute-only");
    if (plan.chunked())
      args->insert(args->end(),
                   {"--load-precompute", (fs::path(StageOutputDir(take, kAnimatePrecomputeStage)) /
                                          kStoredPrecomputeFile)
                                             .string()});
  } else {
    *args = {"texture",
             "--take",
             take.Input("take"),
             "--rig",
             take.Input("rig"),
             "--mesh-seq",
             (fs::path(track_dir) / "template_mesh").string()};
    const std::string corrections =
        (fs::path(StageOutputDir(take, kTextureCorrectionStage)) / kCorrectionsFile).string();
    if (plan.stage == kTextureCorrectionStage) args->push_back("--correction-only");
    if (plan.chunked()) args->insert(args->end(), {"--corrections", corrections});
    if (plan.chunked() && part != kMergePart)
      args->insert(args->end(), {"--colour-frames",
                                 std::to_string(range.first) + ":" + std::to_string(range.end)});
    if (plan.chunked() && part == kMergePart) {
      std::string dirs;
      for (int c = 0; c < static_cast<int>(plan.chunks.size()); ++c)
        dirs += (c ? "," : "") + PartOutputDir(take, plan, c);
      args->insert(args->end(), {"--fuse", dirs});
    }
  }
  AppendOptions(*spec, args);
  return true;
}

bool PartKey(const TakeSpec& take, const StagePlan& plan, int part, nlohmann::json* key,
             std::string* error) {
  nlohmann::json k = {{"stage", plan.stage},
                      {"part", PartName(plan.stage, part)},
                      {"mvcap_version", MvcapVersion()}};
  if (part == kMergePart) {
    nlohmann::json chunks = nlohmann::json::array();
    for (int c = 0; c < static_cast<int>(plan.chunks.size()); ++c) {
      StageManifest m;
      if (!ReadManifest(PartManifestPath(take, plan, c), &m, error)) {
        *error = PartName(plan.stage, c) + " is not done (" + *error + ")";
        return false;
      }
      chunks.push_back({{"first", plan.chunks[c].first},
                        {"end", plan.chunks[c].end},
                        {"own_first", plan.chunks[c].own_first},
                        {"own_end", plan.chunks[c].own_end},
                        {"key_digest", m.key_digest},
                        {"outputs_digest", m.outputs_digest}});
    }
    k["chunks"] = chunks;
    *key = k;
    return true;
  }
  std::vector<std::string> args;
  if (!StageArguments(take, plan, part, &args, error)) return false;
  k["command"] = args;
  k["frames"] = {plan.chunks.at(part).first, plan.chunks.at(part).end};
  nlohmann::json inputs = nlohmann::json::object();
  for (const auto& [role, paths] : StageInputs(take, plan.stage))
    for (const std::string& p : paths) {
      std::string digest;
      if (!InputDigest(p, &digest, error)) return false;
      inputs[role].push_back({{"path", p}, {"sha256", digest}});
    }
  k["inputs"] = inputs;
  nlohmann::json upstream = nlohmann::json::object();
  for (const Upstream& u : UpstreamOf(take, plan, part)) {
    StageManifest m;
    if (!ReadManifest(u.manifest, &m, error)) {
      *error = plan.stage + " needs " + u.name + ", which is not done (" + *error + ")";
      return false;
    }
    upstream[u.name] = m.outputs_digest;
  }
  k["upstream"] = upstream;
  *key = k;
  return true;
}

bool PartUpToDate(const TakeSpec& take, const StagePlan& plan, int part, std::string* why) {
  StageManifest m;
  if (!ReadManifest(PartManifestPath(take, plan, part), &m, why)) return false;
  nlohmann::json key;
  if (!PartKey(take, plan, part, &key, why)) return false;
  if (KeyDigest(key) != m.key_digest) {
    *why = "its inputs, options or upstream outputs changed";
    return false;
  }
  return OutputsPresent(m, PartOutputDir(take, plan, part), why);
}

PartResult RunPart(const TakeSpec& take, const StagePlan& plan, int part,
                   const PartRunOptions& options) {
  std::string error, why;
  nlohmann::json key;
  if (!PartKey(take, plan, part, &key, &error)) return Failure(take, plan, part, error);
  const std::string manifest_path = PartManifestPath(take, plan, part);
  const std::string out_dir = PartOutputDir(take, plan, part);
  if (!options.force && PartUpToDate(take, plan, part, &why)) {
    PartResult r;
    r.outcome = PartOutcome::kUpToDate;
    return r;
  }
  StageManifest manifest;
  manifest.stage = plan.stage;
  manifest.part = PartName(plan.stage, part);
  manifest.key = key;
  manifest.key_digest = KeyDigest(key);
  manifest.started = UtcNow();
  const auto start = SteadyClock::now();
  const std::string staging = StagingDir(take, plan, part);
  std::error_code ec;
  fs::remove_all(staging, ec);
  fs::create_directories(fs::path(staging).parent_path(), ec);
  const std::string log = PartLogPath(take, plan, part);
  if (part == kMergePart && plan.stage != "texture") {
    std::vector<std::string> dirs;
    for (int c = 0; c < static_cast<int>(plan.chunks.size()); ++c)
      dirs.push_back(PartOutputDir(take, plan, c));
    const bool ok = plan.stage == "track" ? MergeTrackChunks(dirs, plan.chunks, staging, &error)
                                          : MergeAnimateChunks(dirs, plan.chunks, staging, &error);
    if (!ok) {
      fs::remove_all(staging, ec);
      return Failure(take, plan, part, error);
    }
    manifest.command = {"merge"};
  } else {
    std::vector<std::string> args;
    if (!StageArguments(take, plan, part, &args, &error)) return Failure(take, plan, part, error);
    const std::string exe = options.mvcap_exe.empty() ? SelfExecutable() : options.mvcap_exe;
    args.insert(args.begin(), exe);
    args.insert(args.end(), {"--out", staging});
    {
      std::ofstream header(log, std::ios::app);
      header << "== " << UtcNow() << " " << manifest.part << ":";
      for (const std::string& a : args) header << " " << a;
      header << "\n";
    }
    SubprocessResult sub;
    if (!RunSubprocess(args, log, &sub, &error)) {
      fs::remove_all(staging, ec);
      return Failure(take, plan, part, error);
    }
    if (!sub.ok()) {
      fs::remove_all(staging, ec);
      const std::string last = StripErrorPrefix(LastLogLine(log));
      return Failure(
          take, plan, part,
          (last.empty() ? "" : last + " ") + "(" + sub.Describe() + "; log " + log + ")");
    }
    manifest.command = std::vector<std::string>(args.begin() + 1, args.end() - 2);
  }
  if (!Publish(staging, out_dir, manifest_path, &error)) return Failure(take, plan, part, error);
  if (!HashTree(out_dir, &manifest.outputs, &error)) return Failure(take, plan, part, error);
  manifest.outputs_digest = DigestOf(manifest.outputs);
  manifest.seconds = Seconds(start);
  if (!WriteManifest(manifest_path, manifest, &error)) return Failure(take, plan, part, error);
  PartResult r;
  r.outcome = PartOutcome::kDone;
  r.seconds = manifest.seconds;
  r.message = why;
  return r;
}

}  // namespace mvcap
