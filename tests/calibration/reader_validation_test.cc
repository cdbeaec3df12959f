// Bad inputs to the calibration readers (rig.yaml, every format `mvcap rig convert` reads,
// board.yaml and the print size of `mvcap board`), each made by the test: the reader returns
// false with one line naming the file, the camera and the field.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <limits>

#include "calibration/board.h"
#include "calibration/board_image.h"
#include "calibration/rig.h"
#include "calibration/rig_convert.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

std::string Dir() {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_calib_validation_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir.string();
}

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = Dir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

Rig TwoCameras() {
  Rig rig;
  for (int i = 0; i < 2; ++i) {
    Camera cam;
    cam.name = "cam0" + std::to_string(i);
    cam.image_width = 640;
    cam.image_height = 480;
    cam.K << 600, 0, 320, 0, 600, 240, 0, 0, 1;
    cam.dist = {-0.1, 0.01, 0, 0, 0};
    cam.cam_from_world =
        Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d::UnitY())),
                Eigen::Vector3d(0.5 * i, 0, 3));
    rig.cameras.push_back(cam);
  }
  return rig;
}

// Writes `rig` as rig.yaml (WriteRig writes what it is given) and reads it back.
bool ReadBack(const Rig& rig, const std::string& name, std::string* path, std::string* error) {
  *path = Dir() + "/" + name;
  if (!WriteRig(*path, rig, error)) return false;
  Rig back;
  return ReadRig(*path, &back, error);
}

TEST(RigValidation, NanInTranslationOrDistortionIsRefused) {
  std::string path, error;
  Rig rig = TwoCameras();
  ASSERT_TRUE(ReadBack(rig, "ok.yaml", &path, &error)) << error;
  rig.cameras[1].cam_from_world.translation.y() = kNan;
  EXPECT_FALSE(ReadBack(rig, "nan_t.yaml", &path, &error));
  EXPECT_EQ(error, path + ": camera 'cam01': 't' holds a non-finite number");
  rig = TwoCameras();
  rig.cameras[0].dist[2] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(ReadBack(rig, "inf_dist.yaml", &path, &error));
  EXPECT_EQ(error, path + ": camera 'cam00': 'dist' holds a non-finite number");
}

TEST(RigValidation, NanRotationIsNotARotation) {
  const std::string path =
      Write("nan_r.yaml",
            "%YAML:1.0\n---\ncameras:\n  - name: a\n    image_width: 64\n    image_height: 48\n"
            "    K: !!opencv-matrix\n      rows: 3\n      cols: 3\n      dt: d\n"
            "      data: [ 50., 0., 32., 0., 50., 24., 0., 0., 1. ]\n"
            "    dist: !!opencv-matrix\n      rows: 1\n      cols: 4\n      dt: d\n      data: [ "
            "0., 0., 0., 0. ]\n"
            "    R: !!opencv-matrix\n      rows: 3\n      cols: 3\n      dt: d\n"
            "      data: [ .Nan, 0., 0., 0., 1., 0., 0., 0., 1. ]\n"
            "    t: !!opencv-matrix\n      rows: 3\n      cols: 1\n      dt: d\n      data: [ 0., "
            "0., 1. ]\n");
  Rig rig;
  std::string error;
  EXPECT_FALSE(ReadRig(path, &rig, &error));
  EXPECT_EQ(error, path + ": camera 'a': 'R' is not a rotation matrix");
}

TEST(RigValidation, DuplicateCameraNamesAreRefused) {
  Rig rig = TwoCameras();
  rig.cameras[1].name = "cam00";
  std::string path, error;
  EXPECT_FALSE(ReadBack(rig, "dup.yaml", &path, &error));
  EXPECT_EQ(error, path + ": camera 'cam00': listed twice (camera names must be unique)");
}

TEST(RigValidation, ImageSizeBeyondTheLimitIsRefused) {
  Rig rig = TwoCameras();
  rig.cameras[0].image_width = 1000000;
  std::string path, error;
  EXPECT_FALSE(ReadBack(rig, "wide.yaml", &path, &error));
  EXPECT_TRUE(Contains(error, path + ": camera 'cam00': image size 1000000x480 is not in 1..65536"))
      << error;
}

TEST(RigValidation, EveryConvertFormatRefusesNanAndDuplicates) {
  const std::string toml_nan = Write("nan.toml",
                                     "[cam_0]\nsize = [640, 480]\nmatrix = [[500.0, 0.0, 320.0], "
                                     "[0.0, 500.0, 240.0], [0.0, 0.0, 1.0]]\n"
                                     "distortions = [0.0, 0.0, 0.0, 0.0, 0.0]\nrotation = [0.0, "
                                     "0.0, 0.0]\ntranslation = [0.0, nan, 1.0]\n");
  Rig rig;
  std::string error;
  EXPECT_FALSE(ReadRigAs(toml_nan, RigFormat::kCameraArrayToml, {}, &rig, &error));
  EXPECT_EQ(error, toml_nan + ": camera 'cam_0': 't' holds a non-finite number");

  const std::string toml_rot = Write("nan_rot.toml",
                                     "[cam_0]\nsize = [640, 480]\nmatrix = [[500.0, 0.0, 320.0], "
                                     "[0.0, 500.0, 240.0], [0.0, 0.0, 1.0]]\n"
                                     "rotation = [nan, 0.0, 0.0]\ntranslation = [0.0, 0.0, 1.0]\n");
  EXPECT_FALSE(ReadRigAs(toml_rot, RigFormat::kCameraArrayToml, {}, &rig, &error));
  EXPECT_TRUE(Contains(error, toml_rot + ": camera cam_0: 'rotation' is not a rotation")) << error;

  const std::string toml_size =
      Write("size.toml",
            "[cam_0]\nsize = [1e300, 480]\nmatrix = [[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], "
            "[0.0, 0.0, 1.0]]\n"
            "rotation = [0.0, 0.0, 0.0]\ntranslation = [0.0, 0.0, 1.0]\n");
  EXPECT_FALSE(ReadRigAs(toml_size, RigFormat::kCameraArrayToml, {}, &rig, &error));
  EXPECT_TRUE(Contains(error, toml_size + ": camera 'cam_0': image size must be positive"))
      << error;

  const std::string toml_dup = Write("dup.toml",
                                     "[a]\nname = \"x\"\nsize = [640, 480]\nmatrix = [[500.0, 0.0, "
                                     "320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]]\n"
                                     "rotation = [0.0, 0.0, 0.0]\ntranslation = [0.0, 0.0, 1.0]\n"
                                     "[b]\nname = \"x\"\nsize = [640, 480]\nmatrix = [[500.0, 0.0, "
                                     "320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]]\n"
                                     "rotation = [0.0, 0.0, 0.0]\ntranslation = [1.0, 0.0, 1.0]\n");
  EXPECT_FALSE(ReadRigAs(toml_dup, RigFormat::kCameraArrayToml, {}, &rig, &error));
  EXPECT_EQ(error, toml_dup + ": camera 'x': listed twice (camera names must be unique)");

  // EasyMocap: the same name twice in intri.yml's list.
  const fs::path em = fs::path(Dir()) / "easymocap";
  fs::create_directories(em);
  std::ofstream(em / "intri.yml") << "%YAML:1.0\n---\nnames: [ c1, c1 ]\n"
                                     "K_c1: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  "
                                     "data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"
                                     "H_c1: 480\nW_c1: 640\n";
  std::ofstream(em / "extri.yml")
      << "%YAML:1.0\n---\n"
         "R_c1: !!opencv-matrix\n  rows: 3\n  cols: 1\n  dt: d\n  data: [ 0., 0., 0. ]\n"
         "T_c1: !!opencv-matrix\n  rows: 3\n  cols: 1\n  dt: d\n  data: [ 0., 0., 1. ]\n";
  EXPECT_FALSE(ReadRigAs(em.string(), RigFormat::kEasyMocap, {}, &rig, &error));
  EXPECT_EQ(error, em.string() + ": camera 'c1': listed twice (camera names must be unique)");

  // Qualisys: a field of view of 1e12 pixels.
  const std::string qca = Write("wide.qca.txt",
                                "<calibration><cameras><camera serial=\"1\">"
                                "<fov_video left=\"0\" top=\"0\" right=\"1e12\" bottom=\"1079\"/>"
                                "<intrinsic focalLengthU=\"64000\" focalLengthV=\"64000\" "
                                "centerPointU=\"61440\" centerPointV=\"34560\"/>"
                                "<transform x=\"0\" y=\"0\" z=\"0\" r11=\"1\" r12=\"0\" r13=\"0\" "
                                "r21=\"0\" r22=\"1\" r23=\"0\" r31=\"0\" r32=\"0\" r33=\"1\"/>"
                                "</camera></cameras></calibration>");
  EXPECT_FALSE(ReadRigAs(qca, RigFormat::kQualisysQca, {}, &rig, &error));
  EXPECT_TRUE(Contains(error, qca + ": camera '1': image size must be positive")) << error;
}

