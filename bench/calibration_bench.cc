// calibration/: board detection throughput (frames per second) and the bundle
// adjustment of an 8-camera ring.

#include <benchmark/benchmark.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "calibration/board_detector.h"
#include "calibration/board_image.h"
#include "calibration/rig_calibrator.h"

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
  cv::Mat A = (cv::Mat_<double>(3, 3) << pps / b.square_size, 0, -0.5, 0, pps / b.square_size, -0.5, 0, 0, 1);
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
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DetectCharuco1280x720)->Unit(benchmark::kMillisecond);

void BM_DetectCharucoNoBoard1280x720(benchmark::State& state) {
  const Board b = CharucoBoard();
  cv::Mat img(720, 1280, CV_8UC1);
  cv::randu(img, 0, 255);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 3);
  for (auto _ : state) benchmark::DoNotOptimize(DetectBoard(b, img));
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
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
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DetectChessboardSB640x480)->Unit(benchmark::kMillisecond);

// 8 cameras on a 3 m ring facing the centre; 200 board poses; 0.05 px corner noise.
TakeDetections RingObservations() {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> noise(0, 0.05);
  const Board board = CharucoBoard();
  std::vector<Camera> cams;
  for (int i = 0; i < 8; ++i) {
    const double a = 2 * M_PI * i / 8;
    const Eigen::Vector3d c(3 * std::cos(a), 3 * std::sin(a), 1.6);
    const Eigen::Vector3d z = (Eigen::Vector3d(0, 0, 1) - c).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    Eigen::Matrix3d R;
    R.row(0) = x;
    R.row(1) = z.cross(x);
    R.row(2) = z;
    Camera cam;
    cam.name = "cam0" + std::to_string(i);
    cam.image_width = 800;
    cam.image_height = 600;
    cam.K << 700, 0, 400, 0, 700, 300, 0, 0, 1;
    cam.dist = {-0.1, 0.03, 0, 0, 0};
    cam.cam_from_world = Rigid3d(R, -R * c);
    cams.push_back(cam);
  }
  const int frames = 200;
  TakeDetections det;
  det.num_frames = frames;
  for (const Camera& c : cams) {
    det.camera_names.push_back(c.name);
    det.image_widths.push_back(c.image_width);
    det.image_heights.push_back(c.image_height);
    det.per_camera.emplace_back(frames);
  }
  const Eigen::MatrixX3d corners = board.CornersInBoard();
  for (int f = 0; f < frames; ++f) {
    const double heading = M_PI * u(rng), tilt = 0.8 * u(rng);
    const Eigen::Vector3d bz = -Eigen::Vector3d(std::cos(heading) * std::cos(tilt),
                                                std::sin(heading) * std::cos(tilt), std::sin(tilt));
    const Eigen::Vector3d bx =
        Eigen::AngleAxisd(0.8 * u(rng), bz) * Eigen::Vector3d::UnitZ().cross(bz).normalized();
    Eigen::Matrix3d R;
    R.col(0) = bx;
    R.col(1) = bz.cross(bx);
    R.col(2) = bz;
    const Eigen::Vector3d pos(1.5 * u(rng), 1.5 * u(rng), 1.1 + 0.6 * u(rng));
    const Rigid3d wfb(R, pos - R * Eigen::Vector3d(0.35, 0.25, 0));
    for (size_t c = 0; c < cams.size(); ++c) {
      BoardDetection& d = det.per_camera[c][f];
      if ((cams[c].cam_from_world * wfb).Inverse().translation.z() > -0.3) {
        d.rejected = "board not found";
        continue;
      }
      for (int k = 0; k < corners.rows(); ++k) {
        const auto px = cams[c].Project(wfb * Eigen::Vector3d(corners.row(k).transpose()));
        if (!px || !cams[c].InImage(*px)) continue;
        d.ids.push_back(k);
        d.corners_px.push_back(*px + Eigen::Vector2d(noise(rng), noise(rng)));
      }
      if (d.ids.size() < 6) d = BoardDetection{{}, {}, "too few corners"};
    }
  }
  return det;
}

void BM_CalibrateRing8Cameras(benchmark::State& state) {
  const TakeDetections det = RingObservations();
  RigCalibrationOptions options;
  options.num_threads = 2;
  for (auto _ : state) {
    Rig rig;
    RigCalibrationSummary summary;
    std::string error;
    if (!CalibrateRig(CharucoBoard(), det, options, &rig, &summary, &error)) state.SkipWithError(error.c_str());
    state.counters["rms_px"] = summary.rms_px;
  }
}
BENCHMARK(BM_CalibrateRing8Cameras)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace mvcap
