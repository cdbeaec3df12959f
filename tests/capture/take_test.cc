#include "capture/take.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "capture/take_reader.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 160, kHeight = 120, kFrames = 12;

// A frame whose content encodes camera and frame index, so reads can be checked.
cv::Mat Frame(int camera, int frame) {
  cv::Mat img(kHeight, kWidth, CV_8UC3, cv::Scalar(40 * camera, 20, 200 - 10 * frame));
  cv::rectangle(img, cv::Rect(10 * frame % (kWidth - 20), 30, 20, 20), cv::Scalar(255, 255, 255),
                cv::FILLED);
  return img;
}

void WriteVideo(const fs::path& path, int camera, int frames) {
  cv::VideoWriter w(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                    25.0, cv::Size(kWidth, kHeight));
  ASSERT_TRUE(w.isOpened());
  for (int f = 0; f < frames; ++f) w.write(Frame(camera, f));
}

// A valid 3-camera take in a fresh folder.
Take MakeTake(const std::string& name, int cameras = 3) {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_take_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  Take take;
  take.dir = dir.string();
  take.source = "synthetic-studio";
  take.frame_count = kFrames;
  for (int c = 0; c < cameras; ++c) {
    TakeCamera cam;
    cam.name = "cam0" + std::to_string(c);
    cam.width = kWidth;
    cam.height = kHeight;
    cam.fps = 25;
    cam.video = cam.name + ".avi";
    cam.frames = kFrames;
    for (int f = 0; f < kFrames; ++f) cam.timestamps_ns.push_back(f * 40'000'000LL + c * 1000);
    WriteVideo(dir / cam.video, c, kFrames);
    take.cameras.push_back(cam);
  }
  std::string error;
  EXPECT_TRUE(WriteTakeMetadata(take, &error)) << error;
  return take;
}

TEST(Take, ReadsWhatWasWritten) {
  const Take written = MakeTake("ok");
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake(written.dir, ReadTakeOptions(), &take, &error)) << error;
  ASSERT_EQ(take.cameras.size(), 3u);
  EXPECT_EQ(take.frame_count, kFrames);
  for (size_t c = 0; c < 3; ++c) {
    EXPECT_EQ(take.cameras[c].width, kWidth);
    EXPECT_EQ(take.cameras[c].height, kHeight);
    EXPECT_EQ(take.cameras[c].timestamps_ns, written.cameras[c].timestamps_ns);
  }
  auto reader = TakeReader::Open(take, &error);
  ASSERT_NE(reader, nullptr) << error;
  std::vector<cv::Mat> images;
  int frames = 0;
  while (reader->Read(&images, &error)) {
    ASSERT_EQ(images.size(), 3u);
    for (int c = 0; c < 3; ++c) {
      // MJPEG is lossy: compare means within a few grey levels.
      const cv::Scalar got = cv::mean(images[c]);
      const cv::Scalar want = cv::mean(Frame(c, frames));
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], 3.0) << "cam " << c;
    }
    ++frames;
  }
  EXPECT_TRUE(error.empty()) << error;
  EXPECT_EQ(frames, kFrames);
  ASSERT_TRUE(reader->Seek(5, &error)) << error;
  ASSERT_TRUE(reader->Read(&images, &error));
  EXPECT_NEAR(cv::mean(images[1])[2], cv::mean(Frame(1, 5))[2], 3.0);
}

TEST(Take, MissingVideoNamesTheCamera) {
  const Take t = MakeTake("missing");
  fs::remove(fs::path(t.dir) / "cam01.avi");
  Take take;
  std::string error;
  EXPECT_FALSE(ReadTake(t.dir, ReadTakeOptions(), &take, &error));
  EXPECT_NE(error.find("cam01"), std::string::npos) << error;
  EXPECT_NE(error.find("missing"), std::string::npos) << error;
}

TEST(Take, TruncatedVideoIsDetected) {
  const Take t = MakeTake("truncated");
  const fs::path video = fs::path(t.dir) / "cam02.avi";
  fs::resize_file(video, fs::file_size(video) / 2);
  Take take;
  std::string error;
  EXPECT_FALSE(ReadTake(t.dir, ReadTakeOptions(), &take, &error));
  EXPECT_NE(error.find("cam02"), std::string::npos) << error;
}

