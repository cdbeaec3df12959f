// Rasterizer and image-formation speed at 640 x 480 (single thread).
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "calibration/camera.h"
#include "render/planar_texture.h"
#include "render/primitives.h"
#include "render/rasterizer.h"
#include "render/scene.h"

namespace mvcap {
namespace {

Camera BenchCamera() {
  Camera camera;
  camera.name = "bench";
  camera.image_width = 640;
  camera.image_height = 480;
  camera.K << 520.0, 0, 322.3, 0, 518.5, 241.7, 0, 0, 1;
  camera.dist = {-0.28, 0.09, 0.0008, -0.0005, -0.012};
  // At (0.8, -3.5, 1.4) looking at (0, 0, 0.9).
  const Eigen::Vector3d eye(0.8, -3.5, 1.4), target(0, 0, 0.9);
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R << x.transpose(), y.transpose(), z.transpose();
  camera.cam_from_world = Rigid3d(R, -(R * eye));
  return camera;
}

// A body-sized noisy ellipsoid standing on the floor: 4096 faces (rings 33) or 29952 (rings 118).
TriMesh BenchBody(int64_t faces) {
  TriMesh m = faces < 10000
                  ? MakeEllipsoidMesh(Eigen::Vector3d(0.25, 0.15, 0.88), 33, 64, 0.03, 2)
                  : MakeEllipsoidMesh(Eigen::Vector3d(0.25, 0.15, 0.88), 118, 128, 0.03, 2);
  m.V.col(2).array() += 0.9;
  return m;
}

void BM_RasterizeSilhouette(benchmark::State& state) {
  const Camera camera = BenchCamera();
  const TriMesh body = BenchBody(state.range(0));
  cv::Mat mask;
  for (auto _ : state) {
    RasterizeSilhouette(camera, body.V, body.F, RasterOptions(), &mask);
    benchmark::DoNotOptimize(mask.data);
  }
  state.counters["faces"] = static_cast<double>(body.F.rows());
  state.counters["pixels"] = cv::countNonZero(mask);
}
BENCHMARK(BM_RasterizeSilhouette)->Arg(4096)->Arg(30000)->Unit(benchmark::kMillisecond);

void BM_RasterizeFull(benchmark::State& state) {
  const Camera camera = BenchCamera();
  const TriMesh body = BenchBody(state.range(0));
  Eigen::VectorXi labels = Eigen::VectorXi::Zero(body.F.rows());
  RasterBuffers buffers;
  for (auto _ : state) {
    Rasterize(camera, body.V, body.F, labels, RasterOptions(), &buffers);
    benchmark::DoNotOptimize(buffers.depth.data);
  }
  state.counters["faces"] = static_cast<double>(body.F.rows());
}
BENCHMARK(BM_RasterizeFull)->Arg(4096)->Arg(30000)->Unit(benchmark::kMillisecond);

void BM_RenderFrame(benchmark::State& state) {
  const Camera camera = BenchCamera();
  const TriMesh body = BenchBody(state.range(0));
  Eigen::VectorXi labels(body.F.rows());
  for (int f = 0; f < labels.size(); ++f) labels[f] = (f / 128) % 19;
  const SceneRenderer renderer(camera, SceneRenderer::Options());
  cv::Mat bgr, silhouette;
  uint64_t seed = 0;
  for (auto _ : state) {
    renderer.RenderFrame(body.V, body.F, labels, Eigen::MatrixX3d(), ++seed, &bgr, &silhouette);
    benchmark::DoNotOptimize(bgr.data);
  }
}
BENCHMARK(BM_RenderFrame)->Arg(4096)->Arg(30000)->Unit(benchmark::kMillisecond);

// A 0.6 m x 0.45 m chessboard texture (480 x 360 texels) at 1.3 m, 4 x 4 samples per pixel.
void BM_RenderPlanarTexture(benchmark::State& state) {
  Camera camera = BenchCamera();
  camera.cam_from_world = Rigid3d();
  cv::Mat texture(360, 480, CV_8U, cv::Scalar(255));
  for (int r = 0; r < 9; ++r)
    for (int c = 0; c < 12; ++c)
      if ((r + c) % 2) texture(cv::Rect(c * 40, r * 40, 40, 40)).setTo(0);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.6, 0.8, 0).normalized()).toRotationMatrix();
  const Rigid3d world_from_plane(R, Eigen::Vector3d(-0.3, -0.2, 1.3));
  cv::Mat image(480, 640, CV_8UC3, cv::Scalar::all(128));
  int covered = 0;
  for (auto _ : state) {
    const cv::Mat coverage = RenderPlanarTexture(camera, world_from_plane, texture, 0.6, 0.45,
                                                 PlanarTextureOptions(), &image);
    covered = cv::countNonZero(coverage);
  }
  state.counters["pixels"] = covered;
}
BENCHMARK(BM_RenderPlanarTexture)->Unit(benchmark::kMillisecond);

void BM_SceneRendererPrecompute(benchmark::State& state) {
  const Camera camera = BenchCamera();
  for (auto _ : state) {
    const SceneRenderer renderer(camera, SceneRenderer::Options());
    benchmark::DoNotOptimize(renderer.RoomRadiance().data);
  }
}
BENCHMARK(BM_SceneRendererPrecompute)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace mvcap
