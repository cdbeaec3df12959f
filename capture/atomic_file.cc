#include "capture/atomic_file.h"

#include <unistd.h>

#include <filesystem>

namespace mvcap {

std::string TemporaryPathFor(const std::string& path) {
  return path + ".tmp-" + std::to_string(::getpid());
}

bool RenameIntoPlace(const std::string& tmp, const std::string& path, std::string* error) {
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    *error = path + ": cannot rename into place: " + ec.message();
    return false;
  }
  return true;
}

}  // namespace mvcap
