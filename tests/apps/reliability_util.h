#pragma once
// Helpers of the reliability tests: run the mvcap binary with stdout and stderr apart, hash a
// whole output tree, kill a run at a chosen moment, and mount a small tmpfs (root only).

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace mvcap_test {

namespace fs = std::filesystem;

struct RunResult {
  int status = -1;       ///< exit status, or -1 when killed by a signal
  std::string out, err;  ///< stdout and stderr
  double seconds = 0;
  /// The non-empty lines of stderr.
  std::vector<std::string> ErrLines() const {
    std::vector<std::string> lines;
    std::stringstream ss(err);
    std::string l;
    while (std::getline(ss, l))
      if (!l.empty()) lines.push_back(l);
    return lines;
  }
};

inline std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// Starts the mvcap binary with `args` (stdout and stderr to the given files); returns its pid.
inline pid_t Spawn(const std::vector<std::string>& args, const fs::path& out, const fs::path& err) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(o, 1);
    ::dup2(e, 2);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(MVCAP_BINARY));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(MVCAP_BINARY, argv.data());
    ::_exit(127);
  }
  return pid;
}

inline int Wait(pid_t pid) {
  int s = 0;
  ::waitpid(pid, &s, 0);
  return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

/// Runs mvcap to the end.
inline RunResult Mvcap(const std::vector<std::string>& args, const fs::path& scratch) {
  const fs::path out = scratch / "run.stdout", err = scratch / "run.stderr";
  const auto t0 = std::chrono::steady_clock::now();
  RunResult r;
  r.status = Wait(Spawn(args, out, err));
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.out = ReadAll(out);
  r.err = ReadAll(err);
  return r;
}

/// Runs mvcap and SIGKILLs it after `kill_after_s` (if still running); true when it was killed.
inline bool MvcapKilled(const std::vector<std::string>& args, const fs::path& scratch,
                        double kill_after_s) {
  const pid_t pid = Spawn(args, scratch / "kill.stdout", scratch / "kill.stderr");
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(kill_after_s);
  for (;;) {
    int s = 0;
    if (::waitpid(pid, &s, WNOHANG) == pid) return false;
    if (std::chrono::steady_clock::now() >= end) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ::kill(pid, SIGKILL);
  Wait(pid);
  return true;
}

/// A template sequence in `dir`: `frames` copies of the fixture's template body
/// (testdata/bodies/template.ply) named 000000.ply, 000001.ply, ...
inline fs::path TemplateSequence(const fs::path& dir, int frames) {
  fs::create_directories(dir);
  for (int f = 0; f < frames; ++f) {
    char name[16];
    std::snprintf(name, sizeof(name), "%06d.ply", f);
    fs::copy_file(std::string(MVCAP_TESTDATA_DIR) + "/bodies/template.ply", dir / name,
                  fs::copy_options::overwrite_existing);
  }
  return dir;
}

/// 64-bit FNV-1a of a file's bytes.
inline uint64_t HashFile(const fs::path& p) {
  const std::string s = ReadAll(p);
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h ^ s.size();
}

/// Every file under `dir` (hidden ones too) -> its hash; folders as entries with hash 0.
inline std::map<std::string, uint64_t> HashTree(const fs::path& dir) {
  std::map<std::string, uint64_t> tree;
  if (!fs::exists(dir)) return tree;
  if (!fs::is_directory(dir)) {
    tree[""] = HashFile(dir);
    return tree;
  }
  for (const auto& e : fs::recursive_directory_iterator(dir))
    tree[fs::relative(e.path(), dir).string()] = e.is_regular_file() ? HashFile(e.path()) : 0;
  return tree;
}

/// Entries of `dir` whose name holds ".staging-" or ".tmp-" (left-over staging).
inline std::vector<std::string> StagingLeftovers(const fs::path& dir) {
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.find(".staging-") != std::string::npos || n.find(".tmp-") != std::string::npos)
      left.push_back(n);
  }
  return left;
}

/// A fresh scratch folder for one test.
inline fs::path Scratch(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("mvcap_rel_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// A tmpfs of `size_bytes` mounted at `dir` for the test's lifetime (root only).
class SmallDisk {
 public:
  SmallDisk(const fs::path& dir, long long size_bytes) : dir_(dir) {
    fs::create_directories(dir);
    const std::string opts = "size=" + std::to_string(size_bytes);
    mounted_ = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, opts.c_str()) == 0;
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return mounted_; }
  long long FreeBytes() const {
    struct statvfs st {};
    ::statvfs(dir_.c_str(), &st);
    return static_cast<long long>(st.f_bfree) * st.f_frsize;
  }
  /// Fills the disk until `leave_bytes` remain free.
  void FillLeaving(long long leave_bytes) {
    const long long fill = FreeBytes() - leave_bytes;
    if (fill <= 0) return;
    std::ofstream f(dir_ / "filler.bin", std::ios::binary);
    const std::string block(1 << 16, 'x');
    for (long long done = 0; done < fill; done += static_cast<long long>(block.size()))
      f.write(block.data(), std::min<long long>(block.size(), fill - done));
  }

 private:
  fs::path dir_;
  bool mounted_ = false;
};

#define MVCAP_SMALL_DISK_OR_SKIP(disk) \
  if (!(disk).mounted())               \
  GTEST_SKIP() << "cannot mount a tmpfs (needs root, as CI has): full-disk case not run"

/// The run failed with exactly one stderr line, `mvcap: error: ...`, that holds every `names`.
inline void ExpectOneErrorLine(const RunResult& r, int status,
                               const std::vector<std::string>& names) {
  EXPECT_EQ(r.status, status) << r.err << r.out;
  const std::vector<std::string> lines = r.ErrLines();
  ASSERT_EQ(lines.size(), 1u) << "stderr:\n" << r.err;
  EXPECT_EQ(lines[0].rfind("mvcap: error: ", 0), 0u) << lines[0];
  for (const std::string& n : names)
    EXPECT_NE(lines[0].find(n), std::string::npos) << n << " not in: " << lines[0];
}

}  // namespace mvcap_test
