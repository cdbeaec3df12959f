#pragma once
/// All-or-nothing outputs of a command (docs/conventions.md, "Outputs"). A command writes its
/// whole output into a hidden staging folder beside the target, `.<name>.staging-<pid>`, and
/// Commit() swaps it into place only when every file is complete: the target is then either the
/// whole old result or the whole new one, also when the run is killed at any moment. Staging
/// folders and files of runs that no longer exist (killed) are removed by the next run beside
/// the same target, and logged.

#include <memory>
#include <string>
#include <vector>

namespace mvcap {

/// The hidden file that marks a folder as an mvcap output (a folder a StagedFolder may replace).
inline constexpr const char* kOutputMarker = ".mvcap-output";

/// ".<stem>.staging-<pid><extension>" beside `target` (same folder, so renames are atomic; the
/// extension last, for writers that choose the format by it).
std::string StagingPathFor(const std::string& target);

/// Removes the staging folders and files (".X.staging-PID[.ext]", "X.tmp-PID[.ext]") in `dir` whose
/// process no longer runs; returns one line per entry removed (or kept because it could not be).
std::vector<std::string> RemoveStaleStaging(const std::string& dir);

/// Replaces `target` by `staged` atomically: a plain rename when there is no target, else an
/// exchange of the two names (renameat2 RENAME_EXCHANGE) after which the old result, now under
/// the staging name, is deleted. File systems without exchange get rename-aside-and-back.
bool SwapIntoPlace(const std::string& staged, const std::string& target, std::string* error);

/// Syncs every file under `path` (a file or a folder, recursively; SyncFile) and checks that
/// the file system it is on did not fill up (CheckNotFull). False with the first failure.
bool CheckWritten(const std::string& path, std::string* error);

/// False with a reason when the folder `target` may not be replaced whole: it is a file, or a
/// non-empty folder that is not an mvcap output (no kOutputMarker, and none of report.json,
/// summary.json, take.json, MANIFEST.sha256). A missing target may be written.
bool MayReplaceFolder(const std::string& target, std::string* error);

/// One output folder staged whole.
class StagedFolder {
 public:
  /// Starts staging `target`: removes stale staging entries beside it (logged), refuses a target
  /// MayReplaceFolder refuses, and creates the empty staging folder (and the target's parent).
  /// nullptr with `error` filled on failure.
  static std::unique_ptr<StagedFolder> Begin(const std::string& target, std::string* error);

  /// Removes the staging folder unless Commit() succeeded.
  ~StagedFolder();
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;

  /// The staging folder: write the whole output here.
  const std::string& path() const { return staging_; }
  /// The final folder.
  const std::string& target() const { return target_; }

  /// `text` (an error line) with the staging folder's path replaced by the target's, so errors
  /// name the files the user asked for.
  std::string InTermsOfTarget(std::string text) const;

  /// Checks the staged output (CheckWritten), marks it (kOutputMarker) and swaps it into place
  /// (SwapIntoPlace). On failure the target is untouched and the staging folder removed.
  bool Commit(std::string* error);

 private:
  StagedFolder(std::string target, std::string staging);
  std::string target_, staging_;
  bool committed_ = false;
};

/// Several output files (or folders) in different places, each staged beside its target and
/// renamed into place only after all are complete.
class StagedFiles {
 public:
  StagedFiles() = default;
  /// Removes every staged entry unless Commit() succeeded.
  ~StagedFiles();
  StagedFiles(const StagedFiles&) = delete;
  StagedFiles& operator=(const StagedFiles&) = delete;

  /// The staging name for the final `target` (StagingPathFor); creates the target's folder and
  /// removes stale staging entries in it. The caller writes the file (or folder) there. Adding
  /// the same target twice returns the same name.
  bool Add(const std::string& target, std::string* staged, std::string* error);

  /// Add() that throws std::runtime_error with the error line (for command code).
  std::string Stage(const std::string& target);

  /// Checks every staged entry that exists (CheckWritten), then swaps each into place in the
  /// order added; entries never written are skipped.
  bool Commit(std::string* error);

 private:
  std::vector<std::pair<std::string, std::string>> entries_;  // (target, staged)
  bool committed_ = false;
};

}  // namespace mvcap
