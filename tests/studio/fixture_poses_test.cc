// ReadFixturePoses on the committed fixture, and its errors on malformed files.

#include "studio/fixture_poses.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "capture/take.h"
#include "deform/skinned_mesh.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;
const fs::path kFixtures = MVCAP_TESTDATA_DIR;

// poses.json holds unit quaternions printed with 17 significant digits: their norms are 1 to
// within a few units in the last place.
constexpr double kUnitNormTolerance = 1e-12;

TEST(FixturePoses, ReadsOnePosePerFrameOfTheTake) {
  std::vector<FixturePose> poses;
  std::string error;
  ASSERT_TRUE(
      ReadFixturePoses((kFixtures / "performance_gt" / "poses.json").string(), &poses, &error))
      << error;
  Take take;
  ASSERT_TRUE(ReadTake((kFixtures / "performance").string(), ReadTakeOptions(), &take, &error))
      << error;
  SkinnedMesh body;
  ASSERT_TRUE(ReadSkinnedMesh((kFixtures / "bodies" / "template.ply").string(),
                              (kFixtures / "bodies" / "template.json").string(), &body, &error))
      << error;
  ASSERT_EQ(static_cast<int64_t>(poses.size()), take.frame_count);
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(poses[i].frame, static_cast<int>(i));
    ASSERT_EQ(poses[i].pose.local_rotations.size(), body.skeleton.names.size()) << "frame " << i;
    for (const Eigen::Quaterniond& q : poses[i].pose.local_rotations)
      EXPECT_NEAR(q.norm(), 1.0, kUnitNormTolerance) << "frame " << i;
    EXPECT_TRUE(poses[i].pose.root_translation.allFinite());
  }
}

TEST(FixturePoses, MalformedFilesAreNamed) {
  const fs::path dir = fs::temp_directory_path() / "mvcap_fixture_poses_test";
  fs::create_directories(dir);
  const fs::path bad = dir / "poses.json";
  std::ofstream(bad) << R"({"frames": [{"frame": 0, "root_translation": [0, 1, 0],
                          "local_rotations_wxyz": [[1, 0, 0]]}]})";
  std::vector<FixturePose> poses;
  std::string error;
  EXPECT_FALSE(ReadFixturePoses(bad.string(), &poses, &error));
  EXPECT_EQ(error.rfind(bad.string() + ": ", 0), 0u) << error;
  EXPECT_NE(error.find("4 numbers"), std::string::npos) << error;
  EXPECT_TRUE(poses.empty());
  std::ofstream(bad) << R"({"frames": [{"frame": 0}]})";
  EXPECT_FALSE(ReadFixturePoses(bad.string(), &poses, &error));
  EXPECT_NE(error.find("root_translation"), std::string::npos) << error;
  const fs::path missing = dir / "missing.json";
  EXPECT_FALSE(ReadFixturePoses(missing.string(), &poses, &error));
  EXPECT_EQ(error.rfind(missing.string() + ": ", 0), 0u) << error;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcap
