// `mvcap run` on the fixture performance (4 frames, so it stays quick): every stage gets a
// manifest, a re-run does no work, a changed option redoes only its stage, animate in chunks
// equals animate in one piece, track in chained chunks follows the track in one piece, a stage
// killed halfway leaves the previous outputs and no new
// manifest, and a corrupted take fails alone with one line.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "deform/mesh_io.h"
#include "pipeline/batch_plan.h"
#include "pipeline/manifest.h"
#include "pipeline/pipeline_spec.h"
#include "pipeline/stage_runner.h"
#include "tests/support/run_mvcap.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

const fs::path kTestdata = MVCAP_TESTDATA_DIR;

using CommandResult = mvcap_test::Result;
using mvcap_test::Mvcap;

std::string ReadText(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// The pipeline file of the test: take "a" through track, animate (2 chunks of 2 frames) and
/// texture; take "b" the same track and animate in one piece and the texture in 2 chunks of 2
/// frames (correction, chunk colours, fusion); take "c" the track with the
/// silhouettes cut to the hull (--hull-cut) in two chained chunks of 2 frames (1 frame of
/// overlap), take "d" that track in one piece. Tracking without shape adaptation
/// and a small atlas keep it to seconds per stage.
std::string PipelineText(int atlas_size) {
  return "out: runs\n"
         "take: " +
         (kTestdata / "performance").string() +
         "\n"
         "rig: " +
         (kTestdata / "rig.yaml").string() +
         "\n"
         "template: " +
         (kTestdata / "bodies" / "template.json").string() +
         "\n"
         "scan: " +
         (kTestdata / "bodies" / "scan.ply").string() +
         "\n"
         "frames: 4\n"
         "stages: [track, animate, texture]\n"
         "track: { options: { no-overlays: \"\", no-adapt-shape: \"\" } }\n"
         "animate: { chunk_frames: 2 }\n"
         "texture: { options: { atlas-size: " +
         std::to_string(atlas_size) +
         ", cameras: \"cam00,cam02,cam04\" } }\n"
         "takes:\n"
         "  - { name: a }\n"
         "  - { name: b, stages: [track, animate, texture], animate: { chunk_frames: 0 }, texture: "
         "{ chunk_frames: 2 } }\n"
         "  - { name: c, stages: [track], track: { chunk_frames: 2, overlap_frames: 1, options: { "
         "hull-cut: \"\" } } }\n"
         "  - { name: d, stages: [track], track: { options: { hull-cut: \"\" } } }\n";
}

class PipelineRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("mvcap_pipeline_run_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::ofstream(dir_ / "pipeline.yaml") << PipelineText(128);
    first_ = Mvcap("run " + (dir_ / "pipeline.yaml").string() + " --jobs 2");
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  static fs::path Out(const std::string& take) { return dir_ / "runs" / take; }
  static std::string Manifest(const std::string& take, const std::string& part) {
    return ReadText(Out(take) / "manifests" / (part + ".json"));
  }

  static fs::path dir_;
  static CommandResult first_;
};
fs::path PipelineRun::dir_;
CommandResult PipelineRun::first_;

TEST_F(PipelineRun, FirstRunWritesEveryStageWithItsManifest) {
  ASSERT_EQ(first_.status, 0) << first_.output;
  for (const char* part : {"track", "animate-precompute", "animate", "animate.chunk000",
                           "animate.chunk001", "texture"}) {
    StageManifest m;
    std::string error;
    ASSERT_TRUE(
        ReadManifest((Out("a") / "manifests" / (std::string(part) + ".json")).string(), &m, &error))
        << error;
    EXPECT_FALSE(m.outputs.empty()) << part;
    EXPECT_EQ(m.key["mvcap_version"], MvcapVersion());
  }
  EXPECT_TRUE(fs::exists(Out("a") / "track" / "joints.csv"));
  EXPECT_TRUE(fs::exists(Out("a") / "animate" / "000003.ply"));
  EXPECT_TRUE(fs::exists(Out("a") / "animate-precompute" / "precompute.bin"));
  EXPECT_FALSE(fs::exists(Out("b") / "animate-precompute"))
      << "an animate in one piece stores no precompute";
  EXPECT_TRUE(fs::exists(Out("a") / "texture" / "textured.glb"));
  EXPECT_TRUE(fs::exists(Out("b") / "texture-correction" / "corrections.json"));
  EXPECT_TRUE(fs::exists(Out("b") / "chunks" / "texture" / "001" / "colours.bin"));
  EXPECT_TRUE(fs::is_empty(Out("a") / ".staging")) << "no staging folder may stay behind";
}

TEST_F(PipelineRun, RerunDoesNoWork) {
  ASSERT_EQ(first_.status, 0) << first_.output;
  const std::string before = Manifest("a", "texture");
  const CommandResult again = Mvcap("run " + (dir_ / "pipeline.yaml").string());
  ASSERT_EQ(again.status, 0) << again.output;
  EXPECT_NE(again.output.find("0 tasks run"), std::string::npos) << again.output;
  EXPECT_EQ(Manifest("a", "texture"), before);
}

TEST_F(PipelineRun, AnimateInChunksEqualsAnimateInOnePiece) {
  ASSERT_EQ(first_.status, 0) << first_.output;
  // Both takes tracked the same frames with the same options: identical template meshes.
  EXPECT_EQ(ReadText(Out("a") / "track" / "joints.csv"),
            ReadText(Out("b") / "track" / "joints.csv"));
  // Every chunk read the take's stored precompute instead of solving the harmonic system.
  for (const char* chunk : {"animate.chunk000", "animate.chunk001"}) {
    EXPECT_NE(Manifest("a", chunk).find("--load-precompute"), std::string::npos) << chunk;
    EXPECT_NE(ReadText(Out("a") / "logs" / (std::string(chunk) + ".log")).find("harmonic 0 "),
              std::string::npos)
        << chunk << " factored the harmonic system";
  }
  // 1e-9 m is the bound. The PLY frames are float32 and animate's double results vary in
  // their last bits from run to run, so a coordinate may also round the other way: one float32
  // rounding step of the coordinate is allowed too.
  constexpr double kChunkTolerance = 1e-9;
  double worst = 0;
  int rounded_apart = 0;
  for (int f = 0; f < 4; ++f) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.ply", f);
    TriMesh chunked, whole;
    std::string error;
    ASSERT_TRUE(ReadMesh((Out("a") / "animate" / name).string(), &chunked, &error)) << error;
    ASSERT_TRUE(ReadMesh((Out("b") / "animate" / name).string(), &whole, &error)) << error;
    ASSERT_EQ(chunked.V.rows(), whole.V.rows());
    const Eigen::ArrayXXd difference = (chunked.V - whole.V).cwiseAbs().array();
    const Eigen::ArrayXXd rounding =
        chunked.V.cwiseAbs().cwiseMax(whole.V.cwiseAbs()).array() * std::ldexp(1.0, -23);
    EXPECT_TRUE((difference <= rounding.max(kChunkTolerance)).all()) << "frame " << f;
    rounded_apart += static_cast<int>((difference > kChunkTolerance).count());
    worst = std::max(worst, difference.maxCoeff());
  }
  std::printf(
      "animate: chunked vs one piece, worst coordinate difference %.3g m, %d coordinates one "
      "float32 step apart\n",
      worst, rounded_apart);
}

