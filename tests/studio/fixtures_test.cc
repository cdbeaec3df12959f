// The committed fixtures in testdata/ match their sha256 manifest, and `mvcap fixtures`
// regenerates them bit-for-bit (the latter is labelled slow).

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;

std::map<std::string, std::string> ReadManifest(const fs::path& path) {
  std::map<std::string, std::string> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.size() < 67) continue;
    out[line.substr(66)] = line.substr(0, 64);  // "<64 hex>  <path>"
  }
  return out;
}

std::string RunShell(const std::string& cmd, int* status) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  while (p && fgets(buf, sizeof(buf), p)) out += buf;
  *status = p ? pclose(p) : -1;
  return out;
}

TEST(Fixtures, MatchTheirManifest) {
  const fs::path dir = MVCAP_TESTDATA_DIR;
  ASSERT_TRUE(fs::exists(dir / "MANIFEST.sha256")) << "testdata/MANIFEST.sha256 is missing";
  const auto manifest = ReadManifest(dir / "MANIFEST.sha256");
  ASSERT_GT(manifest.size(), 10u);
  // Every file in testdata/ (but the manifest itself) is listed, and vice versa.
  size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), dir).string();
    if (rel == "MANIFEST.sha256") continue;
    ++files;
    EXPECT_TRUE(manifest.count(rel)) << rel << " is not in the manifest";
  }
  EXPECT_EQ(files, manifest.size());
  int status = 0;
  const std::string out =
      RunShell("cd '" + dir.string() + "' && sha256sum --quiet -c MANIFEST.sha256 2>&1", &status);
  EXPECT_EQ(status, 0) << out;
  uintmax_t bytes = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) bytes += e.file_size();
  // The design card's budget for the committed fixtures.
  EXPECT_LE(bytes, 30u * 1024 * 1024);
}

TEST(Fixtures, RegenerateBitForBit) {
  const fs::path out =
      fs::temp_directory_path() / ("mvcap_fixtures_regen_" + std::to_string(::getpid()));
  fs::remove_all(out);
  int status = 0;
  const std::string log = RunShell(
      std::string("'") + MVCAP_BINARY + "' fixtures --out '" + out.string() + "' 2>&1", &status);
  ASSERT_EQ(status, 0) << log;
  const auto committed = ReadManifest(fs::path(MVCAP_TESTDATA_DIR) / "MANIFEST.sha256");
  const auto regenerated = ReadManifest(out / "MANIFEST.sha256");
  EXPECT_EQ(committed.size(), regenerated.size());
  for (const auto& [path, hash] : committed) {
    auto it = regenerated.find(path);
    ASSERT_NE(it, regenerated.end()) << path << " was not regenerated";
    EXPECT_EQ(it->second, hash) << path << " differs from the committed fixture";
  }
  const std::string check =
      RunShell("cd '" + out.string() + "' && sha256sum --quiet -c MANIFEST.sha256 2>&1", &status);
  EXPECT_EQ(status, 0) << check;
  fs::remove_all(out);
}

}  // namespace
