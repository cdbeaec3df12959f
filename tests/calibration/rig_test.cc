#include "calibration/rig.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>

namespace mvcap {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_rig_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

Rig MakeRig() {
  Rig rig;
  for (int i = 0; i < 3; ++i) {
    Camera cam;
    cam.name = "cam0" + std::to_string(i);
    cam.image_width = 640 + i;
    cam.image_height = 480;
    cam.K << 600 + i, 0, 320.5, 0, 601 + i, 240.25, 0, 0, 1;
    cam.dist = i == 2 ? std::vector<double>{-0.2, 0.05, 0.001, 0.002, 0.01, 0.1, 0.01, 0.001}
                      : std::vector<double>{-0.2, 0.05, 0.001, 0.002, 0.01};
    cam.cam_from_world = Rigid3d(
        Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * i + 0.1, Eigen::Vector3d(1, 2, 3).normalized())),
        Eigen::Vector3d(0.1 * i, -0.2, 3.5));
    rig.cameras.push_back(cam);
  }
  return rig;
}

TEST(Rig, RoundTripIsExact) {
  const fs::path dir = TempDir("roundtrip");
  const Rig rig = MakeRig();
  std::string error;
  ASSERT_TRUE(WriteRig((dir / "rig.yaml").string(), rig, &error)) << error;
  Rig back;
  ASSERT_TRUE(ReadRig((dir / "rig.yaml").string(), &back, &error)) << error;
  ASSERT_EQ(back.cameras.size(), rig.cameras.size());
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const Camera& a = rig.cameras[i];
    const Camera& b = back.cameras[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.image_width, b.image_width);
    EXPECT_EQ(a.image_height, b.image_height);
    // FileStorage writes doubles with 16 significant digits.
    EXPECT_LT((a.K - b.K).norm(), 1e-12);
    ASSERT_EQ(a.dist.size(), b.dist.size());
    for (size_t k = 0; k < a.dist.size(); ++k) EXPECT_NEAR(a.dist[k], b.dist[k], 1e-15);
    EXPECT_LT(RotationDifferenceDeg(a.cam_from_world, b.cam_from_world), 1e-9);
    EXPECT_LT((a.cam_from_world.translation - b.cam_from_world.translation).norm(), 1e-14);
  }
  // No temporary file is left behind.
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(Rig, ReadableByPlainFileStorage) {
  const fs::path dir = TempDir("filestorage");
  const Rig rig = MakeRig();
  std::string error;
  ASSERT_TRUE(WriteRig((dir / "rig.yaml").string(), rig, &error)) << error;
  // The layout other tools rely on: cameras[i].{name,image_width,image_height,K,dist,R,t}.
  cv::FileStorage fs((dir / "rig.yaml").string(), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  const cv::FileNode cams = fs["cameras"];
  ASSERT_TRUE(cams.isSeq());
  ASSERT_EQ(cams.size(), 3u);
  const cv::FileNode c0 = cams[0];
  EXPECT_EQ(static_cast<std::string>(c0["name"]), "cam00");
  EXPECT_EQ(static_cast<int>(c0["image_width"]), 640);
  EXPECT_EQ(static_cast<int>(c0["image_height"]), 480);
  cv::Mat K, dist, R, t;
  c0["K"] >> K;
  c0["dist"] >> dist;
  c0["R"] >> R;
  c0["t"] >> t;
  EXPECT_EQ(K.rows, 3);
  EXPECT_EQ(K.cols, 3);
  EXPECT_EQ(dist.rows, 1);
  EXPECT_EQ(dist.cols, 5);
  EXPECT_EQ(R.rows, 3);
  EXPECT_EQ(t.rows, 3);
  EXPECT_EQ(t.cols, 1);
  EXPECT_DOUBLE_EQ(K.at<double>(0, 0), 600);
  EXPECT_DOUBLE_EQ(t.at<double>(2), 3.5);
  EXPECT_EQ(cams[2]["dist"].mat().cols, 8);
}

TEST(Rig, BadFilesGiveOneLineErrors) {
  const fs::path dir = TempDir("bad");
  std::string error;
  Rig rig;
  EXPECT_FALSE(ReadRig((dir / "missing.yaml").string(), &rig, &error));
  EXPECT_NE(error.find("missing.yaml"), std::string::npos);

  const Rig good = MakeRig();
  ASSERT_TRUE(WriteRig((dir / "rig.yaml").string(), good, &error));
  std::ifstream in(dir / "rig.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Remove cam01's R matrix key: the error names the camera and the key.
  std::string broken = text;
  const size_t pos = broken.find("R:", broken.find("cam01"));
  broken.replace(pos, 2, "Q:");
  std::ofstream((dir / "noR.yaml").string()) << broken;
  EXPECT_FALSE(ReadRig((dir / "noR.yaml").string(), &rig, &error));
  EXPECT_NE(error.find("cam01"), std::string::npos) << error;
  EXPECT_NE(error.find("'R'"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);

  std::ofstream((dir / "garbage.yaml").string()) << "%YAML:1.0\n---\nfoo: [1, 2\n";
  EXPECT_FALSE(ReadRig((dir / "garbage.yaml").string(), &rig, &error));
  EXPECT_NE(error.find("garbage.yaml"), std::string::npos);
}

TEST(Rig, FailedWriteKeepsExistingFile) {
  const fs::path dir = TempDir("keep");
  std::string error;
  const Rig good = MakeRig();
  ASSERT_TRUE(WriteRig((dir / "rig.yaml").string(), good, &error));
  const auto size_before = fs::file_size(dir / "rig.yaml");
  Rig bad = good;
  bad.cameras[1].dist = {1.0, 2.0};  // malformed: a broken contract throws before writing
  EXPECT_THROW(WriteRig((dir / "rig.yaml").string(), bad, &error), std::invalid_argument);
  EXPECT_EQ(fs::file_size(dir / "rig.yaml"), size_before);
  // Writing into a folder that does not exist fails cleanly.
  EXPECT_FALSE(WriteRig((dir / "nope" / "rig.yaml").string(), good, &error));
}

}  // namespace
}  // namespace mvcap
