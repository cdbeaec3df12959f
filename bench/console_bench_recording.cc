// What the console's live rig costs per frame, load-independent (CPU seconds, not wall time), on
// the fixture's performance take (8 cameras, 480x360 BGR, MJPEG, 25 fps):
//   BM_ReplayFrame          one frame replayed by TakeSource (MJPEG decode + conversion to BGR)
//   BM_EncodeFrame/codec    one frame encoded and flushed by VideoWriter (codec: VideoCodec
//                           values 0 ffv1, 1 mjpeg, 2 raw, 3 ffvhuff)
//   BM_RecordTake/codec     one second of the 8-camera take (200 frames) pushed through Recorder
//                           (encoder threads, timestamps, take.json): process CPU per frame
// Reported counters: cpu_ms_per_frame, bytes_per_frame, and for BM_RecordTake the cores 8 x 25 fps
// need (cpu_ms_per_frame x 200 / 1000).
//
//   build/bench/console_bench_recording --benchmark_filter='EncodeFrame|RecordTake'

#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <filesystem>
#include <string>
#include <vector>

#include "capture/recorder.h"
#include "capture/take.h"
#include "capture/take_source.h"
#include "capture/video_writer.h"

namespace {
namespace fs = std::filesystem;

const std::string kPerformanceTake = std::string(MVCAP_TESTDATA_DIR) + "/performance";

double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_utime.tv_sec + usage.ru_utime.tv_usec * 1e-6 + usage.ru_stime.tv_sec +
         usage.ru_stime.tv_usec * 1e-6;
}

double ThreadCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_THREAD, &usage);
  return usage.ru_utime.tv_sec + usage.ru_utime.tv_usec * 1e-6 + usage.ru_stime.tv_sec +
         usage.ru_stime.tv_usec * 1e-6;
}

/// Every frame of every camera of the performance take, decoded once: frames[camera][index].
const std::vector<std::vector<mvcap::Frame>>& TakeFrames(mvcap::Take* take_out = nullptr) {
  static mvcap::Take take;
  static std::vector<std::vector<mvcap::Frame>> frames = [] {
    std::vector<std::vector<mvcap::Frame>> all;
    std::string error;
    if (!mvcap::ReadTake(kPerformanceTake, mvcap::ReadTakeOptions{}, &take, &error)) return all;
    for (int c = 0; c < static_cast<int>(take.cameras.size()); ++c) {
      auto source = mvcap::TakeSource::Open(take, c, mvcap::TakeSourceOptions{}, &error);
      if (!source || !source->Start(&error)) return std::vector<std::vector<mvcap::Frame>>{};
      all.emplace_back();
      mvcap::Frame frame;
      while (source->Grab(1000, &frame, &error) == mvcap::GrabStatus::kOk)
        all.back().push_back(frame);
    }
    return all;
  }();
  if (take_out) *take_out = take;
  return frames;
}

fs::path BenchDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "mvcap_console_bench_recording" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void BM_ReplayFrame(benchmark::State& state) {
  mvcap::Take take;
  TakeFrames(&take);
  std::string error;
  auto source = mvcap::TakeSource::Open(take, 0, mvcap::TakeSourceOptions{}, &error);
  if (!source || !source->Start(&error)) return state.SkipWithError(error.c_str());
  int64_t frames = 0;
  for (auto _ : state) {
    mvcap::Frame frame;
    if (source->Grab(1000, &frame, &error) != mvcap::GrabStatus::kOk) {
      state.PauseTiming();
      source = mvcap::TakeSource::Open(take, 0, mvcap::TakeSourceOptions{}, &error);
      if (!source || !source->Start(&error)) return state.SkipWithError(error.c_str());
      state.ResumeTiming();
      continue;
    }
    ++frames;
  }
  state.SetItemsProcessed(frames);
}
BENCHMARK(BM_ReplayFrame)->Unit(benchmark::kMillisecond);

