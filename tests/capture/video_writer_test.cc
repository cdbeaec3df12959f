#include "capture/video_writer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/videoio.hpp>
#include <random>

#include "tests/capture/capture_test_util.h"

namespace mvcap {
namespace {

using testing::SyntheticImage;
using testing::TempDir;

constexpr int kWidth = 64;
constexpr int kHeight = 48;

void WriteVideo(const std::string& path, int frames, VideoCodec codec) {
  VideoWriterOptions options;
  options.codec = codec;
  std::string error;
  auto writer = VideoWriter::Open(path, kWidth, kHeight, "mono8", options, &error);
  ASSERT_TRUE(writer) << error;
  for (int i = 0; i < frames; ++i)
    ASSERT_TRUE(writer->Write(SyntheticImage(0, i, kWidth, kHeight, false), i * 40000000LL, &error))
        << error;
  EXPECT_EQ(writer->frames(), frames);
  ASSERT_TRUE(writer->Close(&error)) << error;
}

// Decodes with OpenCV (as TakeReader does) and checks each frame against the synthetic one.
int64_t DecodeAndCheck(const std::string& path) {
  cv::VideoCapture cap(path, cv::CAP_FFMPEG);
  if (!cap.isOpened()) return -1;
  cv::Mat bgr, gray;
  int64_t n = 0;
  while (cap.read(bgr) && !bgr.empty()) {
    cv::Mat channels[3];
    cv::split(bgr, channels);
    EXPECT_EQ(cv::norm(channels[0], SyntheticImage(0, n, kWidth, kHeight, false), cv::NORM_INF), 0)
        << path << " frame " << n;
    ++n;
  }
  return n;
}

}  // namespace

TEST(VideoWriter, CountsPacketsOfCompleteFile) {
  TempDir dir("vw_count");
  const std::string path = dir / "cam.mkv";
  WriteVideo(path, 25, VideoCodec::kFfv1);
  std::string error;
  EXPECT_EQ(CountVideoPackets(path, &error), 25) << error;
  EXPECT_EQ(DecodeAndCheck(path), 25);
}

// A file cut at any byte (kill -9 while writing) holds every frame whose bytes are complete:
// the packet count never exceeds what decodes, and decoding stops cleanly at the cut.
TEST(VideoWriter, FileCutAtAnyByteReadsUpToLastCompleteFrame) {
  TempDir dir("vw_cut");
  const std::string full = dir / "full.mkv";
  for (VideoCodec codec : {VideoCodec::kFfv1, VideoCodec::kRaw, VideoCodec::kFfvhuff}) {
    WriteVideo(full, 20, codec);
    std::ifstream in(full, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::mt19937 rng(11);
    std::uniform_int_distribution<size_t> cut(bytes.size() / 5, bytes.size() - 1);
    int64_t previous = -1;
    std::vector<size_t> cuts;
    for (int k = 0; k < 12; ++k) cuts.push_back(cut(rng));
    std::sort(cuts.begin(), cuts.end());
    for (size_t at : cuts) {
      const std::string path = dir / "cut.mkv";
      std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(at));
      std::string error;
      const int64_t packets = CountVideoPackets(path, &error);
      ASSERT_GE(packets, 0) << error;
      EXPECT_LE(packets, 20);
      EXPECT_GE(packets, previous) << "a longer prefix lost frames";
      previous = packets;
      const int64_t decoded = DecodeAndCheck(path);
      EXPECT_GE(decoded, packets - 1) << VideoCodecName(codec) << " cut at " << at;
      // Trimming to the counted packets gives a clean file with exactly that many frames.
      ASSERT_TRUE(TruncateVideo(path, packets, &error)) << error;
      EXPECT_EQ(CountVideoPackets(path, &error), packets);
      EXPECT_EQ(DecodeAndCheck(path), packets);
    }
  }
}

TEST(VideoWriter, RejectsWrongImage) {
  TempDir dir("vw_bad");
  std::string error;
  auto writer =
      VideoWriter::Open(dir / "x.mkv", kWidth, kHeight, "mono8", VideoWriterOptions{}, &error);
  ASSERT_TRUE(writer) << error;
  EXPECT_THROW(writer->Write(cv::Mat(10, 10, CV_8UC1), 0, &error), std::invalid_argument);
  EXPECT_THROW(writer->Write(cv::Mat(kHeight, kWidth, CV_8UC3), 0, &error), std::invalid_argument);
}

TEST(VideoWriter, FailsWithMessageOnUnwritablePath) {
  std::string error;
  auto writer = VideoWriter::Open("/nonexistent-dir/x.mkv", kWidth, kHeight, "mono8",
                                  VideoWriterOptions{}, &error);
  EXPECT_FALSE(writer);
  EXPECT_NE(error.find("/nonexistent-dir/x.mkv"), std::string::npos) << error;
}

// bit_exact: the same frames give the same bytes (the generated fixtures rely on it).
TEST(VideoWriter, BitExactOutputIsReproducible) {
  TempDir dir("vw_bitexact");
  auto write = [&](const std::string& name, VideoCodec codec) {
    VideoWriterOptions options;
    options.codec = codec;
    options.mjpeg_quality = 90;
    options.bit_exact = true;
    std::string error;
    auto writer = VideoWriter::Open(dir / name, kWidth, kHeight, "mono8", options, &error);
    EXPECT_TRUE(writer) << error;
    if (!writer) return std::string();
    for (int i = 0; i < 5; ++i)
      EXPECT_TRUE(
          writer->Write(SyntheticImage(0, i, kWidth, kHeight, false), i * 40000000LL, &error))
          << error;
    EXPECT_TRUE(writer->Close(&error)) << error;
    std::ifstream in(dir / name, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  for (VideoCodec codec : {VideoCodec::kMjpeg, VideoCodec::kFfv1}) {
    const std::string a = write("a.mkv", codec), b = write("b.mkv", codec);
    EXPECT_FALSE(a.empty());
    EXPECT_TRUE(a == b) << VideoCodecName(codec) << ": two bit-exact writes differ";
  }
}

TEST(VideoCodec, ParsesNames) {
  for (VideoCodec c :
       {VideoCodec::kFfv1, VideoCodec::kMjpeg, VideoCodec::kRaw, VideoCodec::kFfvhuff})
    EXPECT_EQ(ParseVideoCodec(VideoCodecName(c)), c);
  EXPECT_FALSE(ParseVideoCodec("h264"));
}

}  // namespace mvcap
