// Reliability of the mvcap command, quick cases: usage errors exit 2 before any work with one
// stderr line; an output over an input is refused; animate onto a full disk (ply, pc2, glb)
// keeps the previous output byte for byte.

#include <gtest/gtest.h>

#include "reliability_util.h"

namespace {

using namespace mvcap_test;

const std::string kTestdata = MVCAP_TESTDATA_DIR;

std::vector<std::string> AnimateArgs(const fs::path& seq, const fs::path& out,
                                     const std::string& format, const std::string& frames) {
  return {"animate",
          "--scan",
          kTestdata + "/bodies/scan.ply",
          "--template-seq",
          seq.string(),
          "--template-skin",
          kTestdata + "/bodies/template.json",
          "--format",
          format,
          "--frames",
          frames,
          "--out",
          out.string()};
}

TEST(Usage, OutOfRangeOptionsExitTwoBeforeAnyWork) {
  const fs::path dir = Scratch("usage");
  const fs::path out = dir / "never";
  const std::string take = kTestdata + "/performance", rig = kTestdata + "/rig.yaml";
  const std::string scan = kTestdata + "/bodies/scan.ply";
  const fs::path seq = TemplateSequence(dir / "seq", 2);
  struct Case {
    std::vector<std::string> args;
    std::string culprit;
  };
  const std::vector<Case> cases = {
      {{"animate", "--scan", scan, "--template-seq", seq.string(), "--frames", "10:5", "--out",
        out.string()},
       "10:5"},
      {{"animate", "--scan", scan, "--template-seq", seq.string(), "--frames", "99999999999:1",
        "--out", out.string()},
       "99999999999"},
      {{"animate", "--scan", scan, "--template-seq", seq.string(), "--bvh", "x.bvh", "--out",
        out.string()},
       "--template-seq"},
      {{"track", "--take", take, "--rig", rig, "--first-frame", "-5", "--out", out.string()},
       "--first-frame"},
      {{"track", "--take", take, "--rig", rig, "--max-frames", "0", "--out", out.string()},
       "--max-frames"},
      {{"fixtures", "--threads", "0", "--out", out.string()}, "--threads"},
      {{"calibrate", "--take", kTestdata + "/calibration", "--board", kTestdata + "/board.yaml",
        "--dist", "3", "--out", (out / "rig.yaml").string()},
       "--dist"},
      {{"calibrate", "--take", kTestdata + "/calibration", "--board", kTestdata + "/board.yaml",
        "--floor-frame", "999", "--out", (out / "rig.yaml").string()},
       "999"},
      {{"texture", "--take", take, "--rig", rig, "--mesh-seq", seq.string(), "--static",
        "--dynamic", "--out", out.string()},
       "--static"},
      {{"board", "--board", kTestdata + "/board.yaml", "--dpi", "0", "--out",
        (out / "b.png").string()},
       "--dpi"},
      {{"capture", "--camera", "take:" + take, "--gige-socket", "tcp", "--frames", "2", "--out",
        out.string()},
       "--gige-socket"},
  };
  for (const Case& c : cases) {
    const RunResult r = Mvcap(c.args, dir);
    std::string cmd;
    for (const std::string& a : c.args) cmd += a + " ";
    SCOPED_TRACE(cmd);
    ExpectOneErrorLine(r, 2, {c.culprit});
    // Before any work: no detection, tracking or deformation started, nothing written.
    EXPECT_EQ(r.out.find("detecting"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(out));
  }
  fs::remove_all(dir);
}

// Both receive paths are accepted by the parser; a take source ignores the choice, so both
// record the same two framesets.
TEST(Usage, CaptureAcceptsBothGigeSockets) {
  const fs::path dir = Scratch("gige_socket");
  for (const std::string socket : {"packet", "udp"}) {
    SCOPED_TRACE(socket);
    const fs::path out = dir / socket;
    const RunResult r = Mvcap({"capture", "--camera", "take:" + kTestdata + "/performance",
                               "--gige-socket", socket, "--frames", "2", "--out", out.string()},
                              dir);
    EXPECT_EQ(r.status, 0) << r.err << r.out;
    EXPECT_TRUE(fs::exists(out / "take.json")) << r.err;
  }
  fs::remove_all(dir);
}

TEST(DangerousPaths, AnimateOutputEqualToTemplateSequenceIsRefused) {
  const fs::path dir = Scratch("paths_animate");
  const fs::path seq = TemplateSequence(dir / "D", 2);
  const auto before = HashTree(seq);
  const RunResult r = Mvcap(AnimateArgs(seq, seq, "ply", "0:2"), dir);
  ExpectOneErrorLine(r, 2, {"--out " + seq.string(), "--template-seq " + seq.string()});
  EXPECT_EQ(HashTree(seq), before);
  fs::remove_all(dir);
}

TEST(DangerousPaths, CalibrateOutputEqualToBoardIsRefused) {
  const fs::path dir = Scratch("paths_calibrate");
  const fs::path board = dir / "X.yaml";
  fs::copy_file(kTestdata + "/board.yaml", board);
  const uint64_t before = HashFile(board);
  const RunResult r = Mvcap({"calibrate", "--take", kTestdata + "/calibration", "--board",
                             board.string(), "--out", board.string()},
                            dir);
  ExpectOneErrorLine(r, 2, {"--out " + board.string(), "--board " + board.string()});
  EXPECT_EQ(HashFile(board), before);
  fs::remove_all(dir);
}

TEST(DangerousPaths, OutputInsideOrContainingAnInputIsRefused) {
  const fs::path dir = Scratch("paths_nested");
  const fs::path seq = TemplateSequence(dir / "D", 2);
  const auto before = HashTree(dir / "D");
  // A not-yet-existing output inside the input (resolved through its existing ancestors, also
  // written with "..").
  RunResult r = Mvcap(AnimateArgs(seq, seq / "sub" / ".." / "new", "ply", "0:2"), dir);
  ExpectOneErrorLine(r, 2, {"lies inside", seq.string()});
  // An output folder that holds an input (the swap would delete it).
  r = Mvcap({"track", "--take", kTestdata + "/performance", "--rig", (seq / "000000.ply").string(),
             "--out", seq.string()},
            dir);
  ExpectOneErrorLine(r, 2, {"contains", (seq / "000000.ply").string()});
  EXPECT_EQ(HashTree(dir / "D"), before);
  fs::remove_all(dir);
}

TEST(DangerousPaths, NonEmptyFolderThatIsNoOutputIsNotReplaced) {
  const fs::path dir = Scratch("paths_foreign");
  const fs::path seq = TemplateSequence(dir / "seq", 2);
  const fs::path foreign = dir / "home";
  fs::create_directories(foreign);
  std::ofstream(foreign / "thesis.tex") << "precious\n";
  const auto before = HashTree(foreign);
  const RunResult r = Mvcap(AnimateArgs(seq, foreign, "ply", "0:2"), dir);
  ExpectOneErrorLine(r, 2, {foreign.string(), "not an mvcap output"});
  EXPECT_EQ(HashTree(foreign), before);
  fs::remove_all(dir);
}

// animate onto a full disk: a good output of 2 frames is on a small tmpfs, the disk is then
// filled but for `kLeaveBytes`, less than one frame of the scan (570 kB as PLY): the run over it
// must fail with one line naming the output, and leave the good output byte for byte.
class AnimateFullDisk : public ::testing::TestWithParam<std::string> {};

TEST_P(AnimateFullDisk, KeepsThePreviousOutput) {
  const std::string format = GetParam();
  const fs::path dir = Scratch("full_animate_" + format);
  const fs::path seq = TemplateSequence(dir / "seq", 3);
  SmallDisk disk(dir / "disk", 16ll << 20);
  MVCAP_SMALL_DISK_OR_SKIP(disk);
  const fs::path out = dir / "disk" / "anim";
  RunResult r = Mvcap(AnimateArgs(seq, out, format, "0:2"), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto before = HashTree(out);
  ASSERT_GT(before.size(), 2u);
  constexpr long long kLeaveBytes = 200 * 1024;
  disk.FillLeaving(kLeaveBytes);
  r = Mvcap(AnimateArgs(seq, out, format, "0:3"), dir);
  ExpectOneErrorLine(r, 1, {out.string()});
  EXPECT_EQ(HashTree(out), before);
  EXPECT_TRUE(StagingLeftovers(dir / "disk").empty());
  fs::remove_all(dir / "disk" / "filler.bin");
}

INSTANTIATE_TEST_SUITE_P(Formats, AnimateFullDisk, ::testing::Values("ply", "pc2", "glb"));

}  // namespace
