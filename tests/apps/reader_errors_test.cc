// Readers' errors reach the user as the one `mvcap: error:` line naming the file and the field,
// with exit status 1 and nothing written; inputs made by the test (or the fixtures).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "tests/support/run_mvcap.h"

namespace {

namespace fs = std::filesystem;

using mvcap_test::LastLine;
using mvcap_test::Mvcap;
using mvcap_test::Result;

fs::path Dir() {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_reader_errors_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

TEST(ReaderErrors, FloorFramePastTheTakeIsNamed) {
  const std::string data = MVCAP_TESTDATA_DIR;
  const fs::path out = Dir() / "rig.yaml";
  const Result r = Mvcap("calibrate --take " + data + "/calibration --board " + data +
                         "/board.yaml --out " + out.string() + " --floor-frame 999");
  EXPECT_EQ(r.status, 2) << r.output;  // bad usage, refused before detection starts
  EXPECT_EQ(LastLine(r.output),
            "mvcap: error: --floor-frame 999: " + data + "/calibration has 120 frames (0-119)");
  EXPECT_FALSE(fs::exists(out));
}

TEST(ReaderErrors, BoardTooLargeToPrintNamesTheDpi) {
  const fs::path board = Dir() / "big_board.yaml";
  std::ofstream(board)
      << "%YAML:1.0\n---\ntype: charuco\nsquares_x: 5\nsquares_y: 7\nsquare_size: 2.\n"
         "marker_size: 1.4\ndictionary: DICT_4X4_50\n";
  const fs::path out = Dir() / "board.png";
  const Result r =
      Mvcap("board --board " + board.string() + " --out " + out.string() + " --dpi 2400");
  EXPECT_EQ(r.status, 2) << r.output;  // --dpi out of range for this board: bad usage
  const std::string line = LastLine(r.output);
  EXPECT_EQ(line.rfind("mvcap: error: " + board.string() + ": board: a 10000 x 14000 mm board", 0),
            0u)
      << line;
  EXPECT_NE(line.find("use --dpi"), std::string::npos) << line;
  EXPECT_FALSE(fs::exists(out));
}

TEST(ReaderErrors, RigConvertRefusesNanAndWritesNothing) {
  const fs::path in = Dir() / "nan.toml";
  std::ofstream(in) << "[cam_0]\nsize = [640, 480]\nmatrix = [[500.0, 0.0, 320.0], [0.0, 500.0, "
                       "240.0], [0.0, 0.0, 1.0]]\n"
                       "distortions = [0.0, nan, 0.0, 0.0, 0.0]\nrotation = [0.0, 0.0, "
                       "0.0]\ntranslation = [0.0, 0.0, 1.0]\n";
  const fs::path out = Dir() / "rig.yaml";
  const Result r = Mvcap("rig convert --in " + in.string() + " --out " + out.string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_EQ(LastLine(r.output),
            "mvcap: error: " + in.string() + ": camera 'cam_0': 'dist' holds a non-finite number");
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
