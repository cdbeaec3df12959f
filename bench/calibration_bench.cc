// calibration/: board detection throughput (frames per second) and the bundle
// adjustment of an 8-camera ring.

#include <benchmark/benchmark.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "calibration/board_detector.h"
#include "calibration/board_image.h"
#include "calibration/rig_calibrator.h"
#include "tests/support/calibration_ring.h"

namespace mvcap {
namespace {

Board CharucoBoard() {
  Board b;
  b.squares_x = 7;
  b.squares_y = 5;
  b.square_size = 0.1;
  b.marker_size = 0.075;
  return b;
}

// A board rendered with a perspective homography into a w x h grey image with noise.
cv::Mat RenderedView(const Board& b, int w, int h) {
  const int pps = 100;
  const cv::Mat tex = RenderBoardImage(b, pps);
  const double s = 0.55 * w / b.SizeM().x();  // px per metre
  cv::Mat H = (cv::Mat_<double>(3, 3) << s, 0.1 * s, 0.2 * w, -0.05 * s, s, 0.2 * h, 0.2, 0.1, 1);
  cv::Mat A = (cv::Mat_<double>(3, 3) << pps / b.square_size, 0, -0.5, 0, pps / b.square_size, -0.5,
               0, 0, 1);
  cv::Mat img;
  cv::warpPerspective(tex, img, H * A.inv(), cv::Size(w, h), cv::INTER_AREA, cv::BORDER_CONSTANT,
                      cv::Scalar(140));
  cv::Mat noise(img.size(), CV_8S);
  cv::randn(noise, 0, 3);
  cv::add(img, noise, img, cv::noArray(), CV_8U);
  return img;
}

void BM_DetectCharuco1280x720(benchmark::State& state) {
  const Board b = CharucoBoard();
  const cv::Mat img = RenderedView(b, 1280, 720);
  cv::Mat bgr;
  cv::cvtColor(img, bgr, cv::COLOR_GRAY2BGR);
  for (auto _ : state) {
    BoardDetection d = DetectBoard(b, bgr);
    if (!d.ok()) state.SkipWithError(("not detected: " + d.rejected).c_str());
    benchmark::DoNotOptimize(d);
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DetectCharuco1280x720)->Unit(benchmark::kMillisecond);

void BM_DetectCharucoNoBoard1280x720(benchmark::State& state) {
  const Board b = CharucoBoard();
  cv::Mat img(720, 1280, CV_8UC1);
  cv::randu(img, 0, 255);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 3);
  for (auto _ : state) benchmark::DoNotOptimize(DetectBoard(b, img));
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DetectCharucoNoBoard1280x720)->Unit(benchmark::kMillisecond);

void BM_DetectChessboardSB640x480(benchmark::State& state) {
  Board b;
  b.type = "chessboard";
  b.inner_corners_x = 9;
  b.inner_corners_y = 6;
  b.square_size = 0.025;
  const cv::Mat img = RenderedView(b, 640, 480);
  for (auto _ : state) benchmark::DoNotOptimize(DetectBoard(b, img));
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DetectChessboardSB640x480)->Unit(benchmark::kMillisecond);

// The calibration tests' ring (tests/support/calibration_ring.h): 8 cameras on a 3 m ring facing
// the centre, 200 board poses, 0.05 px corner noise.
void BM_CalibrateRing8Cameras(benchmark::State& state) {
  std::mt19937 rng(42);
  std::vector<Rigid3d> world_from_board;
  const Board board = RingBoard();
  const std::vector<Camera> cameras = RingCameras(&rng);
  const TakeDetections det = Observe(board, cameras, 200, &rng, &world_from_board);
  RigCalibrationOptions options;
  options.num_threads = 2;
  for (auto _ : state) {
    Rig rig;
    RigCalibrationSummary summary;
    std::string error;
    if (!CalibrateRig(board, det, options, &rig, &summary, &error))
      state.SkipWithError(error.c_str());
    state.counters["rms_px"] = summary.rms_px;
  }
}
BENCHMARK(BM_CalibrateRing8Cameras)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace mvcap
