// Boards: board.yaml, the frame of OpenCV 4.6's CharucoBoard, the rendered pattern, and corner
// detection accuracy on boards rendered with a known homography.

#include "calibration/board.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "calibration/board_detector.h"
#include "calibration/board_image.h"

namespace mvcap {
namespace {

Board Charuco(int sx, int sy) {
  Board b;
  b.squares_x = sx;
  b.squares_y = sy;
  b.square_size = 0.04;
  b.marker_size = 0.03;
  return b;
}

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / (name + "-" + std::to_string(::getpid())))
      .string();
}

TEST(Board, CornersMatchOpenCvCharucoBoard) {
  for (const auto& [sx, sy] : {std::pair{5, 7}, std::pair{4, 5}, std::pair{8, 6}}) {
    const Board b = Charuco(sx, sy);
    const auto cv_board = cv::aruco::CharucoBoard::create(
        sx, sy, static_cast<float>(b.square_size), static_cast<float>(b.marker_size),
        cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_1000));
    const Eigen::MatrixX3d corners = b.CornersInBoard();
    ASSERT_EQ(corners.rows(), static_cast<int>(cv_board->chessboardCorners.size()));
    for (int k = 0; k < corners.rows(); ++k) {
      EXPECT_NEAR(corners(k, 0), cv_board->chessboardCorners[k].x, 1e-6);
      EXPECT_NEAR(corners(k, 1), cv_board->chessboardCorners[k].y, 1e-6);
      EXPECT_EQ(corners(k, 2), 0.0);
    }
    const Eigen::MatrixX3d markers = b.MarkerCornersInBoard();
    ASSERT_EQ(markers.rows(), static_cast<int>(4 * cv_board->objPoints.size()));
    for (size_t m = 0; m < cv_board->objPoints.size(); ++m)
      for (int k = 0; k < 4; ++k) {
        EXPECT_NEAR(markers(4 * m + k, 0), cv_board->objPoints[m][k].x, 1e-6);
        EXPECT_NEAR(markers(4 * m + k, 1), cv_board->objPoints[m][k].y, 1e-6);
      }
    EXPECT_NEAR(b.SizeM().x(), sx * 0.04, 1e-12);
    EXPECT_NEAR(b.SizeM().y(), sy * 0.04, 1e-12);
  }
}

TEST(Board, ChessboardCornersRowMajorFromTopLeft) {
  Board b;
  b.type = "chessboard";
  b.inner_corners_x = 9;
  b.inner_corners_y = 6;
  b.square_size = 0.025;
  const Eigen::MatrixX3d c = b.CornersInBoard();
  ASSERT_EQ(c.rows(), 54);
  EXPECT_NEAR(c(0, 0), 0.025, 1e-12);
  EXPECT_NEAR(c(1, 0), 0.05, 1e-12);
  EXPECT_NEAR(c(9, 1), 0.05, 1e-12);
  EXPECT_NEAR(b.SizeM().x(), 0.25, 1e-12);
  EXPECT_NEAR(b.SizeM().y(), 0.175, 1e-12);
}

TEST(Board, CheckRejectsInconsistentBoards) {
  Board b = Charuco(5, 7);
  EXPECT_NO_THROW(b.Check());
  b.marker_size = 0.05;
  EXPECT_THROW(b.Check(), std::invalid_argument);
  b = Charuco(5, 7);
  b.dictionary = "DICT_9X9_1";
  EXPECT_THROW(b.Check(), std::invalid_argument);
  b = Charuco(40, 40);
  b.dictionary = "DICT_4X4_50";
  EXPECT_THROW(b.Check(), std::invalid_argument);
  b.type = "circles";
  EXPECT_THROW(b.Check(), std::invalid_argument);
}

TEST(Board, YamlRoundTripsWithTheDocumentedKeys) {
  Board b = Charuco(4, 5);
  b.square_size = 0.054;
  b.marker_size = 0.0405;
  b.inverted = true;
  b.legacy_pattern = true;
  const std::string path = TempPath("board.yaml");
  std::string error;
  ASSERT_TRUE(WriteBoard(path, b, &error)) << error;
  Board r;
  ASSERT_TRUE(ReadBoard(path, &r, &error)) << error;
  EXPECT_EQ(r.type, "charuco");
  EXPECT_EQ(r.squares_x, 4);
  EXPECT_EQ(r.squares_y, 5);
  EXPECT_DOUBLE_EQ(r.square_size, 0.054);
  EXPECT_DOUBLE_EQ(r.marker_size, 0.0405);
  EXPECT_EQ(r.dictionary, "DICT_4X4_1000");
  EXPECT_TRUE(r.inverted);
  EXPECT_TRUE(r.legacy_pattern);
  // The keys as another tool would write them (cv2.FileStorage).
  cv::FileStorage fs(path, cv::FileStorage::READ);
  EXPECT_EQ(static_cast<int>(fs["squares_x"]), 4);
  EXPECT_EQ(static_cast<int>(fs["inverted"]), 1);
  fs.release();
  std::filesystem::remove(path);
}

