// SyntheticTakeWriter: a mono8 MJPEG .mkv take reads back through ReadTake / TakeReader, close to
// the grey of the given frames, and two writes give the same bytes.

#include "studio/take_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <string>

#include "capture/take_reader.h"
#include "studio/fixtures.h"
#include "studio/ring_rig.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 3;

// A smooth BGR frame (JPEG keeps it to a grey level or two) that changes with the frame.
cv::Mat TestFrame(int camera, int frame, int width, int height) {
  cv::Mat image(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c)
      image.at<cv::Vec3b>(r, c) = cv::Vec3b(static_cast<uint8_t>((c + 7 * frame) % 256),
                                            static_cast<uint8_t>((r + 11 * camera) % 256), 128);
  return image;
}

Rig SmallRig() {
  RingRigOptions o = FixtureOptions::DefaultRig();
  o.num_cameras = 2;
  o.image_width = 96;
  o.image_height = 64;
  return MakeRingRig(o);
}

// The calibration fixture's encoding: grey MJPEG in .mkv.
SyntheticTakeOptions Mono8Mkv() {
  SyntheticTakeOptions o = FixtureOptions::DefaultCalibrationTake();
  EXPECT_EQ(o.pixel_format, "mono8");
  EXPECT_EQ(o.container, SyntheticVideo::kMkv);
  return o;
}

void WriteTake(const fs::path& dir, const Rig& rig) {
  fs::create_directories(dir);
  std::string error;
  auto writer = SyntheticTakeWriter::Open(dir.string(), rig, Mono8Mkv(), &error);
  ASSERT_TRUE(writer) << error;
  for (int f = 0; f < kFrames; ++f) {
    std::vector<cv::Mat> images;
    for (size_t c = 0; c < rig.cameras.size(); ++c)
      images.push_back(TestFrame(static_cast<int>(c), f, rig.cameras[c].image_width,
                                 rig.cameras[c].image_height));
    writer->Add(images);
  }
  ASSERT_TRUE(writer->Finish(&error)) << error;
}

std::string Bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(SyntheticTakeWriter, Mono8MkvReadsBackAndIsReproducible) {
  const fs::path root =
      fs::temp_directory_path() / ("mvcap_take_writer_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const Rig rig = SmallRig();
  WriteTake(root / "a", rig);
  WriteTake(root / "b", rig);
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake((root / "a").string(), ReadTakeOptions(), &take, &error)) << error;
  ASSERT_EQ(take.cameras.size(), 2u);
  EXPECT_EQ(take.frame_count, kFrames);
  for (const TakeCamera& cam : take.cameras) {
    EXPECT_EQ(cam.pixel_format, "mono8");
    EXPECT_EQ(cam.video, cam.name + ".mkv");
    EXPECT_TRUE(Bytes(root / "a" / cam.video) == Bytes(root / "b" / cam.video)) << cam.video;
  }
  auto reader = TakeReader::Open(take, &error);
  ASSERT_TRUE(reader) << error;
  std::vector<cv::Mat> images;
  for (int f = 0; f < kFrames; ++f) {
    ASSERT_TRUE(reader->Read(&images, &error)) << error;
    for (size_t c = 0; c < images.size(); ++c) {
      cv::Mat grey, expected;
      cv::cvtColor(images[c], grey, cv::COLOR_BGR2GRAY);  // as the board detector does
      cv::cvtColor(TestFrame(static_cast<int>(c), f, rig.cameras[c].image_width,
                             rig.cameras[c].image_height),
                   expected, cv::COLOR_BGR2GRAY);
      EXPECT_LT(cv::norm(grey, expected, cv::NORM_L1) / grey.total(), 2.0)
          << "camera " << c << " frame " << f;
    }
  }
  fs::remove_all(root);
}

TEST(SyntheticTakeWriter, OptionsCheck) {
  SyntheticTakeOptions o;
  o.pixel_format = "mono8";  // the OpenCV AVI path writes colour only
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.container = SyntheticVideo::kMkv;
  EXPECT_NO_THROW(o.Check());
  o.pixel_format = "rgb8";
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