void BM_EncodeFrame(benchmark::State& state) {
  const auto codec = static_cast<mvcap::VideoCodec>(state.range(0));
  const auto& frames = TakeFrames();
  if (frames.empty()) return state.SkipWithError("cannot read testdata/performance");
  const fs::path dir = BenchDir(std::string("encode_") + mvcap::VideoCodecName(codec));
  const cv::Mat& first = frames[0][0].image;
  mvcap::VideoWriterOptions options;
  options.codec = codec;
  std::string error;
  auto writer = mvcap::VideoWriter::Open((dir / "cam00.mkv").string(), first.cols, first.rows,
                                         "bgr8", options, &error);
  if (!writer) return state.SkipWithError(error.c_str());
  size_t i = 0;
  const double cpu0 = ThreadCpuSeconds();
  for (auto _ : state) {
    const mvcap::Frame& frame = frames[0][i % frames[0].size()];
    if (!writer->Write(frame.image, static_cast<int64_t>(i) * 40000000, &error))
      return state.SkipWithError(error.c_str());
    ++i;
  }
  const double cpu_s = ThreadCpuSeconds() - cpu0;
  writer->Close(&error);
  state.SetLabel(mvcap::VideoCodecName(codec));
  state.counters["cpu_ms_per_frame"] = 1e3 * cpu_s / static_cast<double>(i);
  state.counters["bytes_per_frame"] =
      static_cast<double>(fs::file_size(dir / "cam00.mkv")) / static_cast<double>(i);
}
BENCHMARK(BM_EncodeFrame)->DenseRange(0, 3)->ArgName("codec")->Unit(benchmark::kMillisecond);

void BM_RecordTake(benchmark::State& state) {
  const auto codec = static_cast<mvcap::VideoCodec>(state.range(0));
  mvcap::Take take;
  const auto& frames = TakeFrames(&take);
  if (frames.empty()) return state.SkipWithError("cannot read testdata/performance");
  std::vector<mvcap::RecorderCamera> cameras;
  for (const mvcap::TakeCamera& c : take.cameras)
    cameras.push_back({c.name, c.width, c.height, c.fps, c.pixel_format});
  mvcap::RecorderOptions options;
  options.codec = codec;
  options.policy = mvcap::QueueFullPolicy::kBlock;  // measure the cost of every frame, drop none
  options.block_timeout_ms = 60000;
  constexpr int kSecondsPerIteration = 1;
  int64_t pushed = 0, take_index = 0;
  double cpu_s = 0;
  int64_t bytes = 0;
  for (auto _ : state) {
    const fs::path dir = BenchDir(std::string("take_") + mvcap::VideoCodecName(codec) + "_" +
                                  std::to_string(take_index++));
    const double cpu0 = ProcessCpuSeconds();
    std::string error;
    auto recorder = mvcap::Recorder::Open(dir.string(), cameras, options, &error);
    if (!recorder) return state.SkipWithError(error.c_str());
    const int per_camera = static_cast<int>(take.cameras[0].fps) * kSecondsPerIteration;
    for (int i = 0; i < per_camera; ++i)
      for (size_t c = 0; c < frames.size(); ++c) {
        mvcap::Frame frame = frames[c][i % frames[c].size()];
        frame.frame_id = i;
        frame.timestamp_ns = int64_t{i} * 40000000;
        recorder->Push(static_cast<int>(c), frame);
        ++pushed;
      }
    if (!recorder->Close(&error)) return state.SkipWithError(error.c_str());
    cpu_s += ProcessCpuSeconds() - cpu0;
    for (const mvcap::TakeCamera& c : take.cameras)
      bytes += static_cast<int64_t>(fs::file_size(dir / (c.name + ".mkv")));
    fs::remove_all(dir);
  }
  state.SetLabel(mvcap::VideoCodecName(codec));
  const double ms_per_frame = 1e3 * cpu_s / static_cast<double>(pushed);
  state.counters["cpu_ms_per_frame"] = ms_per_frame;
  state.counters["cores_for_8x25fps"] = ms_per_frame * 200 / 1e3;
  state.counters["bytes_per_frame"] = static_cast<double>(bytes) / static_cast<double>(pushed);
}
BENCHMARK(BM_RecordTake)
    ->DenseRange(0, 3)
    ->ArgName("codec")
    ->Unit(benchmark::kSecond)
    ->Iterations(3)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
