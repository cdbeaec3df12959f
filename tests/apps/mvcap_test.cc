// The mvcap command end to end: the demo on the fixtures, and one-line errors on bad input.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/support/run_mvcap.h"

namespace {

namespace fs = std::filesystem;

using mvcap_test::LastLine;
using mvcap_test::Mvcap;
using mvcap_test::Result;

TEST(Demo, WritesSummaryAndContactSheet) {
  const fs::path out =
      fs::temp_directory_path() / ("mvcap_demo_test_" + std::to_string(::getpid()));
  fs::remove_all(out);
  // Tracking 12 frames keeps the test short; the stages are the same.
  const Result r = Mvcap("demo --out '" + out.string() + "' --track-frames 12");
  ASSERT_EQ(r.status, 0) << r.output;
  ASSERT_TRUE(fs::exists(out / "contact_sheet.png"));
  std::ifstream in(out / "summary.json");
  const nlohmann::json s = nlohmann::json::parse(in);
  EXPECT_EQ(s["take"]["cameras"], 8);
  EXPECT_EQ(s["take"]["frames_decoded"], 60);
  // The calibration stage ran and fits the rendered corners to well under a pixel (the
  // detection noise on the renders is about 0.05-0.1 px, plus MJPEG artefacts).
  EXPECT_GT(s["calibration"]["rms_px"].get<double>(), 0.0);
  EXPECT_LT(s["calibration"]["rms_px"].get<double>(), 0.5);
  EXPECT_NEAR(s["calibration"]["versus_truth"]["scale_to_truth"].get<double>(), 1.0, 0.01);
  // The calibration accuracy targets, as the summary judges them (calibration/fixture_calibration
  // checks the figures themselves). The rotation target (0.05 deg) is met on this fixture (0.040
  // deg by calibration/fixture_calibration) but not on every noise draw (up to 0.057 deg): reported
  // here, required there.
  const nlohmann::json& targets = s["calibration"]["versus_truth"]["targets"];
  EXPECT_TRUE(targets["focal_error_percent"]["met"].get<bool>()) << targets.dump();
  EXPECT_TRUE(targets["principal_point_error_px"]["met"].get<bool>()) << targets.dump();
  EXPECT_TRUE(targets["centre_error_mm"]["met"].get<bool>()) << targets.dump();
  EXPECT_TRUE(targets["rotation_error_deg"].contains("met")) << targets.dump();
  EXPECT_EQ(s["tracking"]["frames_compared"], 12);
  EXPECT_EQ(s["tracking"]["mean_iou"].size(), 8u);
  EXPECT_EQ(s["animation"]["frames"], 12);
  // The texture stage textured the tracked template and the true geometry, static and dynamic,
  // and measured the held-out cam07 against its ceiling and baseline.
  for (const char* geometry : {"tracked", "ground_truth"})
    for (const char* mode : {"static", "dynamic"}) {
      const nlohmann::json& t = s["texture"][geometry][mode];
      EXPECT_GT(t["coverage"].get<double>(), 0.9) << geometry << " " << mode;
      EXPECT_GT(t["held_out"]["textured"]["psnr_db"].get<double>(),
                t["held_out"]["baseline"]["psnr_db"].get<double>())
          << geometry << " " << mode;
      EXPECT_EQ(t["held_out"]["textured"]["frames"], 3);  // every 5th of 12 frames
    }
  fs::remove_all(out);
}

TEST(Command, BadInputGivesOneLineErrorAndExitOne) {
  const Result r = Mvcap(
      "calibrate --take /nonexistent/take --board /nonexistent/board.yaml "
      "--out /tmp/mvcap_never_written.yaml");
  EXPECT_EQ(r.status, 1) << r.output;
  const std::string line = LastLine(r.output);
  EXPECT_EQ(line.rfind("mvcap: error: ", 0), 0u) << line;
  EXPECT_NE(line.find("/nonexistent/"), std::string::npos) << line;
  EXPECT_FALSE(fs::exists("/tmp/mvcap_never_written.yaml"));
}

TEST(Command, TextureNamesAMissingMeshFolder) {
  const Result r = Mvcap("texture --take " + std::string(MVCAP_TESTDATA_DIR) +
                         "/performance --rig " + std::string(MVCAP_TESTDATA_DIR) +
                         "/rig.yaml --mesh-seq /nonexistent/meshes --out /tmp/mvcap_texture_never");
  EXPECT_EQ(r.status, 1) << r.output;
  const std::string line = LastLine(r.output);
  EXPECT_EQ(line.rfind("mvcap: error: ", 0), 0u) << line;
  EXPECT_NE(line.find("/nonexistent/meshes"), std::string::npos) << line;
  EXPECT_FALSE(fs::exists("/tmp/mvcap_texture_never/report.json"));
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// --silhouette-cache: a run that fills the cache, one that reads it back and one without it give
// the same atlas byte for byte (PNG is lossless); a cache of another take is refused by name.
TEST(Texture, SilhouetteCacheGivesTheSameAtlasAndRefusesAnotherTake) {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_silhouette_cache_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string testdata = MVCAP_TESTDATA_DIR;
  const std::string base = "texture --take " + testdata + "/performance --rig " + testdata +
                           "/rig.yaml --mesh " + testdata +
                           "/bodies/template.ply --frame 0 --atlas-size 256 --static";
  const fs::path cache = dir / "cache";
  const std::string cached = base + " --silhouette-cache '" + cache.string() + "'";
  Result r = Mvcap(base + " --out '" + (dir / "plain").string() + "'");
  ASSERT_EQ(r.status, 0) << r.output;
  r = Mvcap(cached + " --out '" + (dir / "filling").string() + "'");
  ASSERT_EQ(r.status, 0) << r.output;
  ASSERT_TRUE(fs::exists(cache / "cam00" / "000000.png"));
  ASSERT_TRUE(fs::exists(cache / "cam07" / "000000.png"));
  r = Mvcap(cached + " --out '" + (dir / "reading").string() + "'");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string atlas = ReadBytes(dir / "plain" / "textured.png");
  ASSERT_FALSE(atlas.empty());
  EXPECT_EQ(ReadBytes(dir / "filling" / "textured.png"), atlas);
  EXPECT_EQ(ReadBytes(dir / "reading" / "textured.png"), atlas);

  { std::ofstream(cache / "take.txt") << "/some/other/take\n"; }
  r = Mvcap(cached + " --out '" + (dir / "refused").string() + "'");
  EXPECT_EQ(r.status, 1) << r.output;
  const std::string line = LastLine(r.output);
  EXPECT_EQ(line.rfind("mvcap: error: --silhouette-cache " + cache.string(), 0), 0u) << line;
  EXPECT_NE(line.find("/some/other/take"), std::string::npos) << line;
  EXPECT_FALSE(fs::exists(dir / "refused"));
  fs::remove_all(dir);
}

TEST(Command, BadUsageExitsTwo) {
  EXPECT_EQ(Mvcap("calibrate --no-such-flag").status, 2);
  EXPECT_EQ(Mvcap("").status, 2);
}

TEST(Command, EverySubcommandHasHelp) {
  for (const char* cmd : {"demo", "fixtures", "board", "calibrate", "rig", "capture", "cameras",
                          "silhouettes", "track", "animate", "blender", "texture"}) {
    const Result r = Mvcap(std::string(cmd) + " --help");
    EXPECT_EQ(r.status, 0) << cmd << ": " << r.output;
    EXPECT_NE(r.output.find("Usage"), std::string::npos) << cmd;
  }
}

}  // namespace
