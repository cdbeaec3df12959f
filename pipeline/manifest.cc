#include "pipeline/manifest.h"

#include <unistd.h>

#include <ctime>
#include <filesystem>
#include <fstream>

#include "core/atomic_file.h"

namespace fs = std::filesystem;

namespace mvcap {

const char* MvcapVersion() { return MVCAP_VERSION; }

std::string KeyDigest(const nlohmann::json& key) { return Sha256Hex(key.dump()); }

bool WriteManifest(const std::string& path, const StageManifest& m, std::string* error) {
  nlohmann::json outputs = nlohmann::json::array();
  for (const HashedFile& f : m.outputs)
    outputs.push_back({{"path", f.path}, {"size", f.size}, {"sha256", f.sha256}});
  const nlohmann::json j = {{"format", "mvcap-stage-manifest"},
                            {"version", 1},
                            {"stage", m.stage},
                            {"part", m.part},
                            {"mvcap_version", MvcapVersion()},
                            {"key", m.key},
                            {"key_digest", m.key_digest},
                            {"outputs", outputs},
                            {"outputs_digest", m.outputs_digest},
                            {"started", m.started},
                            {"seconds", m.seconds},
                            {"command", m.command},
                            {"extra", m.extra}};
  std::error_code ec;
  fs::create_directories(fs::path(path).parent_path(), ec);
  return WriteFileAtomic(path, j.dump(1) + "\n", error);
}

bool ReadManifest(const std::string& path, StageManifest* m, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path + ": no manifest";
    return false;
  }
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || j.value("format", "") != "mvcap-stage-manifest") {
    *error = path + ": not a stage manifest";
    return false;
  }
  try {
    m->stage = j.at("stage").get<std::string>();
    m->part = j.at("part").get<std::string>();
    m->key = j.at("key");
    m->key_digest = j.at("key_digest").get<std::string>();
    m->outputs.clear();
    for (const nlohmann::json& f : j.at("outputs"))
      m->outputs.push_back({f.at("path").get<std::string>(), f.at("size").get<uint64_t>(),
                            f.at("sha256").get<std::string>()});
    m->outputs_digest = j.at("outputs_digest").get<std::string>();
    m->started = j.value("started", "");
    m->seconds = j.value("seconds", 0.0);
    m->command = j.value("command", std::vector<std::string>{});
    m->extra = j.value("extra", nlohmann::json::object());
  } catch (const nlohmann::json::exception& e) {
    *error = path + ": broken stage manifest (" + e.what() + ")";
    return false;
  }
  return true;
}

bool OutputsPresent(const StageManifest& m, const std::string& dir, std::string* why) {
  for (const HashedFile& f : m.outputs) {
    std::error_code ec;
    const fs::path p = fs::path(dir) / f.path;
    const auto size = fs::file_size(p, ec);
    if (ec) {
      *why = p.string() + " is missing";
      return false;
    }
    if (size != f.size) {
      *why = p.string() + " changed size (" + std::to_string(size) + " bytes, the manifest says " +
             std::to_string(f.size) + ")";
      return false;
    }
  }
  return true;
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

}  // namespace mvcap