TEST(Take, MismatchedFrameCountsAreRefused) {
  Take t = MakeTake("mismatch");
  // take.json claims more frames than one camera holds and nothing was counted as dropped.
  t.cameras[1].frames = kFrames - 2;
  t.cameras[1].timestamps_ns.resize(kFrames - 2);
  WriteVideo(fs::path(t.dir) / "cam01.avi", 1, kFrames - 2);
  std::string error;
  ASSERT_TRUE(WriteTakeMetadata(t, &error));
  Take take;
  EXPECT_FALSE(ReadTake(t.dir, ReadTakeOptions(), &take, &error));
  EXPECT_NE(error.find("cam01"), std::string::npos) << error;
  EXPECT_NE(error.find("mismatched"), std::string::npos) << error;
  // The same take is consistent when the missing frames were counted as dropped.
  t.cameras[1].dropped = 2;
  ASSERT_TRUE(WriteTakeMetadata(t, &error));
  EXPECT_TRUE(ReadTake(t.dir, ReadTakeOptions(), &take, &error)) << error;
}

TEST(Take, BrokenJsonIsRefused) {
  const Take t = MakeTake("broken_json");
  std::ofstream(fs::path(t.dir) / "take.json") << "{\"cameras\": [ {\"name\": ";
  Take take;
  std::string error;
  EXPECT_FALSE(ReadTake(t.dir, ReadTakeOptions(), &take, &error));
  EXPECT_NE(error.find("take.json"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);
}

TEST(Take, WrongTimestampCountIsRefused) {
  Take t = MakeTake("timestamps");
  t.cameras[0].timestamps_ns.pop_back();
  std::string error;
  ASSERT_TRUE(WriteTakeMetadata(t, &error));
  Take take;
  EXPECT_FALSE(ReadTake(t.dir, ReadTakeOptions(), &take, &error));
  EXPECT_NE(error.find("cam00"), std::string::npos) << error;
}

TEST(Take, BareVideoFolderLoadsWithFrameIndexTime) {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_take_test_bare_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (int c = 0; c < 2; ++c) WriteVideo(dir / ("cam0" + std::to_string(c) + ".avi"), c, kFrames);
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake(dir.string(), ReadTakeOptions(), &take, &error)) << error;
  ASSERT_EQ(take.cameras.size(), 2u);
  EXPECT_EQ(take.cameras[0].name, "cam00");
  EXPECT_EQ(take.frame_count, kFrames);
  EXPECT_EQ(take.clock, "frame-index");
  EXPECT_EQ(take.cameras[1].timestamps_ns[3], 3 * 40'000'000LL);
  // Mismatched counts in a bare folder are refused too.
  WriteVideo(dir / "cam01.avi", 1, kFrames - 3);
  EXPECT_FALSE(ReadTake(dir.string(), ReadTakeOptions(), &take, &error));
  EXPECT_NE(error.find("cam01"), std::string::npos) << error;
}