Board DoubleSided() {
  Board b = Charuco(5, 7);
  b.dictionary = "DICT_4X4_50";
  b.back_first_marker_id = 17;
  b.thickness = 0.005;
  return b;
}

TEST(Board, DoubleSidedYamlKeepsTheSingleSidedKeysAndAddsTheBack) {
  std::string error;
  // A single-sided board file carries exactly the documented keys (docs/conventions.md).
  const std::string single = TempPath("single.yaml");
  ASSERT_TRUE(WriteBoard(single, Charuco(5, 7), &error)) << error;
  {
    cv::FileStorage fs(single, cv::FileStorage::READ);
    EXPECT_TRUE(fs["back_first_marker_id"].empty());
    EXPECT_TRUE(fs["thickness"].empty());
  }
  Board r;
  ASSERT_TRUE(ReadBoard(single, &r, &error)) << error;
  EXPECT_FALSE(r.IsDoubleSided());
  EXPECT_EQ(r.NumSides(), 1);
  const std::string path = TempPath("double.yaml");
  ASSERT_TRUE(WriteBoard(path, DoubleSided(), &error)) << error;
  ASSERT_TRUE(ReadBoard(path, &r, &error)) << error;
  EXPECT_TRUE(r.IsDoubleSided());
  EXPECT_EQ(r.back_first_marker_id, 17);
  EXPECT_DOUBLE_EQ(r.thickness, 0.005);
  std::filesystem::remove(single);
  std::filesystem::remove(path);
}

TEST(Board, BackCornersAreTheFrontTurnedAboutY) {
  const Board b = DoubleSided();
  const int C = b.NumCornersPerSide();
  ASSERT_EQ(C, 24);
  EXPECT_EQ(b.NumMarkersPerSide(), 17);
  ASSERT_EQ(b.NumCorners(), 2 * C);
  const Eigen::MatrixX3d all = b.CornersInBoard();
  const Eigen::MatrixX3d side = b.CornersInSide();
  for (int k = 0; k < C; ++k) {
    EXPECT_EQ(b.SideOfCorner(k), 0);
    EXPECT_EQ(b.SideOfCorner(C + k), 1);
    EXPECT_NEAR((all.row(k) - side.row(k)).norm(), 0, 1e-12);
    // Back corner k, seen from behind, sits at (width - x_k, y_k, thickness).
    EXPECT_NEAR(all(C + k, 0), b.SizeM().x() - side(k, 0), 1e-12);
    EXPECT_NEAR(all(C + k, 1), side(k, 1), 1e-12);
    EXPECT_NEAR(all(C + k, 2), b.thickness, 1e-12);
  }
  // The back's own -z (its printed side) is the board's +z.
  EXPECT_NEAR(
      (b.BoardFromSide(1).rotation * Eigen::Vector3d::UnitZ() + Eigen::Vector3d::UnitZ()).norm(), 0,
      1e-12);
  Board bad = b;
  bad.back_first_marker_id = 10;  // overlaps the front's 0..16
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad.back_first_marker_id = 40;  // 40..56 do not fit in DICT_4X4_50
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad.back_first_marker_id = 17;
  bad.thickness = -0.001;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

TEST(Board, ReadNamesFileAndMissingKey) {
  const std::string path = TempPath("bad_board.yaml");
  {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    fs << "type"
       << "charuco"
       << "squares_x" << 5 << "square_size" << 0.04;
  }
  Board b;
  std::string error;
  EXPECT_FALSE(ReadBoard(path, &b, &error));
  EXPECT_NE(error.find(path), std::string::npos);
  EXPECT_NE(error.find("squares_y"), std::string::npos) << error;
  EXPECT_FALSE(ReadBoard(path + ".missing", &b, &error));
  std::filesystem::remove(path);
}

TEST(BoardImage, CoversTheBoardExactlyWithSquaresOnThePixelGrid) {
  const Board b = Charuco(5, 7);
  const int pps = 60;
  const cv::Mat img = RenderBoardImage(b, pps);
  ASSERT_EQ(img.cols, 5 * pps);
  ASSERT_EQ(img.rows, 7 * pps);
  ASSERT_EQ(img.type(), CV_8UC1);
  // Top-left square black (OpenCV 4.6 layout), its right neighbour white at the border
  // where the marker's white margin is.
  EXPECT_EQ(cv::countNonZero(img(cv::Rect(0, 0, pps, pps))), 0);
  EXPECT_EQ(img.at<uint8_t>(1, pps + 1), 255);
  // Same pixels as OpenCV's own drawing where the marker cell boundaries fall on pixels.
  const auto cv_board = cv::aruco::CharucoBoard::create(
      5, 7, 0.04f, 0.03f, cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_1000));
  cv::Mat ref;
  cv_board->draw(cv::Size(5 * 48, 7 * 48), ref, 0, 1);  // 48 px squares: 36 px markers, 6 px bits
  const cv::Mat mine = RenderBoardImage(b, 48);
  EXPECT_LT(cv::norm(mine, ref, cv::NORM_L1) / 255.0, 0.001 * mine.total());
  Board inv = b;
  inv.inverted = true;
  EXPECT_EQ(cv::norm(255 - RenderBoardImage(inv, 48), mine, cv::NORM_INF), 0);
}