TEST_F(PipelineRun, TextureInChunksEqualsTextureInOnePiece) {
  ASSERT_EQ(first_.status, 0) << first_.output;
  // Same meshes (identical tracks), same options; b fused its chunks' quantised colours, which
  // are the colours one run quantises: every output file is bit-identical, the report's figures
  // too (only its timings differ).
  ASSERT_EQ(ReadText(Out("a") / "track" / "joints.csv"),
            ReadText(Out("b") / "track" / "joints.csv"));
  EXPECT_NE(Manifest("b", "texture.chunk001").find("--colour-frames"), std::string::npos);
  for (const char* name : {"textured.glb", "textured.obj", "textured.mtl", "textured.png"})
    EXPECT_EQ(ReadText(Out("a") / "texture" / name), ReadText(Out("b") / "texture" / name)) << name;
  nlohmann::json whole = nlohmann::json::parse(ReadText(Out("a") / "texture" / "report.json"));
  nlohmann::json chunked = nlohmann::json::parse(ReadText(Out("b") / "texture" / "report.json"));
  whole.erase("timings_s");
  chunked.erase("timings_s");
  EXPECT_EQ(chunked, whole);
}

/// joints.csv as frame -> joint -> position (m).
std::map<int, std::map<std::string, Eigen::Vector3d>> ReadJoints(const fs::path& path) {
  std::map<int, std::map<std::string, Eigen::Vector3d>> joints;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string frame, name, x, y, z;
    if (std::getline(ss, frame, ',') && std::getline(ss, name, ',') && std::getline(ss, x, ',') &&
        std::getline(ss, y, ',') && std::getline(ss, z))
      joints[std::stoi(frame)][name] = Eigen::Vector3d(std::stod(x), std::stod(y), std::stod(z));
  }
  return joints;
}

TEST_F(PipelineRun, TrackInChainedChunksFollowsTheTrackInOnePiece) {
  ASSERT_EQ(first_.status, 0) << first_.output;
  // Chunk 1 continues chunk 0's tracker state, so the forward passes are the same computation;
  // only the backward pass (judged per chunk) may re-fit a frame differently. 2 mm is the
  // issue's bound for chunked against one-piece tracking.
  constexpr double kChunkTrackTolerance_m = 2e-3;
  EXPECT_NE(Manifest("c", "track.chunk001").find("--continue-from"), std::string::npos);
  // Chunk 1 cuts with the hull box chunk 0 found on frame 0, as the one-piece run does (its own
  // frame 2 gives another box on the fixture: 6 cm off in x).
  EXPECT_NE(Manifest("c", "track.chunk001").find("--hull-box"), std::string::npos);
  const std::string box0 = ReadText(Out("c") / "chunks" / "track" / "000" / "hull_box.json");
  EXPECT_NE(box0.find("\"found\": true"), std::string::npos) << box0;
  EXPECT_EQ(ReadText(Out("c") / "chunks" / "track" / "001" / "hull_box.json"), box0);
  EXPECT_EQ(ReadText(Out("d") / "track" / "hull_box.json"), box0);
  const auto chunked = ReadJoints(Out("c") / "track" / "joints.csv");
  const auto whole = ReadJoints(Out("d") / "track" / "joints.csv");
  ASSERT_EQ(chunked.size(), 4u);
  ASSERT_EQ(whole.size(), 4u);
  double worst = 0;
  for (const auto& [frame, joints] : whole)
    for (const auto& [name, p] : joints) {
      ASSERT_TRUE(chunked.at(frame).count(name)) << frame << " " << name;
      worst = std::max(worst, (chunked.at(frame).at(name) - p).norm());
    }
  EXPECT_LE(worst, kChunkTrackTolerance_m);
  std::printf("track: chained chunks vs one piece, worst joint difference %.3g mm\n", worst * 1e3);
}

TEST_F(PipelineRun, BatchSubmitForceRunsTheSelectedStageAgain) {
  ASSERT_EQ(first_.status, 0) << first_.output;
  const std::string submit = "batch submit " + (dir_ / "pipeline.yaml").string() + " --batch " +
                             (dir_ / "force_batch").string() + " --local 1 --stages texture";
  const CommandResult done = Mvcap(submit);
  ASSERT_EQ(done.status, 0) << done.output;
  // a's texture, and b's correction, 2 chunks and fusion.
  EXPECT_NE(done.output.find("0 tasks run, 5 up to date"), std::string::npos) << done.output;
  const std::string before = Manifest("a", "texture"), track_before = Manifest("a", "track");
  const CommandResult forced = Mvcap(submit + " --force");
  ASSERT_EQ(forced.status, 0) << forced.output;
  EXPECT_NE(forced.output.find("5 tasks run, 0 up to date"), std::string::npos) << forced.output;
  EXPECT_NE(Manifest("a", "texture"), before) << "a new manifest (its start time)";
  EXPECT_EQ(Manifest("a", "track"), track_before) << "a stage not selected stays";
}

TEST_F(PipelineRun, ChangingOneOptionRedoesOnlyThatStageOfThatTake) {
  ASSERT_EQ(first_.status, 0) << first_.output;
  const std::string track_a = Manifest("a", "track"), animate_a = Manifest("a", "animate");
  const std::string texture_a = Manifest("a", "texture"), track_b = Manifest("b", "track");
  std::ofstream(dir_ / "pipeline.yaml") << PipelineText(96);
  const CommandResult changed = Mvcap("run " + (dir_ / "pipeline.yaml").string());
  ASSERT_EQ(changed.status, 0) << changed.output;
  // The atlas size of every take's texture: a's one part and b's four.
  EXPECT_NE(changed.output.find("5 tasks run"), std::string::npos) << changed.output;
  EXPECT_EQ(Manifest("a", "track"), track_a);
  EXPECT_EQ(Manifest("a", "animate"), animate_a);
  EXPECT_EQ(Manifest("b", "track"), track_b);
  EXPECT_NE(Manifest("a", "texture"), texture_a);
  std::ofstream(dir_ / "pipeline.yaml") << PipelineText(128);
  ASSERT_EQ(Mvcap("run " + (dir_ / "pipeline.yaml").string()).status,
            0);  // back to the first state
}

TEST_F(PipelineRun, AStageKilledHalfwayKeepsThePreviousOutputsAndIsRedone) {
  ASSERT_EQ(first_.status, 0) << first_.output;
  // A stand-in for mvcap that writes part of its output and is then killed (SIGKILL).
  const fs::path fake = dir_ / "killed_mvcap.sh";
  std::ofstream(fake) << "#!/bin/sh\nfor last; do :; done\nmkdir -p \"$last\"\necho partial > "
                         "\"$last/report.json\"\n"
                         "kill -9 $$\n";
  fs::permissions(fake, fs::perms::owner_all);
  std::vector<TakeSpec> takes;
  std::string error;
  ASSERT_TRUE(ReadPipelineFile((dir_ / "pipeline.yaml").string(), &takes, &error)) << error;
  std::vector<StagePlan> plans;
  ASSERT_TRUE(PlanTake(takes[0], &plans, &error)) << error;
  const StagePlan& texture = plans.back();
  ASSERT_EQ(texture.stage, "texture");
  const std::string before = Manifest("a", "texture");
  const std::string report = ReadText(Out("a") / "texture" / "report.json");
  PartRunOptions killed;
  killed.mvcap_exe = fake.string();
  killed.force = true;
  const PartResult r = RunPart(takes[0], texture, 0, killed);
  EXPECT_EQ(r.outcome, PartOutcome::kFailed);
  EXPECT_NE(r.message.find("signal 9"), std::string::npos) << r.message;
  EXPECT_EQ(r.message.find('\n'), std::string::npos);
  EXPECT_EQ(Manifest("a", "texture"), before) << "the finished outputs stay the done ones";
  EXPECT_EQ(ReadText(Out("a") / "texture" / "report.json"), report);
  EXPECT_TRUE(fs::is_empty(Out("a") / ".staging"));
  std::string why;
  EXPECT_TRUE(PartUpToDate(takes[0], texture, 0, &why)) << why;
  // Without its manifest (killed after the old outputs were removed) the stage counts as not done.
  fs::remove(Out("a") / "manifests" / "texture.json");
  EXPECT_FALSE(PartUpToDate(takes[0], texture, 0, &why));
  const PartResult redo = RunPart(takes[0], texture, 0, PartRunOptions{MVCAP_BINARY, false});
  EXPECT_EQ(redo.outcome, PartOutcome::kDone) << redo.message;
}

TEST_F(PipelineRun, ACorruptedTakeFailsAloneWithOneLine) {
  ASSERT_EQ(first_.status, 0) << first_.output;
  const fs::path bad = dir_ / "bad_take";
  fs::copy(kTestdata / "performance", bad, fs::copy_options::recursive);
  fs::resize_file(bad / "cam03.avi", 4096);
  std::string text = PipelineText(128);
  text.replace(text.find("  - { name: b"), std::string::npos,
               "  - { name: bad, take: " + bad.string() + ", stages: [track, animate] }\n");
  std::ofstream(dir_ / "with_bad.yaml") << text;
  const CommandResult r = Mvcap("run " + (dir_ / "with_bad.yaml").string());
  EXPECT_EQ(r.status, 1) << r.output;
  const std::string last = r.output.substr(r.output.rfind("mvcap: error: "));
  EXPECT_NE(last.find("take bad: track"), std::string::npos) << last;
  EXPECT_EQ(last.find('\n'), last.size() - 1) << "one line";
  EXPECT_NE(r.output.find("bad animate.chunk000: skipped"), std::string::npos) << r.output;
  // Skipped: the stored precompute, the two animate chunks and their merge.
  EXPECT_NE(r.output.find("1 failed, 4 skipped"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(Out("a") / "manifests" / "texture.json")) << "the good take is untouched";
  EXPECT_FALSE(fs::exists(dir_ / "runs" / "bad" / "manifests" / "track.json"));
}

}  // namespace
}  // namespace mvcap
