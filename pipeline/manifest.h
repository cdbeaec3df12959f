#pragma once
/// Stage manifests: the last file a pipeline part writes, so its presence means the part's
/// outputs are complete. JSON (`OUT/manifests/<part>.json`, written to a temporary name and
/// renamed):
///
///     {"format": "mvcap-stage-manifest", "version": 1, "stage": "track", "part": "track.chunk001",
///      "mvcap_version": "0.1.0", "key": {...}, "key_digest": "<sha256 of key>",
///      "outputs": [{"path": "joints.csv", "size": 1234, "sha256": "..."}, ...],
///      "outputs_digest": "<sha256 over outputs>", "started": "2026-12-17T13:00:00Z",
///      "seconds": 12.3, "command": ["mvcap", "track", ...]}
///
/// `key` holds what the outputs were made from: the stage's command line (less --out), the
/// content hash of every input file, the outputs_digest of each upstream stage or chunk, the
/// frame range and the mvcap version. A part is up to date when its manifest's key_digest equals
/// the digest of the key it would have now and its outputs are on disk with their sizes.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipeline/content_hash.h"

namespace mvcap {

/// The mvcap version recorded in manifests.
const char* MvcapVersion();

struct StageManifest {
  std::string stage, part;
  nlohmann::json key;
  std::string key_digest;
  std::vector<HashedFile> outputs;
  std::string outputs_digest;
  std::string started;  ///< ISO 8601 UTC
  double seconds = 0;
  std::vector<std::string> command;
  nlohmann::json extra = nlohmann::json::object();  ///< per-stage figures (timings of chunks, ...)
};

/// The digest a key gets in a manifest (SHA-256 of its compact JSON).
std::string KeyDigest(const nlohmann::json& key);

/// Writes the manifest through `path`.tmp-<pid> and a rename. False with `error` on failure.
bool WriteManifest(const std::string& path, const StageManifest& manifest, std::string* error);

/// Reads a manifest. False with `error` when absent or malformed.
bool ReadManifest(const std::string& path, StageManifest* manifest, std::string* error);

/// True when every output of `manifest` exists under `dir` with its recorded size; otherwise
/// false with `why` naming the first missing or changed file.
bool OutputsPresent(const StageManifest& manifest, const std::string& dir, std::string* why);

/// The current UTC time as ISO 8601 ("2026-12-17T13:00:00Z").
std::string UtcNow();

}  // namespace mvcap
