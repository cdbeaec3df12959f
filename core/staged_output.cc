#include "core/staged_output.h"

#include <fcntl.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <stdio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <stdexcept>

#include "core/atomic_file.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

bool ProcessRuns(long pid) {
  if (pid <= 0) return false;
  if (pid == ::getpid()) return true;
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

// The pid in a staging name (".X.staging-PID") or an older temporary name ("X.tmp-PID" with an
// optional extension), or -1.
long StagingPid(const std::string& name) {
  static const std::regex staging(R"(^\..+\.staging-(\d+)(\.[A-Za-z0-9]+)?$)");
  static const std::regex tmp(R"(^.+\.tmp-(\d+)(\.[A-Za-z0-9]+)?$)");
  std::smatch m;
  if (std::regex_match(name, m, staging) || std::regex_match(name, m, tmp)) {
    try {
      return std::stol(m[1]);
    } catch (const std::exception&) {
      return -1;
    }
  }
  return -1;
}

bool IsMvcapOutput(const fs::path& dir) {
  std::error_code ec;
  if (fs::is_empty(dir, ec)) return true;
  for (const char* name :
       {kOutputMarker, "report.json", "summary.json", "take.json", "MANIFEST.sha256"})
    if (fs::exists(dir / name, ec)) return true;
  return false;
}

std::string Parent(const std::string& target) {
  const fs::path p = fs::path(target).parent_path();
  return p.empty() ? "." : p.string();
}

}  // namespace

std::string StagingPathFor(const std::string& target) {
  fs::path t(target);
  if (t.filename().empty()) t = t.parent_path();  // a trailing '/'
  // The extension stays last: writers that choose the format by it (cv::imwrite) still can.
  return (t.parent_path() / ("." + t.stem().string() + ".staging-" + std::to_string(::getpid()) +
                             t.extension().string()))
      .string();
}

std::vector<std::string> RemoveStaleStaging(const std::string& dir) {
  std::vector<std::string> notes;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir.empty() ? "." : dir, ec)) {
    const long pid = StagingPid(e.path().filename().string());
    if (pid < 0 || ProcessRuns(pid)) continue;
    std::error_code rm;
    fs::remove_all(e.path(), rm);
    notes.push_back(rm ? e.path().string() + ": left by process " + std::to_string(pid) +
                             " (no longer running); cannot remove it: " + rm.message()
                       : "removed " + e.path().string() + ", left by process " +
                             std::to_string(pid) + " (no longer running)");
  }
  return notes;
}

bool SwapIntoPlace(const std::string& staged, const std::string& target, std::string* error) {
  std::error_code ec;
  const bool exists = fs::exists(fs::symlink_status(target, ec));
  if (!exists || fs::is_regular_file(fs::symlink_status(target, ec))) {
    fs::rename(staged, target, ec);
    if (ec) {
      *error = target + ": cannot rename " + staged + " into place: " + ec.message();
      return false;
    }
    return true;
  }
  if (::renameat2(AT_FDCWD, staged.c_str(), AT_FDCWD, target.c_str(), RENAME_EXCHANGE) != 0) {
    if (errno != EINVAL && errno != ENOSYS) {
      *error = target + ": cannot swap " + staged + " into place: " + std::strerror(errno);
      return false;
    }
    // No exchange on this file system: the old result aside, the new one in, the old one gone.
    const std::string aside = staged + ".old";
    fs::rename(target, aside, ec);
    if (ec) {
      *error = target + ": cannot move the old result aside: " + ec.message();
      return false;
    }
    fs::rename(staged, target, ec);
    if (ec) {
      std::error_code back;
      fs::rename(aside, target, back);
      *error = target + ": cannot rename " + staged + " into place: " + ec.message();
      return false;
    }
    fs::remove_all(aside, ec);
    return true;
  }
  fs::remove_all(staged, ec);  // the old result, now under the staging name
  if (ec) spdlog::warn("{}: cannot remove the replaced result: {}", staged, ec.message());
  return true;
}

