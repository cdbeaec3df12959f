#include "console/served_folders.h"

#include <filesystem>
#include <system_error>

namespace mvcap {
namespace fs = std::filesystem;

namespace {

bool IsInside(const fs::path& folder, const fs::path& path) {
  auto f = folder.begin();
  auto p = path.begin();
  for (; f != folder.end(); ++f, ++p)
    if (p == path.end() || *f != *p) return false;
  return true;
}

bool HasParentComponent(const fs::path& relative) {
  for (const fs::path& part : relative)
    if (part == "..") return true;
  return false;
}

}  // namespace

int ServedFolders::Add(const std::string& dir, std::string* error) {
  std::error_code ec;
  const fs::path canonical = fs::canonical(dir, ec);
  if (ec || !fs::is_directory(canonical)) {
    if (error) *error = dir + ": not a folder";
    return -1;
  }
  folders_.push_back(canonical.string());
  return size() - 1;
}

std::string ServedFolders::Folder(int index) const {
  return index >= 0 && index < size() ? folders_[index] : std::string();
}

std::optional<std::string> ServedFolders::Resolve(int index, const std::string& relative) const {
  if (index < 0 || index >= size() || relative.empty()) return std::nullopt;
  const fs::path rel(relative);
  if (rel.is_absolute() || rel.has_root_name() || relative[0] == '/' || HasParentComponent(rel))
    return std::nullopt;
  std::error_code ec;
  const fs::path folder(folders_[index]);
  const fs::path resolved = fs::canonical(folder / rel, ec);
  if (ec || !IsInside(folder, resolved) || !fs::is_regular_file(resolved, ec)) return std::nullopt;
  return resolved.string();
}

}  // namespace mvcap
