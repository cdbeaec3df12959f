// Capture throughput with real GigE Vision traffic: N fake cameras (arv-fake-gv-camera-0.8 on
// 127.0.0.2..) recorded together through AravisSource + RunCapture + Recorder (FFV1).
// Needs root (loopback aliases) and aravis-tools. Reports per run: achieved rate per camera,
// CPU of this process and of the fake cameras (in cores), frames on disk (packets in the videos),
// counted drops, and the frame-id span, so that `uncounted` = span - (on disk + dropped) must be 0.
//
//   capture_bench --benchmark_filter='FakeCameras/8/60/0'   # the 60 s, 8-camera target
//   capture_bench --benchmark_filter='FakeCameras/8/20/5'   # -r 5 on every camera
//   capture_bench --benchmark_filter='KilledCamera'         # one camera killed mid-take

#include <benchmark/benchmark.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "capture/aravis_source.h"
#include "capture/capture_session.h"
#include "capture/recorder.h"
#include "capture/take.h"
#include "capture/video_writer.h"
#include "tests/support/fake_gv_camera.h"

namespace mvcap {
namespace {

struct Run {
  CaptureSummary summary;
  double fake_cpu_s = 0;
  int64_t on_disk = 0, dropped = 0, span = 0, uncounted = 0;
  bool take_ok = false;
  std::string take_error;
};

Run RecordFakeCameras(int n, double seconds, int loss, int packet_size, int kill_at_s,
                      std::string* error) {
  Run run;
  std::vector<std::unique_ptr<FakeGvCamera>> fakes;
  for (int k = 0; k < n; ++k) {
    FakeGvCameraOptions o;
    o.address = "127.0.0." + std::to_string(2 + k);
    o.serial = "BENCH" + std::to_string(2 + k);
    o.lost_packets_per_thousand = loss;
    auto fake = FakeGvCamera::Start(o, error);
    if (!fake) return run;
    fakes.push_back(std::move(fake));
  }
  std::vector<std::unique_ptr<FrameSource>> sources;
  std::vector<FrameSource*> raw;
  std::vector<RecorderCamera> cameras;
  for (const auto& fake : fakes) {
    AravisSourceOptions o;
    o.device = fake->address();
    o.packet_size = packet_size;
    auto source = AravisSource::Open(o, error);
    if (!source) return run;
    cameras.push_back(
        {source->name(), source->width(), source->height(), source->fps(), source->pixel_format()});
    raw.push_back(source.get());
    sources.push_back(std::move(source));
  }
  const std::string dir = (std::filesystem::temp_directory_path() /
                           ("mvcap_capture_bench_" + std::to_string(::getpid())))
                              .string();
  std::filesystem::remove_all(dir);
  auto recorder = Recorder::Open(dir, cameras, RecorderOptions{}, error);
  if (!recorder) return run;
  std::vector<double> cpu0;
  for (const auto& f : fakes) cpu0.push_back(f->CpuSeconds());
  CaptureOptions options;
  options.seconds = seconds;
  std::thread killer;
  if (kill_at_s > 0)
    killer = std::thread([&] {
      std::this_thread::sleep_for(std::chrono::seconds(kill_at_s));
      // Read its CPU before it goes.
      const double used = fakes.back()->CpuSeconds();
      if (used >= 0) run.fake_cpu_s += used - cpu0.back();
      cpu0.back() = -1;
      fakes.back()->Kill();
    });
  std::vector<double> cpu1(fakes.size(), 0);
  auto on_status = [&](const std::vector<CaptureCameraStatus>&) {
    for (size_t k = 0; k < fakes.size(); ++k) {
      const double c = fakes[k]->CpuSeconds();
      if (c >= 0) cpu1[k] = c;
    }
  };
  run.summary = RunCapture(raw, recorder.get(), options, on_status, nullptr);
  if (killer.joinable()) killer.join();
  for (size_t k = 0; k < fakes.size(); ++k) {
    const double c = fakes[k]->CpuSeconds();
    if (c >= 0) cpu1[k] = c;
    if (cpu0[k] >= 0) run.fake_cpu_s += cpu1[k] - cpu0[k];
  }
  Take take;
  ReadTakeOptions read_options;
  read_options.verify_frames =
      false;  // packets are counted below; a full decode of 8 x 1500 frames is slow
  run.take_ok = ReadTake(dir, read_options, &take, &run.take_error);
  for (size_t c = 0; c < run.summary.cameras.size(); ++c) {
    const CaptureCameraSummary& s = run.summary.cameras[c];
    std::string message;
    int64_t packets = CountVideoPackets(dir + "/" + s.name + ".mkv", &message);
    if (packets < 0) packets = 0;                              // header only: no frame
    const int in_take = run.take_ok ? take.Find(s.name) : -1;  // a camera with no frame is left out
    const int64_t dropped = in_take >= 0 ? take.cameras[in_take].dropped : s.dropped;
    run.on_disk += packets;
    run.dropped += dropped;
    run.span += s.span;
    run.uncounted += s.span - (packets + dropped);
    std::fprintf(stderr, "  %s: on disk %lld + dropped %lld = %lld, id span %lld, %.2f fps%s\n",
                 s.name.c_str(), static_cast<long long>(packets), static_cast<long long>(dropped),
                 static_cast<long long>(packets + dropped), static_cast<long long>(s.span),
                 s.achieved_fps, s.stopped ? (" STOPPED: " + s.error).c_str() : "");
  }
  std::filesystem::remove_all(dir);
  return run;  // fakes stop here (destructors: SIGTERM, SIGKILL, reap)
}

void Report(benchmark::State& state, const Run& run, double seconds) {
  const CaptureSummary& s = run.summary;
  std::fprintf(stderr, "%s", s.BriefReport().c_str());
  std::fprintf(stderr,
               "  fake cameras CPU %.1f s = %.2f cores; capture CPU %.2f cores; take %s%s\n",
               run.fake_cpu_s, run.fake_cpu_s / s.wall_s, s.cpu_s / s.wall_s,
               run.take_ok ? "reads back" : "UNREADABLE: ", run.take_error.c_str());
  double min_fps = 1e9, mean_fps = 0;
  for (const auto& c : s.cameras) {
    min_fps = std::min(min_fps, c.achieved_fps);
    mean_fps += c.achieved_fps / s.cameras.size();
  }
  state.counters["capture_cores"] = s.cpu_s / s.wall_s;
  state.counters["fake_cam_cores"] = run.fake_cpu_s / s.wall_s;
  state.counters["fps_mean"] = mean_fps;
  state.counters["fps_min"] = min_fps;
  state.counters["on_disk"] = static_cast<double>(run.on_disk);
  state.counters["dropped"] = static_cast<double>(run.dropped);
  state.counters["span"] = static_cast<double>(run.span);
  state.counters["uncounted"] = static_cast<double>(run.uncounted);
  state.counters["take_ok"] = run.take_ok ? 1 : 0;
  (void)seconds;
}

void BM_FakeCameras(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const double seconds = static_cast<double>(state.range(1));
  const int loss = static_cast<int>(state.range(2));
  const int packet_size = static_cast<int>(state.range(3));
  for (auto _ : state) {
    std::string error;
    const Run run = RecordFakeCameras(n, seconds, loss, packet_size, 0, &error);
    if (run.summary.cameras.empty()) {
      state.SkipWithError(error.c_str());
      return;
    }
    Report(state, run, seconds);
  }
}
// cameras, seconds, lost packets per thousand, packet size (0 = camera default, 1400 B)
BENCHMARK(BM_FakeCameras)
    ->Args({2, 5, 0, 0})
    ->Args({8, 60, 0, 0})
    ->Args({8, 60, 0, 8000})
    ->Args({8, 20, 5, 0})
    ->Args({8, 20, 5, 8000})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

void BM_KilledCamera(benchmark::State& state) {
  for (auto _ : state) {
    std::string error;
    const Run run = RecordFakeCameras(static_cast<int>(state.range(0)), 20, 0, 0, 10, &error);
    if (run.summary.cameras.empty()) {
      state.SkipWithError(error.c_str());
      return;
    }
    Report(state, run, 20);
  }
}
BENCHMARK(BM_KilledCamera)->Arg(8)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace
}  // namespace mvcap

BENCHMARK_MAIN();
