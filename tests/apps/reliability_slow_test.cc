// Reliability of the mvcap command over good outputs, the cases that track, texture, calibrate
// or capture (label slow): a cut or short video, a full disk, SIGKILL at random moments, a
// demo whose third stage fails. Each asserts the exit status, the one stderr line naming the
// culprit, and the previous output byte for byte.

#include <gtest/gtest.h>

#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>
#include <random>

#include "reliability_util.h"

namespace {

using namespace mvcap_test;

const std::string kTestdata = MVCAP_TESTDATA_DIR;
const std::string kRig = kTestdata + "/rig.yaml";

// A copy of the fixture's performance take (the videos are ~1.3 MB each).
fs::path CopyTake(const fs::path& dir) {
  fs::copy(kTestdata + "/performance", dir, fs::copy_options::recursive);
  return dir;
}

std::vector<std::string> TrackArgs(const fs::path& take, const fs::path& out, int frames) {
  return {"track",
          "--take",
          take.string(),
          "--rig",
          kRig,
          "--no-adapt-shape",
          "--no-backward-pass",
          "--max-frames",
          std::to_string(frames),
          "--out",
          out.string()};
}

std::vector<std::string> AnimateArgs(const fs::path& seq, const fs::path& out,
                                     const std::string& frames) {
  return {"animate",
          "--scan",
          kTestdata + "/bodies/scan.ply",
          "--template-seq",
          seq.string(),
          "--template-skin",
          kTestdata + "/bodies/template.json",
          "--format",
          "ply",
          "--frames",
          frames,
          "--out",
          out.string()};
}

size_t CountFiles(const fs::path& dir) {
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

// Issue case 1 and the second half of case 5: track over a good 8-frame output with cam03.avi
// cut to its first 150000 bytes (head -c 150000; about 6 of its frames) fails naming cam03 and
// leaves the output byte for byte; a later successful --max-frames 2 leaves exactly 2 frames.
TEST(TrackOverGoodOutput, CutVideoKeepsItAndShorterRunLeavesNoStaleFrames) {
  const fs::path dir = Scratch("track_cut");
  const fs::path good_take = kTestdata + "/performance";
  const fs::path out = dir / "out";
  RunResult r = Mvcap(TrackArgs(good_take, out, 8), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto before = HashTree(out);
  const fs::path cut = CopyTake(dir / "cut");
  fs::resize_file(cut / "cam03.avi", 150000);
  r = Mvcap(TrackArgs(cut, out, 8), dir);
  ExpectOneErrorLine(r, 1, {"cam03"});
  EXPECT_EQ(HashTree(out), before);
  EXPECT_TRUE(StagingLeftovers(dir).empty());
  r = Mvcap(TrackArgs(good_take, out, 2), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(CountFiles(out / "template_mesh"), 2u);
  EXPECT_TRUE(fs::exists(out / "template_mesh" / "000001.ply"));
  EXPECT_FALSE(fs::exists(out / "template_mesh" / "000002.ply"));
  fs::remove_all(dir);
}

// Issue case 2: silhouettes over a good output with one camera's video only 3 frames long.
TEST(SilhouettesOverGoodOutput, ShortVideoKeepsIt) {
  const fs::path dir = Scratch("sil_short");
  const fs::path out = dir / "out";
  RunResult r =
      Mvcap({"silhouettes", "--take", kTestdata + "/performance", "--out", out.string()}, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto before = HashTree(out);
  const fs::path take = CopyTake(dir / "short");
  {
    cv::VideoCapture in((fs::path(kTestdata) / "performance" / "cam03.avi").string());
    ASSERT_TRUE(in.isOpened());
    cv::Mat frame;
    ASSERT_TRUE(in.read(frame));
    cv::VideoWriter w((take / "cam03.avi").string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                      25.0, frame.size());
    for (int i = 0; i < 3; ++i) {
      w.write(frame);
      in.read(frame);
    }
  }
  r = Mvcap({"silhouettes", "--take", take.string(), "--out", out.string()}, dir);
  ExpectOneErrorLine(r, 1, {"cam03"});
  EXPECT_EQ(HashTree(out), before);
  EXPECT_TRUE(StagingLeftovers(dir).empty());
  fs::remove_all(dir);
}

// Full disks: a good output on a small tmpfs, the disk filled but for `leave` bytes (less than
// the new output needs), the same command again must fail with one line naming the output and
// keep the good output byte for byte.
void ExpectFullDiskKeepsOutput(const std::string& name, const std::vector<std::string>& good_args,
                               const std::vector<std::string>& full_args, const fs::path& dir,
                               const fs::path& out, SmallDisk* disk, long long leave,
                               const std::string& culprit) {
  SCOPED_TRACE(name);
  RunResult r = Mvcap(good_args, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto before = HashTree(out);
  disk->FillLeaving(leave);
  r = Mvcap(full_args, dir);
  ExpectOneErrorLine(r, 1, {culprit});
  EXPECT_EQ(HashTree(out), before);
  EXPECT_TRUE(StagingLeftovers(out.parent_path()).empty());
}

TEST(FullDisk, TrackKeepsThePreviousOutput) {
  const fs::path dir = Scratch("full_track");
  SmallDisk disk(dir / "disk", 64ll << 20);
  MVCAP_SMALL_DISK_OR_SKIP(disk);
  const fs::path out = dir / "disk" / "track";
  ExpectFullDiskKeepsOutput("track", TrackArgs(kTestdata + "/performance", out, 2),
                            TrackArgs(kTestdata + "/performance", out, 3), dir, out, &disk,
                            100 * 1024, out.string());
}

TEST(FullDisk, SilhouettesKeepsThePreviousOutput) {
  const fs::path dir = Scratch("full_sil");
  SmallDisk disk(dir / "disk", 16ll << 20);
  MVCAP_SMALL_DISK_OR_SKIP(disk);
  const fs::path out = dir / "disk" / "sil";
  const std::vector<std::string> args = {"silhouettes", "--take", kTestdata + "/performance",
                                         "--out", out.string()};
  ExpectFullDiskKeepsOutput("silhouettes", args, args, dir, out, &disk, 64 * 1024, out.string());
}

TEST(FullDisk, TextureKeepsThePreviousOutput) {
  const fs::path dir = Scratch("full_texture");
  const fs::path seq = TemplateSequence(dir / "seq", 2);
  SmallDisk disk(dir / "disk", 32ll << 20);
  MVCAP_SMALL_DISK_OR_SKIP(disk);
  const fs::path out = dir / "disk" / "tex";
  const std::vector<std::string> args = {"texture",    "--take",       kTestdata + "/performance",
                                         "--rig",      kRig,           "--mesh-seq",
                                         seq.string(), "--atlas-size", "256",
                                         "--out",      out.string()};
  ExpectFullDiskKeepsOutput("texture", args, args, dir, out, &disk, 32 * 1024, out.string());
}

TEST(FullDisk, CalibrateKeepsThePreviousRig) {
  const fs::path dir = Scratch("full_calibrate");
  SmallDisk disk(dir / "disk", 16ll << 20);
  MVCAP_SMALL_DISK_OR_SKIP(disk);
  const fs::path out = dir / "disk" / "calib";
  // The detection cache lies off the small disk, so the second run only solves and writes; every
  // 3rd frame and 12 views per camera keep the detection and the solve short.
  const std::vector<std::string> args = {"calibrate",
                                         "--take",
                                         kTestdata + "/calibration",
                                         "--board",
                                         kTestdata + "/board.yaml",
                                         "--frame-step",
                                         "3",
                                         "--max-frames",
                                         "12",
                                         "--detections",
                                         (dir / "detections.json").string(),
                                         "--report",
                                         (out / "report.json").string(),
                                         "--out",
                                         (out / "rig.yaml").string()};
  ExpectFullDiskKeepsOutput("calibrate", args, args, dir, out, &disk, 16 * 1024, out.string());
}

// Capture onto a full disk: a take being recorded is written progressively, so the run fails
// naming the camera that could not write, and the take stays readable: every camera's video
// decodes at least the frames take.json counts for it.
TEST(FullDisk, CaptureNamesTheCameraAndKeepsTheTakeReadable) {
  const fs::path dir = Scratch("full_capture");
  SmallDisk disk(dir / "disk", 8ll << 20);
  MVCAP_SMALL_DISK_OR_SKIP(disk);
  const fs::path out = dir / "disk" / "take";
  const std::vector<std::string> args = {
      "capture",   "--camera", "take:" + kTestdata + "/performance",
      "--frames",  "40",       "--codec",
      "raw",       "--block",  "--out",
      out.string()};
  const RunResult r = Mvcap(args, dir);
  EXPECT_EQ(r.status, 1) << r.err << r.out;
  // stderr: the once-a-second status table (capture's own) and, last, the one error line.
  const std::vector<std::string> lines = r.ErrLines();
  ASSERT_FALSE(lines.empty());
  int error_lines = 0;
  for (const std::string& l : lines) error_lines += l.rfind("mvcap: error: ", 0) == 0;
  EXPECT_EQ(error_lines, 1) << r.err;
  EXPECT_EQ(lines.back().rfind("mvcap: error: ", 0), 0u) << lines.back();
  EXPECT_NE(lines.back().find("cam0"), std::string::npos) << lines.back();
  for (const std::string& l : lines)
    EXPECT_TRUE(l.rfind("mvcap: error: ", 0) == 0 || l.rfind("camera ", 0) == 0 ||
                l.rfind("cam0", 0) == 0)
        << "not mvcap's: " << l;
  std::ifstream in(out / "take.json");
  ASSERT_TRUE(in.good()) << "no take.json: " << r.err;
  const nlohmann::json take = nlohmann::json::parse(in);
  for (const auto& cam : take["cameras"]) {
    cv::VideoCapture video((out / cam["video"].get<std::string>()).string());
    int decoded = 0;
    cv::Mat frame;
    while (video.read(frame)) ++decoded;
    EXPECT_GE(decoded, cam["frames"].get<int>()) << cam["name"];
  }
}

// SIGKILL at seeded random moments during a run over a good output: the output is always the
// whole old result or the whole new one, and the next run succeeds and leaves no staging.
void KillAtRandomMoments(const std::string& name, const std::vector<std::string>& good_args,
                         const std::vector<std::string>& new_args, const fs::path& dir,
                         const fs::path& out,
                         const std::function<bool(const fs::path&)>& is_complete_new) {
  RunResult r = Mvcap(new_args, dir);  // how long a run takes (and the new result's shape)
  ASSERT_EQ(r.status, 0) << r.err;
  const double duration_s = r.seconds;
  r = Mvcap(good_args, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  // The good output as it is now (its report.json holds timings, so each run's bytes differ).
  auto good = HashTree(out);
  int killed = 0, replaced = 0;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    std::mt19937 rng(seed);
    const double at_s = std::uniform_real_distribution<double>(0.0, 1.1 * duration_s)(rng);
    killed += MvcapKilled(new_args, dir, at_s);
    const auto now = HashTree(out);
    const bool old_whole = now == good;
    const bool new_whole = !old_whole && is_complete_new(out);
    EXPECT_TRUE(old_whole || new_whole)
        << name << " seed " << seed << " killed at " << at_s << " s";
    if (new_whole) {
      ++replaced;
      ASSERT_EQ(Mvcap(good_args, dir).status, 0);  // back to a good output
      ASSERT_EQ(HashTree(out).size(), good.size());
      good = HashTree(out);
    }
  }
  std::printf("[ %s ] %d of 10 runs killed (run %.1f s), %d finished before the kill\n",
              name.c_str(), killed, duration_s, 10 - killed);
  r = Mvcap(new_args, dir);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(is_complete_new(out));
  EXPECT_TRUE(StagingLeftovers(out.parent_path()).empty());
  (void)replaced;
}

TEST(Kill, TrackOutputIsAlwaysWhole) {
  const fs::path dir = Scratch("kill_track");
  const fs::path out = dir / "out";
  KillAtRandomMoments("track", TrackArgs(kTestdata + "/performance", out, 1),
                      TrackArgs(kTestdata + "/performance", out, 2), dir, out,
                      [](const fs::path& o) {
                        std::ifstream in(o / "report.json");
                        const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
                        if (j.is_discarded() || CountFiles(o / "template_mesh") != 2) return false;
                        for (const auto& e : fs::directory_iterator(o / "overlay"))
                          if (fs::file_size(e.path()) == 0) return false;
                        return fs::exists(o / ".mvcap-output");
                      });
  fs::remove_all(dir);
}

TEST(Kill, AnimateOutputIsAlwaysWhole) {
  const fs::path dir = Scratch("kill_animate");
  const fs::path seq = TemplateSequence(dir / "seq", 3);
  const fs::path out = dir / "out";
  KillAtRandomMoments("animate", AnimateArgs(seq, out, "0:2"), AnimateArgs(seq, out, "0:3"), dir,
                      out, [](const fs::path& o) {
                        std::ifstream in(o / "report.json");
                        const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
                        return !j.is_discarded() && j.value("frames", 0) == 3 &&
                               fs::exists(o / "000002.ply") && fs::exists(o / ".mvcap-output");
                      });
  fs::remove_all(dir);
}

// Issue case 5: demo over an existing demo-out whose third stage (animation) fails: the scan of
// the fixtures copy is cut, so the first two stages succeed and the third cannot read it.
TEST(DemoOverGoodOutput, ThirdStageFailureKeepsIt) {
  const fs::path dir = Scratch("demo_third");
  const fs::path out = dir / "demo-out";
  RunResult r = Mvcap({"demo", "--out", out.string(), "--track-frames", "2"}, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto before = HashTree(out);
  const fs::path fixtures = dir / "fixtures";
  fs::copy(kTestdata, fixtures, fs::copy_options::recursive);
  fs::resize_file(fixtures / "bodies" / "scan.ply", 1000);
  r = Mvcap({"demo", "--fixtures", fixtures.string(), "--out", out.string(), "--track-frames", "2"},
            dir);
  ExpectOneErrorLine(r, 1, {"animation", "scan.ply"});
  EXPECT_EQ(HashTree(out), before);
  EXPECT_TRUE(StagingLeftovers(dir).empty());
  fs::remove_all(dir);
}

}  // namespace