// Renders the board with homography H (board metres -> image px) by 4x supersampling.
cv::Mat RenderWarped(const Board& b, const cv::Mat& H, cv::Size size, int pps, double noise_sigma,
                     uint64_t seed, int side = 0) {
  const cv::Mat tex = RenderBoardImage(b, pps, side);
  const int k = 4;
  // texture pixel coordinates t = A * board, hi-res image coordinates = S * low-res coordinates.
  cv::Mat A = (cv::Mat_<double>(3, 3) << pps / b.square_size, 0, -0.5, 0, pps / b.square_size, -0.5,
               0, 0, 1);
  cv::Mat S = (cv::Mat_<double>(3, 3) << k, 0, 0.5 * k - 0.5, 0, k, 0.5 * k - 0.5, 0, 0, 1);
  const cv::Mat H_hi = S * H * A.inv();
  cv::Mat hi;
  cv::warpPerspective(tex, hi, H_hi, cv::Size(size.width * k, size.height * k), cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar(160));
  cv::Mat lo;
  cv::resize(hi, lo, size, 0, 0, cv::INTER_AREA);
  cv::Mat noisy;
  lo.convertTo(noisy, CV_32F);
  cv::RNG rng(seed);
  cv::Mat n(noisy.size(), CV_32F);
  rng.fill(n, cv::RNG::NORMAL, 0, noise_sigma);
  noisy += n;
  noisy.convertTo(lo, CV_8U);
  return lo;
}

TEST(BoardDetector, CharucoCornersAccurateOnRenderedBoards) {
  const Board b = Charuco(7, 5);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> errors;
  int detected = 0;
  for (int trial = 0; trial < 12; ++trial) {
    // A homography of a tilted board: rotate, scale, perspective.
    const double scale = 1400 + 300 * u(rng);  // px per metre
    const double a = 0.3 * u(rng);
    cv::Mat H = (cv::Mat_<double>(3, 3) << scale * std::cos(a), -scale * std::sin(a),
                 120 + 40 * u(rng), scale * std::sin(a), scale * std::cos(a), 100 + 40 * u(rng),
                 0.4 * u(rng), 0.4 * u(rng), 1);
    const cv::Mat img = RenderWarped(b, H, cv::Size(640, 480), 80, 2.0, 100 + trial);
    const BoardDetection d = DetectBoard(b, img);
    if (!d.ok()) continue;
    ++detected;
    const Eigen::MatrixX3d corners = b.CornersInBoard();
    for (size_t k = 0; k < d.ids.size(); ++k) {
      std::vector<cv::Point2d> in = {{corners(d.ids[k], 0), corners(d.ids[k], 1)}}, out;
      cv::perspectiveTransform(in, out, H);
      errors.push_back(std::hypot(out[0].x - d.corners_px[k].x(), out[0].y - d.corners_px[k].y()));
    }
  }
  ASSERT_GE(detected, 10);
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2];
  const double p95 = errors[errors.size() * 95 / 100];
  std::printf("ChArUco corner error on renders: median %.3f px, 95%% %.3f px over %zu corners\n",
              median, p95, errors.size());
  // Target: cornerSubPix refinement brings the median to about 0.1 px.
  EXPECT_LT(median, 0.15);
  EXPECT_LT(p95, 0.5);
}