bool CheckWritten(const std::string& path, std::string* error) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    for (auto it = fs::recursive_directory_iterator(path, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
      if (it->is_regular_file() && !SyncFile(it->path().string(), error)) return false;
    if (ec) {
      *error = path + ": cannot list: " + ec.message();
      return false;
    }
  } else if (!SyncFile(path, error)) {
    return false;
  }
  return CheckNotFull(path, error);
}

bool MayReplaceFolder(const std::string& target, std::string* error) {
  std::error_code ec;
  const fs::file_status st = fs::status(target, ec);
  if (fs::exists(st) && !fs::is_directory(st)) {
    *error = target + ": exists and is not a folder";
    return false;
  }
  if (fs::is_directory(st) && !IsMvcapOutput(target)) {
    *error = target + ": is not empty and not an mvcap output (no " + kOutputMarker +
             "); the output replaces the whole folder: choose an empty or new one";
    return false;
  }
  return true;
}

StagedFolder::StagedFolder(std::string target, std::string staging)
    : target_(std::move(target)), staging_(std::move(staging)) {}

std::unique_ptr<StagedFolder> StagedFolder::Begin(const std::string& target, std::string* error) {
  fs::path t(target);
  if (t.filename().empty()) t = t.parent_path();
  const std::string parent = Parent(t.string());
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) {
    *error = parent + ": cannot create the folder: " + ec.message();
    return nullptr;
  }
  for (const std::string& note : RemoveStaleStaging(parent)) spdlog::info("{}", note);
  if (!MayReplaceFolder(t.string(), error)) return nullptr;
  const std::string staging = StagingPathFor(t.string());
  fs::remove_all(staging, ec);
  fs::create_directory(staging, ec);
  if (ec) {
    *error = staging + ": cannot create the staging folder: " + ec.message();
    return nullptr;
  }
  return std::unique_ptr<StagedFolder>(new StagedFolder(t.string(), staging));
}

StagedFolder::~StagedFolder() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

std::string StagedFolder::InTermsOfTarget(std::string text) const {
  for (size_t pos = text.find(staging_); pos != std::string::npos;
       pos = text.find(staging_, pos + target_.size()))
    text.replace(pos, staging_.size(), target_);
  return text;
}

bool StagedFolder::Commit(std::string* error) {
  auto fail = [&] {
    std::error_code ec;
    fs::remove_all(staging_, ec);
    return false;
  };
  if (!WriteFileAtomic((fs::path(staging_) / kOutputMarker).string(), "mvcap output\n", error))
    return fail();
  if (!CheckWritten(staging_, error)) {
    *error = InTermsOfTarget(*error);
    return fail();
  }
  if (!SwapIntoPlace(staging_, target_, error)) return fail();
  committed_ = true;
  return true;
}

StagedFiles::~StagedFiles() {
  if (committed_) return;
  for (const auto& [target, staged] : entries_) {
    std::error_code ec;
    fs::remove_all(staged, ec);
  }
}

bool StagedFiles::Add(const std::string& target, std::string* staged, std::string* error) {
  for (const auto& [t, s] : entries_)
    if (t == target) {
      *staged = s;
      return true;
    }
  const std::string parent = Parent(target);
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) {
    *error = parent + ": cannot create the folder: " + ec.message();
    return false;
  }
  for (const std::string& note : RemoveStaleStaging(parent)) spdlog::info("{}", note);
  *staged = StagingPathFor(target);
  fs::remove_all(*staged, ec);
  entries_.emplace_back(target, *staged);
  return true;
}

std::string StagedFiles::Stage(const std::string& target) {
  std::string staged, error;
  if (!Add(target, &staged, &error)) throw std::runtime_error(error);
  return staged;
}

bool StagedFiles::Commit(std::string* error) {
  std::error_code ec;
  for (const auto& [target, staged] : entries_)
    if (fs::exists(staged, ec) && !CheckWritten(staged, error)) {
      for (size_t pos = error->find(staged); pos != std::string::npos; pos = error->find(staged))
        error->replace(pos, staged.size(), target);
      return false;
    }
  for (const auto& [target, staged] : entries_)
    if (fs::exists(staged, ec) && !SwapIntoPlace(staged, target, error)) return false;
  committed_ = true;
  return true;
}

}  // namespace mvcap
