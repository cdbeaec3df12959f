#include "core/atomic_file.h"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace mvcap {
namespace {

std::string Reason(int err) { return std::strerror(err); }

// fsync of a folder makes a rename in it durable; file systems that cannot sync a folder
// (EINVAL) are not an error.
void SyncFolder(const std::string& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

std::string TemporaryPathFor(const std::string& path) {
  return path + ".tmp-" + std::to_string(::getpid());
}

std::string TemporaryPathKeepingExtension(const std::string& path) {
  return TemporaryPathFor(path) + std::filesystem::path(path).extension().string();
}

void DiscardTemporary(const std::string& tmp) {
  std::error_code ignored;
  std::filesystem::remove(tmp, ignored);
}

bool SyncFile(const std::string& path, std::string* error) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    *error = path + ": cannot write: " + Reason(errno);
    return false;
  }
  const int synced = ::fsync(fd);
  const int sync_errno = errno;
  const int closed = ::close(fd);
  if (synced != 0 && sync_errno != EINVAL && sync_errno != EROFS) {
    *error = path + ": cannot write: " + Reason(sync_errno);
    return false;
  }
  if (closed != 0) {
    *error = path + ": cannot write: " + Reason(errno);
    return false;
  }
  return true;
}

bool RenameIntoPlace(const std::string& tmp, const std::string& path, std::string* error) {
  std::error_code ignored;
  if (!SyncFile(tmp, error)) {
    *error = path + ": cannot write (" + *error + ")";
    std::filesystem::remove(tmp, ignored);
    return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ignored);
    *error = path + ": cannot rename into place: " + ec.message();
    return false;
  }
  SyncFolder(std::filesystem::path(path).parent_path().string());
  return true;
}

bool WriteFileAtomic(const std::string& path, std::string_view bytes, std::string* error) {
  const std::string tmp = TemporaryPathFor(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    *error = path + ": cannot write: " + Reason(errno);
    return false;
  }
  auto fail = [&](int err) {
    ::close(fd);
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    *error = path + ": cannot write: " + Reason(err);
    return false;
  };
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return fail(n < 0 ? errno : ENOSPC);
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 && errno != EINVAL) return fail(errno);
  if (::close(fd) != 0) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    *error = path + ": cannot write: " + Reason(errno);
    return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    *error = path + ": cannot rename into place: " + ec.message();
    return false;
  }
  SyncFolder(std::filesystem::path(path).parent_path().string());
  return true;
}

bool CheckNotFull(const std::string& dir, std::string* error, long long min_free_bytes) {
  struct statvfs st {};
  if (::statvfs(dir.empty() ? "." : dir.c_str(), &st) != 0) return true;  // nothing to judge
  // root may write into the blocks reserved for it, other users may not.
  const unsigned long long blocks = ::geteuid() == 0 ? st.f_bfree : st.f_bavail;
  const long long free_bytes = static_cast<long long>(blocks * st.f_frsize);
  if (free_bytes >= min_free_bytes) return true;
  *error = dir + ": the file system is full (" + std::to_string(free_bytes) +
           " bytes free after writing); the output may be truncated and is not used";
  return false;
}

}  // namespace mvcap
