// texture/ on the performance fixture (testdata/performance, ground-truth geometry: the template
// skinned with performance_gt/poses.json): static texture of 60 frames from 8 cameras and
// dynamic atlases per frame, at 1024 and 2048 texels. Silhouettes: the mesh's own coverage
// (silhouette extraction is the tracker's cost, timed in `mvcap texture`'s report). Wall time and
// the process's CPU time over all threads (the figure to compare across machine loads).

#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>

#include "calibration/rig.h"
#include "capture/take.h"
#include "deform/skinned_mesh.h"
#include "studio/fixture_poses.h"
#include "texture/atlas.h"
#include "texture/take_texturing.h"
#include "texture/texel_map.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;
const fs::path kFixtures = MVCAP_TESTDATA_DIR;

struct Fixture {
  Rig rig;
  Take take;
  SkinnedMesh body;
  std::vector<Eigen::MatrixX3d> V;
  std::vector<int> frames;
};

const Fixture& GetFixture() {
  static const Fixture* fixture = [] {
    auto* f = new Fixture;
    std::string error;
    if (!ReadRig((kFixtures / "rig.yaml").string(), &f->rig, &error) ||
        !ReadTake((kFixtures / "performance").string(), ReadTakeOptions(), &f->take, &error) ||
        !ReadSkinnedMesh((kFixtures / "bodies" / "template.ply").string(),
                         (kFixtures / "bodies" / "template.json").string(), &f->body, &error))
      throw std::runtime_error(error);
    std::vector<FixturePose> poses;
    if (!ReadFixturePoses((kFixtures / "performance_gt" / "poses.json").string(), &poses, &error))
      throw std::runtime_error(error);
    for (const FixturePose& p : poses) {
      f->frames.push_back(p.frame);
      f->V.push_back(SkinVertices(f->body, p.pose));
    }
    return f;
  }();
  return *fixture;
}

/// FNV-1a over bytes, continuing from `h`: a checksum of the outputs, printed so that a faster
/// build can be compared with a slower one bit for bit.
uint64_t Fnv1a(const void* data, size_t bytes, uint64_t h) {
  const auto* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

void RunTexturing(benchmark::State& state, bool dynamic, ColourMethod method) {
  const Fixture& fx = GetFixture();
  const int size = state.range(0);
  AtlasOptions ao;
  ao.size_texels = size;
  std::vector<Eigen::Vector3d> centres;
  for (const Camera& c : fx.rig.cameras) centres.push_back(c.CenterInWorld());
  TriMesh first{fx.V[0], fx.body.mesh.F};
  const Atlas atlas = BuildAtlas(
      first, ChartDirectionsFromCameras(centres, fx.V[0].colwise().mean().transpose()), ao);
  const TexelMap map = BuildTexelMap(atlas, first.F.rows());
  const PaddingPlan padding = BuildPaddingPlan(map, ao.padding_texels + 1.0);
  TakeTexturingInput in;
  in.take = &fx.take;
  in.cameras = fx.rig.cameras;
  for (size_t c = 0; c < fx.rig.cameras.size(); ++c) in.take_camera.push_back(c);
  in.F = first.F;
  in.frames = fx.frames;
  in.V = fx.V;
  in.map = &map;
  in.atlas = &atlas;  // seam levelling, as mvcap texture does by default
  TakeTexturingOptions o;
  o.dynamic = dynamic;
  o.colour.method = method;
  cv::Mat atlas_image;
  uint64_t dynamic_checksum = 14695981039346656037ull;
  DynamicFrameSink sink = [&](int, const std::vector<cv::Vec3b>& bgr, std::string*) {
    PaintAtlas(map, padding, bgr, cv::Vec3b(128, 128, 128), &atlas_image);
    dynamic_checksum = Fnv1a(bgr.data(), bgr.size() * sizeof(cv::Vec3b), dynamic_checksum);
    return true;
  };
  TakeTexturingResult result;
  for (auto _ : state) {
    std::string error;
    if (!TextureTake(in, o, sink, &result, &error)) state.SkipWithError(error.c_str());
  }
  state.counters["frames"] = result.frames;
  state.counters["texels"] = map.size();
  state.counters["coverage"] = result.coverage;
  state.counters["frames_per_s"] =
      benchmark::Counter(result.frames * state.iterations(), benchmark::Counter::kIsRate);
  for (const auto& [name, s] : result.timings_s) state.counters["s_" + name] = s;
  const uint64_t static_checksum =
      Fnv1a(result.static_bgr.data(), result.static_bgr.size() * sizeof(Eigen::Vector3f),
            Fnv1a(result.static_weight.data(), result.static_weight.size() * sizeof(float),
                  14695981039346656037ull));
  std::fprintf(stderr, "%s %s %d: static checksum %016llx, dynamic checksum %016llx\n",
               dynamic ? "dynamic" : "static", ColourMethodName(method), size,
               static_cast<unsigned long long>(static_checksum),
               static_cast<unsigned long long>(dynamic_checksum));
}

void BM_StaticTexture60Frames8Cameras(benchmark::State& state) {
  RunTexturing(state, false, ColourMethod::kViewSelection);
}
void BM_StaticTexture60Frames8CamerasBlend(benchmark::State& state) {
  RunTexturing(state, false, ColourMethod::kBlend);
}
void BM_DynamicTexture60Frames8Cameras(benchmark::State& state) {
  RunTexturing(state, true, ColourMethod::kViewSelection);
}

BENCHMARK(BM_StaticTexture60Frames8Cameras)
    ->Arg(2048)
    ->Arg(1024)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime()
    ->MeasureProcessCPUTime();
BENCHMARK(BM_StaticTexture60Frames8CamerasBlend)
    ->Arg(2048)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime()
    ->MeasureProcessCPUTime();
BENCHMARK(BM_DynamicTexture60Frames8Cameras)
    ->Arg(2048)
    ->Arg(1024)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

}  // namespace
}  // namespace mvcap

BENCHMARK_MAIN();
