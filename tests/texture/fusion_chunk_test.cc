// The files of texturing in chunks (texture/fusion_chunk.h): colours.bin and corrections.json
// round-trip exactly, and foreign, truncated, corrupted or mismatched files are refused with one
// line; a fusion of chunks fuses exactly as one StaticFusion of all frames.

#include "texture/fusion_chunk.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "texture/static_fusion.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

fs::path TempDir() {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_fusion_chunk_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// A frame of random colours and weights (a quarter of the texels unseen), seeded.
FrameColours RandomFrame(int n, std::mt19937* rng) {
  std::uniform_real_distribution<float> colour(0, 255), weight(0, 4);
  FrameColours f;
  f.bgr.resize(n);
  f.weight.resize(n);
  f.seen.resize(n);
  for (int i = 0; i < n; ++i) {
    // One draw per statement, the last channel first (the order gcc gave the constructor's
    // arguments, which C++ leaves open).
    const float r = colour(*rng);
    const float g = colour(*rng);
    const float b = colour(*rng);
    f.bgr[i] = Eigen::Vector3f(b, g, r);
    f.seen[i] = (*rng)() % 4 != 0;
    f.weight[i] = f.seen[i] ? weight(*rng) : 0.0f;
  }
  return f;
}

std::string Bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(FusionChunk, ChunksFuseExactlyAsOneFusionAndBadFilesAreRefused) {
  const fs::path dir = TempDir();
  constexpr int kTexels = 500, kFrames = 6;
  std::mt19937 rng(7);
  std::vector<FrameColours> frames;
  for (int k = 0; k < kFrames; ++k) frames.push_back(RandomFrame(kTexels, &rng));
  StaticFusion whole(kTexels), first(kTexels), second(kTexels);
  for (int k = 0; k < kFrames; ++k) {
    whole.Add(frames[k]);
    (k < 4 ? first : second).Add(frames[k]);
  }
  // Each half as a chunk file, read back and fused.
  std::string error;
  StaticFusion fused(kTexels);
  int frame = 0;
  for (const StaticFusion* part : {&first, &second}) {
    FusionChunk chunk;
    chunk.seen = part->seen();
    for (int k = 0; k < part->frames(); ++k) {
      chunk.frames.push_back(frame++);
      chunk.colours.push_back(part->quantised_frame(k));
    }
    const std::string path = (dir / "colours.bin").string();
    ASSERT_TRUE(WriteFusionChunk(path, chunk, &error)) << error;
    FusionChunk read;
    ASSERT_TRUE(ReadFusionChunk(path, kTexels, &read, &error)) << error;
    EXPECT_EQ(read.frames, chunk.frames);
    for (const std::vector<cv::Vec4b>& f : read.colours) fused.AddQuantised(f, read.seen);
  }
  std::vector<Eigen::Vector3f> bgr_whole, bgr_fused;
  std::vector<float> w_whole, w_fused;
  whole.Fuse(StaticFusionOptions{}, &bgr_whole, &w_whole, 2);
  fused.Fuse(StaticFusionOptions{}, &bgr_fused, &w_fused, 2);
  EXPECT_EQ(bgr_fused, bgr_whole) << "bit-identical";
  EXPECT_EQ(w_fused, w_whole);
  EXPECT_EQ(fused.seen(), whole.seen());

  // Refusals, each one line naming the file.
  const std::string good = Bytes(dir / "colours.bin");
  FusionChunk read;
  EXPECT_FALSE(ReadFusionChunk((dir / "colours.bin").string(), kTexels + 1, &read, &error));
  EXPECT_NE(error.find("another atlas"), std::string::npos) << error;
  std::string corrupted = good;
  corrupted[good.size() / 2] ^= 0x01;
  std::ofstream(dir / "corrupted.bin", std::ios::binary) << corrupted;
  EXPECT_FALSE(ReadFusionChunk((dir / "corrupted.bin").string(), kTexels, &read, &error));
  EXPECT_NE(error.find("corrupted"), std::string::npos) << error;
  std::ofstream(dir / "truncated.bin", std::ios::binary) << good.substr(0, good.size() - 100);
  EXPECT_FALSE(ReadFusionChunk((dir / "truncated.bin").string(), kTexels, &read, &error));
  EXPECT_NE(error.find("truncated"), std::string::npos) << error;
  std::ofstream(dir / "foreign.bin", std::ios::binary) << "MVCAPHB" << std::string(100, '\0');
  EXPECT_FALSE(ReadFusionChunk((dir / "foreign.bin").string(), kTexels, &read, &error));
  EXPECT_NE(error.find("not an mvcap colours.bin"), std::string::npos) << error;
  EXPECT_NE(error.find("foreign.bin"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);
  fs::remove_all(dir);
}

TEST(FusionChunk, CorrectionsRoundTripExactlyAndBelongToTheirCameras) {
  const fs::path dir = TempDir();
  std::vector<ColourCorrection> corrections(2);
  corrections[0].gain = Eigen::Vector3f(1.0f / 3, 0.9876543f, 1.1f);
  corrections[1].offset = Eigen::Vector3f(-2.718281f, 0.1f, 3.3333333f);
  ColourCorrectionSummary summary;
  summary.points = 1234;
  summary.rms_before = 10.0 / 3;
  summary.rms_after = 1.0 / 7;
  std::string error;
  const std::string path = (dir / "corrections.json").string();
  ASSERT_TRUE(WriteColourCorrections(path, {"cam00", "cam02"}, corrections, summary, &error))
      << error;
  std::vector<ColourCorrection> read;
  ColourCorrectionSummary read_summary;
  ASSERT_TRUE(ReadColourCorrections(path, {"cam00", "cam02"}, &read, &read_summary, &error))
      << error;
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(read[k].gain, corrections[k].gain) << "floats round-trip exactly";
    EXPECT_EQ(read[k].offset, corrections[k].offset);
  }
  EXPECT_EQ(read_summary.points, 1234);
  EXPECT_EQ(read_summary.rms_before, summary.rms_before);
  EXPECT_EQ(read_summary.rms_after, summary.rms_after);
  EXPECT_FALSE(ReadColourCorrections(path, {"cam00", "cam04"}, &read, &read_summary, &error));
  EXPECT_NE(error.find("other cameras"), std::string::npos) << error;
  std::ofstream(dir / "other.json") << "{\"format\": \"mvcap-texture-report\"}";
  EXPECT_FALSE(ReadColourCorrections((dir / "other.json").string(), {"cam00", "cam02"}, &read,
                                     &read_summary, &error));
  EXPECT_NE(error.find("not an mvcap corrections.json"), std::string::npos) << error;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcap
