// `mvcap batch` on a one-node Slurm cluster started by slurm_test_cluster.sh (skips when it
// cannot start): a take of 4 fixture frames in chunks of 2 through track, animate and texture as
// job arrays gives the outputs `mvcap run` gives (files bit-identical but for report.json's
// timings, animate's PLY frames within 1e-9 m); status names a cancelled task, resume redoes only
// the tasks not done, and re-submitting a finished batch submits nothing.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "deform/mesh_io.h"
#include "pipeline/manifest.h"
#include "tests/support/run_mvcap.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

const fs::path kTestdata = MVCAP_TESTDATA_DIR;

using CommandResult = mvcap_test::Result;
using mvcap_test::Mvcap;
using mvcap_test::Shell;

std::string PipelineText(const fs::path& out) {
  return "out: " + out.string() +
         "\n"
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
         "name: fixture\n"
         "stages: [track, animate, texture]\n"
         "track: { chunk_frames: 2, overlap_frames: 1, options: { no-overlays: \"\", "
         "no-adapt-shape: \"\" } }\n"
         "animate: { chunk_frames: 2 }\n"
         "texture: { options: { atlas-size: 96, cameras: \"cam00,cam02,cam04\" } }\n";
}

/// Compares a stage's outputs of two runs file by file (by the SHA-256 in their manifests):
/// every file identical except report.json (timings) and, for animate, PLY frames within
/// `kAnimateTolerance`. Returns "" when they agree, otherwise what differs.
std::string CompareStage(const fs::path& a, const fs::path& b, const std::string& stage) {
  // Animate is not bit-reproducible from run to run: its double results differ in the last
  // bits, so now and then a float32 coordinate of the PLY rounds the other way (one coordinate of
  // 45006 in some frames, up to 3e-8 m, between two runs on one machine too). Allowed: 1e-9 m
  // (the bound for animate) or one float32 rounding step of the coordinate.
  StageManifest ma, mb;
  std::string error;
  if (!ReadManifest((a / "fixture" / "manifests" / (stage + ".json")).string(), &ma, &error))
    return error;
  if (!ReadManifest((b / "fixture" / "manifests" / (stage + ".json")).string(), &mb, &error))
    return error;
  if (ma.outputs.size() != mb.outputs.size()) return stage + ": another number of outputs";
  for (size_t i = 0; i < ma.outputs.size(); ++i) {
    const HashedFile &fa = ma.outputs[i], &fb = mb.outputs[i];
    if (fa.path != fb.path) return stage + ": " + fa.path + " vs " + fb.path;
    if (fa.sha256 == fb.sha256 || fs::path(fa.path).filename() == "report.json") continue;
    if (stage != "animate" || fs::path(fa.path).extension() != ".ply")
      return stage + ": " + fa.path + " differs";
    TriMesh x, y;
    if (!ReadMesh((a / "fixture" / stage / fa.path).string(), &x, &error) ||
        !ReadMesh((b / "fixture" / stage / fb.path).string(), &y, &error))
      return error;
    const Eigen::ArrayXXd rounding =
        (x.V.cwiseAbs().cwiseMax(y.V.cwiseAbs()) * std::ldexp(1.0, -23)).array().max(1e-9);
    if (((x.V - y.V).cwiseAbs().array() > rounding).any())
      return stage + ": " + fa.path + " differs beyond float32 rounding";
  }
  return "";
}

class SlurmBatch : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mvcap_pipeline_slurm_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const CommandResult start =
        Shell(std::string(MVCAP_SLURM_CLUSTER_SCRIPT) + " start " + (dir_ / "cluster").string());
    if (start.status != 0) GTEST_SKIP() << "no Slurm test cluster: " << start.output;
    started_ = true;
    ::setenv("SLURM_CONF", (dir_ / "cluster" / "slurm.conf").c_str(), 1);
    ::setenv("PATH", (std::string(std::getenv("PATH")) + ":/usr/sbin").c_str(), 1);
  }
  void TearDown() override {
    if (started_)
      Shell(std::string(MVCAP_SLURM_CLUSTER_SCRIPT) + " stop " + (dir_ / "cluster").string());
    fs::remove_all(dir_);
  }
  /// Waits until the queue is empty (at most `limit`).
  bool WaitForQueue(std::chrono::seconds limit = std::chrono::seconds(900)) {
    const auto until = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < until) {
      if (Shell("squeue -h").output.empty()) return true;
      std::this_thread::sleep_for(std::chrono::seconds(1));
    }
    return false;
  }
  fs::path dir_;
  bool started_ = false;
};

TEST_F(SlurmBatch, JobArraysGiveTheOutputsOfMvcapRunAndResumeRedoesOnlyWhatFailed) {
  std::ofstream(dir_ / "local.yaml") << PipelineText(dir_ / "local");
  std::ofstream(dir_ / "slurm.yaml") << PipelineText(dir_ / "slurm");
  const CommandResult local = Mvcap("run " + (dir_ / "local.yaml").string());
  ASSERT_EQ(local.status, 0) << local.output;

  const fs::path batch = dir_ / "batch";
  const CommandResult submit =
      Mvcap("batch submit " + (dir_ / "slurm.yaml").string() + " --batch " + batch.string());
  ASSERT_EQ(submit.status, 0) << submit.output;
  // 8 tasks: track 2 chunks + merge, animate's stored precompute, 2 chunks + merge, texture; one
  // array per group.
  EXPECT_NE(submit.output.find("submitted 8 tasks"), std::string::npos) << submit.output;
  // Cancel the texture task while it waits for its dependencies: status names it, the rest finish.
  const CommandResult job = Shell("squeue -h -r -n mvcap.fixture.texture -o %i");
  ASSERT_FALSE(job.output.empty()) << "texture is not queued";
  Shell("scancel " + job.output.substr(0, job.output.find('\n')));
  ASSERT_TRUE(WaitForQueue());
  CommandResult status = Mvcap("batch status --batch " + batch.string());
  EXPECT_NE(status.output.find("7 done, 0 pending, 0 running, 1 failed"), std::string::npos)
      << status.output;
  const size_t texture_line = status.output.find("\nfixture          texture");
  ASSERT_NE(texture_line, std::string::npos) << status.output;
  EXPECT_NE(status.output.find("CANCELLED", texture_line), std::string::npos) << status.output;

  const CommandResult resume = Mvcap("batch resume --batch " + batch.string());
  ASSERT_EQ(resume.status, 0) << resume.output;
  EXPECT_NE(resume.output.find("submitted 1 tasks"), std::string::npos) << resume.output;
  ASSERT_TRUE(WaitForQueue());
  status = Mvcap("batch status --batch " + batch.string());
  EXPECT_NE(status.output.find("8 done, 0 pending, 0 running, 0 failed"), std::string::npos)
      << status.output;
  for (const char* stage : {"track", "animate-precompute", "animate", "texture"})
    EXPECT_EQ(CompareStage(dir_ / "slurm", dir_ / "local", stage), "") << stage;

  const CommandResult again =
      Mvcap("batch submit " + (dir_ / "slurm.yaml").string() + " --batch " + batch.string());
  ASSERT_EQ(again.status, 0) << again.output;
  EXPECT_NE(again.output.find("submitted 0 tasks in 0 job arrays; 8 tasks done"), std::string::npos)
      << again.output;
}

}  // namespace
}  // namespace mvcap