TEST(BoardDetector, EachSideOfADoubleSidedBoardIsDetectedWithItsIds) {
  const Board b = DoubleSided();
  const int C = b.NumCornersPerSide();
  const cv::Mat H = (cv::Mat_<double>(3, 3) << 1500, 100, 150, -80, 1450, 40, 0.1, 0.2, 1);
  for (int side = 0; side < 2; ++side) {
    const cv::Mat img = RenderWarped(b, H, cv::Size(640, 480), 60, 1.0, 5 + side, side);
    const BoardDetection d = DetectBoard(b, img);
    ASSERT_TRUE(d.ok()) << "side " << side << ": " << d.rejected;
    EXPECT_EQ(d.ids.size(), static_cast<size_t>(C)) << "side " << side;
    const Eigen::MatrixX3d own = b.CornersInSide();
    for (size_t k = 0; k < d.ids.size(); ++k) {
      EXPECT_EQ(b.SideOfCorner(d.ids[k]), side);
      // H maps the side's own frame to the image.
      std::vector<cv::Point2d> in = {{own(d.ids[k] % C, 0), own(d.ids[k] % C, 1)}}, out;
      cv::perspectiveTransform(in, out, H);
      EXPECT_LT(std::hypot(out[0].x - d.corners_px[k].x(), out[0].y - d.corners_px[k].y()), 0.5);
    }
  }
  // The single-sided definition of the same board does not mistake the back for the front.
  Board single = b;
  single.back_first_marker_id = -1;
  EXPECT_FALSE(DetectBoard(single, RenderWarped(b, H, cv::Size(640, 480), 60, 1.0, 9, 1)).ok());
}

// What `mvcap board` prints for a double-sided board: the front page and the back page, each
// detected as its own side with its own ids (the back page is what a camera behind the board
// sees once it is glued on as the command says).
TEST(BoardImage, PrintedPagesOfADoubleSidedBoardAreDetectedAsTheirSides) {
  const Board b = DoubleSided();
  for (int side = 0; side < 2; ++side) {
    cv::Mat page = RenderBoardForPrint(b, 50, 0.02, side);
    ASSERT_FALSE(page.empty());
    cv::resize(page, page, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    const BoardDetection d = DetectBoard(b, page);
    ASSERT_TRUE(d.ok()) << "side " << side << ": " << d.rejected;
    EXPECT_EQ(d.ids.size(), static_cast<size_t>(b.NumCornersPerSide())) << "side " << side;
    for (int id : d.ids) EXPECT_EQ(b.SideOfCorner(id), side);
  }
}

TEST(BoardDetector, InvertedBoardIsDetected) {
  Board b = Charuco(4, 5);
  b.inverted = true;
  cv::Mat H = (cv::Mat_<double>(3, 3) << 1800, 0, 100, 0, 1800, 60, 0, 0, 1);
  const cv::Mat img = RenderWarped(b, H, cv::Size(640, 480), 80, 1.0, 9);
  const BoardDetection d = DetectBoard(b, img);
  EXPECT_TRUE(d.ok()) << d.rejected;
  EXPECT_EQ(d.ids.size(), 12u);
  Board plain = b;
  plain.inverted = false;
  EXPECT_FALSE(DetectBoard(plain, img).ok());
}

TEST(BoardDetector, RejectionsCarryAReason) {
  const Board b = Charuco(7, 5);
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  EXPECT_EQ(DetectBoard(b, blank).rejected, "board not found");
  cv::Mat H = (cv::Mat_<double>(3, 3) << 1500, 0, 60, 0, 1500, 60, 0, 0, 1);
  const cv::Mat img = RenderWarped(b, H, cv::Size(640, 480), 80, 1.0, 3);
  cv::Mat blurred;
  cv::GaussianBlur(img, blurred, cv::Size(0, 0), 4.0);
  const BoardDetection sharp = DetectBoard(b, img);
  EXPECT_TRUE(sharp.ok()) << sharp.rejected;
  const BoardDetection db = DetectBoard(b, blurred);
  std::printf("sharpness: %.3f sharp, %.3f blurred\n", sharp.sharpness, db.sharpness);
  EXPECT_LT(db.sharpness, 0.5 * sharp.sharpness);
  if (!db.ids.empty()) {
    EXPECT_NE(db.rejected.find("blurred"), std::string::npos) << db.rejected;
  }
  // A board definition with other square counts: too few or inconsistent corners.
  BoardDetectorOptions strict;
  strict.min_corners = 30;
  const BoardDetection few = DetectBoard(b, img(cv::Rect(0, 0, 300, 480)).clone(), strict);
  EXPECT_NE(few.rejected.find("too few corners"), std::string::npos) << few.rejected;
}

}  // namespace
}  // namespace mvcap