// caliscope's recordings: cam_<id>.mp4 plus one timestamps.csv of all cameras, rows
// "sync_index,cam_id,frame_index,frame_time" (seconds) in any order.
TEST(Take, BareFolderReadsCaliscopeTimestamps) {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_take_test_caliscope_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (int c = 0; c < 2; ++c) WriteVideo(dir / ("cam_" + std::to_string(c) + ".avi"), c, kFrames);
  {
    std::ofstream ts(dir / "timestamps.csv");
    ts << "sync_index,cam_id,frame_index,frame_time\n";
    for (int f = kFrames - 1; f >= 0; --f)
      for (int c = 0; c < 2; ++c)
        ts << 26 + f << "," << c << "," << 26 + f << "," << 100.0 + 0.1 * f + 0.003 * c << "\n";
  }
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake(dir.string(), ReadTakeOptions(), &take, &error)) << error;
  EXPECT_EQ(take.clock, "host-monotonic");
  ASSERT_EQ(take.cameras.size(), 2u);
  EXPECT_EQ(take.cameras[1].name, "cam_1");
  EXPECT_EQ(take.cameras[0].timestamps_ns[2], 100'200'000'000LL);
  EXPECT_EQ(take.cameras[1].timestamps_ns[2], 100'203'000'000LL);
  EXPECT_EQ(take.timestamps_layout, "caliscope sync_index,cam_id,frame_index,frame_time");
  // Too few rows for a camera's video: refused, naming the file and camera.
  {
    std::ofstream ts(dir / "timestamps.csv");
    ts << "sync_index,cam_id,frame_index,frame_time\n0,0,0,1.0\n0,1,0,1.0\n";
  }
  EXPECT_FALSE(ReadTake(dir.string(), ReadTakeOptions(), &take, &error));
  EXPECT_NE(error.find("timestamps.csv"), std::string::npos) << error;
  EXPECT_NE(error.find("cam_0"), std::string::npos) << error;
  fs::remove_all(dir);
}

// caliscope's older layout has no frame_index column ("sync_index,cam_id,frame_time"); the
// columns are found by name, and the take says which layout it read.
TEST(Take, BareFolderReadsOlderCaliscopeLayout) {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_take_test_caliscope_old_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (int c = 0; c < 2; ++c) WriteVideo(dir / ("cam_" + std::to_string(c) + ".avi"), c, kFrames);
  {
    std::ofstream ts(dir / "timestamps.csv");
    ts << "sync_index,cam_id,frame_time\r\n";
    for (int f = 0; f < kFrames; ++f)
      for (int c = 1; c >= 0; --c)
        ts << 3 + f << "," << c << "," << 7.5 + 0.2 * f + 0.004 * c << "\r\n";
  }
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake(dir.string(), ReadTakeOptions(), &take, &error)) << error;
  EXPECT_EQ(take.clock, "host-monotonic");
  EXPECT_EQ(take.timestamps_layout, "caliscope sync_index,cam_id,frame_time");
  ASSERT_EQ(take.cameras.size(), 2u);
  EXPECT_EQ(take.cameras[0].timestamps_ns[1], 7'700'000'000LL);
  EXPECT_EQ(take.cameras[1].timestamps_ns[1], 7'704'000'000LL);
  // A row with a missing cell is refused, naming the file and line.
  {
    std::ofstream ts(dir / "timestamps.csv");
    ts << "sync_index,cam_id,frame_time\n0,0,1.0\n0,1\n";
  }
  EXPECT_FALSE(ReadTake(dir.string(), ReadTakeOptions(), &take, &error));
  EXPECT_NE(error.find("timestamps.csv:3"), std::string::npos) << error;
  fs::remove_all(dir);
}

TEST(Take, MetadataRewriteLeavesNoTemporaryFiles) {
  const Take t = MakeTake("tmpfiles", 2);
  for (const auto& e : fs::recursive_directory_iterator(t.dir))
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
}

}  // namespace
}  // namespace mvcap

namespace mvcap {
namespace {

TEST(Take, ReadsTheEmbeddedFixtures) {
  // testdata/ is generated by `mvcap fixtures`: 8 cameras at 480x360 and 25 frames/s; the
  // calibration take is grey (mono8 MJPEG .mkv) without clean plates, the performance take
  // colour with them.
  for (const auto& [name, frames] : {std::pair<std::string, int>{"calibration", 120},
                                     std::pair<std::string, int>{"performance", 60}}) {
    Take take;
    std::string error;
    ASSERT_TRUE(
        ReadTake((fs::path(MVCAP_TESTDATA_DIR) / name).string(), ReadTakeOptions(), &take, &error))
        << error;
    EXPECT_EQ(take.frame_count, frames) << name;
    ASSERT_EQ(take.cameras.size(), 8u) << name;
    for (const TakeCamera& cam : take.cameras) {
      EXPECT_EQ(cam.width, 480);
      EXPECT_EQ(cam.height, 360);
      ASSERT_EQ(cam.timestamps_ns.size(), static_cast<size_t>(frames));
      for (int f = 1; f < frames; ++f)
        EXPECT_EQ(cam.timestamps_ns[f] - cam.timestamps_ns[f - 1], 40'000'000) << cam.name;
      EXPECT_EQ(cam.pixel_format, name == "calibration" ? "mono8" : "bgr8") << cam.name;
      EXPECT_EQ(ReadBackground(take, take.Find(cam.name)).empty(), name == "calibration")
          << cam.name;
    }
  }
}

}  // namespace
}  // namespace mvcap
