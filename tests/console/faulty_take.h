#pragma once
// Faulty copies of the fixture's performance take for the live view's tests: one camera's
// timestamps delayed (a skewed rig) or one camera's video removed during the replay (a camera
// that stops).

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace mvcap::testing {

/// How late the skewed camera's timestamps are, ns (a tenth of the 40 ms frame period: inside
/// the synchronizer's matching tolerance, far above its 1 ns resolution).
constexpr int64_t kLateCameraDelayNs = 4000000;

/// A fresh copy of testdata/performance in the temporary folder, named after `tag` and the pid.
inline std::filesystem::path CopyPerformanceTake(const std::string& tag) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_console_" + tag + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::copy(std::string(MVCAP_TESTDATA_DIR) + "/performance", dir, fs::copy_options::recursive);
  return dir;
}

/// Adds delay_ns to every timestamp of `camera` in take/timestamps/<camera>.csv.
inline void DelayTimestamps(const std::filesystem::path& take, const std::string& camera,
                            int64_t delay_ns) {
  const std::filesystem::path csv = take / "timestamps" / (camera + ".csv");
  std::ifstream in(csv);
  std::string header, line;
  std::getline(in, header);
  std::ostringstream out;
  out << header << "\n";
  while (std::getline(in, line)) {
    const size_t comma = line.find(',');
    if (comma == std::string::npos) continue;
    out << line.substr(0, comma) << "," << std::stoll(line.substr(comma + 1)) + delay_ns << "\n";
  }
  in.close();
  std::ofstream(csv, std::ios::trunc) << out.str();
}

/// Removes take/<camera>.avi, for a replay already started: the open file still plays to the
/// take's end, then the loop cannot reopen it and the camera stops (as an unplugged camera
/// does). A cut or corrupt video would be refused when the take is opened.
inline void RemoveVideo(const std::filesystem::path& take, const std::string& camera) {
  std::filesystem::remove(take / (camera + ".avi"));
}

}  // namespace mvcap::testing
