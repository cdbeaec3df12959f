// Rig interchange: EasyMocap intri/extri.yml, anipose/caliscope TOML, Qualisys .qca.txt.

#include "calibration/rig_convert.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "tests/support/sequenced_draws.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;
const std::string kShared = MVCAP_SHARED_DATA_DIR;

Rig RandomRig(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Rig rig;
  for (int i = 0; i < n; ++i) {
    Camera c;
    c.name = "cam0" + std::to_string(i);
    c.image_width = 1280;
    c.image_height = 720;
    c.K << 900 + 50 * u(rng), 0, 640 + 5 * u(rng), 0, 905 + 50 * u(rng), 360 + 5 * u(rng), 0, 0, 1;
    c.dist = {0.1 * u(rng), 0.01 * u(rng), 0.001 * u(rng), 0.001 * u(rng), 0.001 * u(rng)};
    c.cam_from_world = Rigid3d(Eigen::Quaterniond::UnitRandom(),
                               DrawVector<3>([&] { return u(rng); }) + Eigen::Vector3d(0, 0, 3));
    rig.cameras.push_back(c);
  }
  return rig;
}

void ExpectSameRig(const Rig& a, const Rig& b, double tol) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (size_t i = 0; i < a.cameras.size(); ++i) {
    const Camera& x = a.cameras[i];
    const int j = b.Find(x.name);
    ASSERT_GE(j, 0) << x.name;
    const Camera& y = b.cameras[j];
    EXPECT_EQ(x.image_width, y.image_width);
    EXPECT_EQ(x.image_height, y.image_height);
    EXPECT_LT((x.K - y.K).norm(), tol) << x.name;
    ASSERT_EQ(x.dist.size(), y.dist.size());
    for (size_t k = 0; k < x.dist.size(); ++k) EXPECT_NEAR(x.dist[k], y.dist[k], tol);
    EXPECT_LT(RotationDifferenceDeg(x.cam_from_world, y.cam_from_world), 1e-6);
    EXPECT_LT((x.cam_from_world.translation - y.cam_from_world.translation).norm(), tol);
  }
}

std::string TempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / (name + "-" + std::to_string(::getpid()));
  fs::create_directories(p);
  return p.string();
}

TEST(RigConvert, EasyMocapRoundTrips) {
  const Rig rig = RandomRig(3, 1);
  const std::string dir = TempDir("easymocap");
  std::string error;
  ASSERT_TRUE(WriteRigAs(dir, RigFormat::kEasyMocap, rig, &error)) << error;
  EXPECT_TRUE(fs::exists(dir + "/intri.yml"));
  EXPECT_EQ(GuessRigFormat(dir + "/intri.yml"), RigFormat::kEasyMocap);
  Rig back;
  ASSERT_TRUE(ReadRigAs(dir, RigFormat::kEasyMocap, {}, &back, &error)) << error;
  ExpectSameRig(rig, back, 1e-9);
  fs::remove_all(dir);
}

TEST(RigConvert, TomlRoundTrips) {
  const Rig rig = RandomRig(4, 2);
  const std::string dir = TempDir("toml");
  const std::string path = dir + "/camera_array.toml";
  std::string error;
  ASSERT_TRUE(WriteRigAs(path, RigFormat::kCameraArrayToml, rig, &error)) << error;
  Rig back;
  ASSERT_TRUE(ReadRigAs(path, *GuessRigFormat(path), {}, &back, &error)) << error;
  ExpectSameRig(rig, back, 1e-9);
  fs::remove_all(dir);
}

TEST(RigConvert, ReadsCaliscopeCameraArray) {
  const std::string path = kShared + "/calibration/caliscope_charuco_4cam/camera_array.toml";
  if (!fs::exists(path)) GTEST_SKIP() << "no shared data at " << path;
  Rig rig;
  std::string error;
  ASSERT_TRUE(ReadRigAs(path, RigFormat::kCameraArrayToml, {}, &rig, &error)) << error;
  ASSERT_EQ(rig.cameras.size(), 4u);
  EXPECT_EQ(rig.cameras[0].name, "cam_0");
  EXPECT_NEAR(rig.cameras[0].fx(), 903.550124089999, 1e-9);
  EXPECT_EQ(rig.cameras[0].image_width, 1280);
  EXPECT_NEAR(rig.cameras[3].cam_from_world.translation.x(), -0.232559863408334, 1e-12);
}

TEST(RigConvert, QualisysMatchesPose2SimConversion) {
  const std::string qca = kShared + "/video/pose2sim_single/calibration/Calib.qca.txt";
  const std::string ref = kShared + "/video/pose2sim_single/reference_outputs/Calib_qualisys.toml";
  if (!fs::exists(qca)) GTEST_SKIP() << "no shared data at " << qca;
  Rig rig, p2s;
  std::string error;
  ASSERT_TRUE(ReadRigAs(qca, *GuessRigFormat(qca), {}, &rig, &error)) << error;
  ASSERT_TRUE(ReadRigAs(ref, RigFormat::kCameraArrayToml, {}, &p2s, &error)) << error;
  ASSERT_EQ(rig.cameras.size(), 4u);
  ASSERT_EQ(p2s.cameras.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    const Camera& a = rig.cameras[i];
    const Camera& b = p2s.cameras[i];
    EXPECT_EQ(a.image_width, 1088);
    EXPECT_EQ(a.image_height, 1920);
    // Pose2Sim's K and pose are the reference (its distortion is known to be divided by 64).
    EXPECT_NEAR(a.fx(), b.fx(), 1e-3) << a.name;
    EXPECT_NEAR(a.cx(), b.cx(), 1e-3) << a.name;
    EXPECT_NEAR(a.cy(), b.cy(), 1e-3) << a.name;
    EXPECT_LT(RotationDifferenceDeg(a.cam_from_world, b.cam_from_world), 1e-4) << a.name;
    EXPECT_LT((a.cam_from_world.translation - b.cam_from_world.translation).norm(), 1e-6) << a.name;
    EXPECT_NEAR(a.dist[0], b.dist[0] * 64, 1e-6) << a.name;
  }
}

TEST(RigConvert, BadInputNamesFileAndCamera) {
  const std::string dir = TempDir("badtoml");
  const std::string path = dir + "/bad.toml";
  {
    std::ofstream f(path);
    f << "[cam_7]\nsize = [640, 480]\nmatrix = [[500.0, 0.0, 320.0], [0.0, 500.0, 240.0]]\n";
  }
  Rig rig;
  std::string error;
  EXPECT_FALSE(ReadRigAs(path, RigFormat::kCameraArrayToml, {}, &rig, &error));
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_NE(error.find("cam_7"), std::string::npos) << error;
  EXPECT_FALSE(WriteRigAs(path, RigFormat::kQualisysQca, RandomRig(1, 3), &error));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcap
