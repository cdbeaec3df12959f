#pragma once
/// Test support: the product's source files (.cc, .h of every module folder) whose text matches
/// a pattern, for tests that hold every reader to one checked entry point.

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace mvcap::testing {

/// Paths of the source files under the module folders beside `testdata_dir` (MVCAP_TESTDATA_DIR)
/// whose text matches `pattern`, except files named `allowed_file` (the entry point itself).
inline std::vector<std::string> SourcesMatching(const std::string& testdata_dir,
                                                const std::regex& pattern,
                                                const std::string& allowed_file) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(testdata_dir).parent_path();
  std::vector<std::string> matching;
  for (const char* module : {"apps", "calibration", "capture", "console", "core", "deform",
                             "export", "pipeline", "render", "studio", "texture", "tracking"}) {
    if (!fs::exists(root / module)) continue;
    for (const auto& entry : fs::recursive_directory_iterator(root / module)) {
      const std::string ext = entry.path().extension().string();
      if ((ext != ".cc" && ext != ".h") || entry.path().filename() == allowed_file) continue;
      std::ifstream in(entry.path());
      std::stringstream text;
      text << in.rdbuf();
      if (std::regex_search(text.str(), pattern)) matching.push_back(entry.path().string());
    }
  }
  return matching;
}

}  // namespace mvcap::testing