// The 57-byte input on which OpenCV 4.6's FileStorage never returned (found by the
// rig_easymocap fuzz target, kept in fuzz/regressions/rig_easymocap/): every YAML reader of
// calibration/ refuses it, naming the file and line 2 (the indented first map).
TEST(YamlReaders, InputThatHungOpenCvIsRefusedByEveryReader) {
  const std::string hang("%YAML:1.\n  cols: ]\n\n--~-8<---\n%YAML:1.\nK_1: !!opec1+:ncv ");
  Rig rig;
  Board board;
  std::string error;
  const std::string rig_path = Write("hang_rig.yaml", hang);
  EXPECT_FALSE(ReadRig(rig_path, &rig, &error));
  EXPECT_TRUE(Contains(error, rig_path + ":2: ")) << error;
  const std::string board_path = Write("hang_board.yaml", hang);
  EXPECT_FALSE(ReadBoard(board_path, &board, &error));
  EXPECT_TRUE(Contains(error, board_path + ":2: ")) << error;

  const fs::path em = fs::path(Dir()) / "easymocap_hang";
  fs::create_directories(em);
  std::ofstream(em / "intri.yml") << hang;
  std::ofstream(em / "extri.yml") << hang;
  EXPECT_FALSE(ReadRigAs(em.string(), RigFormat::kEasyMocap, {}, &rig, &error));
  EXPECT_TRUE(Contains(error, (em / "intri.yml").string() + ":2: ")) << error;
}

TEST(BoardValidation, ImplausibleSizesAreRefused) {
  const std::string huge_square =
      Write("huge_square.yaml",
            "%YAML:1.0\n---\ntype: charuco\nsquares_x: 5\nsquares_y: 7\nsquare_size: 10.\n"
            "marker_size: 7.\ndictionary: DICT_4X4_50\n");
  Board board;
  std::string error;
  EXPECT_FALSE(ReadBoard(huge_square, &board, &error));
  EXPECT_TRUE(
      Contains(error, huge_square + ": board: square_size 10.000000 m is more than 2.000000 m"))
      << error;
  const std::string many = Write("many.yaml",
                                 "%YAML:1.0\n---\ntype: chessboard\ninner_corners_x: "
                                 "100000\ninner_corners_y: 6\nsquare_size: 0.02\n");
  EXPECT_FALSE(ReadBoard(many, &board, &error));
  EXPECT_TRUE(Contains(error, many + ": board: 100000 x 6 inner corners")) << error;
  const std::string inf = Write("inf.yaml",
                                "%YAML:1.0\n---\ntype: chessboard\ninner_corners_x: "
                                "9\ninner_corners_y: 6\nsquare_size: .Inf\n");
  EXPECT_FALSE(ReadBoard(inf, &board, &error));
  EXPECT_TRUE(Contains(error, inf + ": board: square_size must be positive and finite")) << error;
}

TEST(BoardValidation, TenMetreBoardAt2400DpiIsRefusedBeforeRendering) {
  Board board;
  board.type = "charuco";
  board.squares_x = 5;
  board.squares_y = 7;
  board.square_size = 2.0;  // a 10 m x 14 m board
  board.marker_size = 1.4;
  board.dictionary = "DICT_4X4_50";
  std::string error;
  EXPECT_FALSE(CheckPrintSize(board, 2400, 0.01, &error));
  EXPECT_TRUE(Contains(error, "a 10000 x 14000 mm board (+10 mm margin) at 2400 dpi")) << error;
  EXPECT_TRUE(Contains(error, "use --dpi ")) << error;
  EXPECT_THROW(RenderBoardForPrint(board, 2400, 0.01), std::invalid_argument);
  // The dpi it proposes fits.
  const int dpi = std::stoi(error.substr(error.find("use --dpi ") + 10));
  EXPECT_TRUE(CheckPrintSize(board, dpi, 0.01, &error)) << error;
  board.square_size = 0.04;
  board.marker_size = 0.03;
  EXPECT_TRUE(CheckPrintSize(board, 2400, 0.01, &error)) << error;
}

}  // namespace
}  // namespace mvcap
