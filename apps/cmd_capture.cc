// mvcap capture: record a take from Aravis / V4L2 cameras (or replay a take) with per-camera
// status once a second; mvcap capture --repair DIR makes a take cut by a crash consistent.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/library_chatter.h"
#include "apps/outputs.h"
#include "capture/capture_session.h"
#include "capture/recorder.h"
#include "capture/source_spec.h"
#include "capture/take_repair.h"
#include "capture/video_codec.h"

namespace mvcap {
namespace {

std::atomic<bool> g_interrupted{false};
void OnSignal(int) { g_interrupted = true; }

struct CaptureArgs {
  std::vector<std::string> cameras;
  int64_t frames = 0;
  double seconds = 0;
  std::string out;
  std::string trigger = "free";
  double trigger_rate_hz = 25;
  std::string trigger_line = "Line0";
  std::string codec = "ffv1";
  int quality = 90;
  std::string pixel_format;
  int width = 0, height = 0;
  double fps = 0;
  double exposure_us = 0;
  double gain = -1;
  int packet_size = 0;
  bool no_resend = false;
  std::string gige_socket = "packet";
  std::string clock = "device";
  int queue = 50;
  bool block = false;
  bool stop_on_loss = false;
  double sync_tolerance_ms = 20;
  std::string preview;
  int preview_every = 25;
  std::string repair;
  bool overwrite = false;
};

void PrintStatus(const std::vector<CaptureCameraStatus>& status) {
  std::FILE* out = TerminalStderr();
  std::fprintf(out, "%-14s %7s %9s %8s %7s %6s %10s\n", "camera", "fps", "delivered", "written",
               "dropped", "queue", "offset_ms");
  for (const CaptureCameraStatus& s : status)
    std::fprintf(out, "%-14s %7.2f %9lld %8lld %7lld %6d %10.3f%s%s\n", s.name.c_str(), s.fps,
                 static_cast<long long>(s.delivered), static_cast<long long>(s.written),
                 static_cast<long long>(s.dropped), s.queue_depth, s.offset_ns / 1e6,
                 s.stopped ? "  STOPPED: " : "", s.stopped ? s.error.c_str() : "");
}

void Run(const CaptureArgs& a) {
  if (!a.repair.empty()) {
    RepairSummary summary;
    std::string error;
    if (!RepairTake(a.repair, &summary, &error)) throw CommandError{error};
    std::printf("%s: %s\n", a.repair.c_str(), summary.BriefReport().c_str());
    return;
  }
  if (a.cameras.empty()) throw CLI::ValidationError("--camera", "give at least one --camera");
  if (a.out.empty()) throw CLI::ValidationError("--out", "required when recording");
  if ((a.frames > 0) == (a.seconds > 0))
    throw CLI::ValidationError("give one of --frames, --seconds");
  std::vector<NamedPath> inputs;
  for (const std::string& spec : a.cameras)
    if (spec.rfind("take:", 0) == 0) inputs.push_back({"--camera", spec.substr(5)});
  RefuseOutputOverInputs({"--out", a.out}, inputs);
  SourceSettings settings;
  settings.pixel_format = a.pixel_format;
  settings.width = a.width;
  settings.height = a.height;
  settings.frame_rate = a.fps;
  settings.exposure_us = a.exposure_us;
  settings.gain = a.gain;
  settings.trigger = *ParseTriggerMode(a.trigger);
  settings.trigger_line = a.trigger_line;
  settings.packet_resend = !a.no_resend;
  settings.packet_size = a.packet_size;
  settings.clock = a.clock;
  std::string socket_error;
  if (!ParseGigeSocket(a.gige_socket, &settings.packet_socket, &socket_error))
    throw CLI::ValidationError("--gige-socket", socket_error);
  std::vector<std::unique_ptr<FrameSource>> sources;
  std::string error;
  for (const std::string& spec : a.cameras)
    if (!OpenSources(spec, settings, &sources, &error)) throw CommandError{error};
  std::vector<RecorderCamera> cameras;
  std::vector<FrameSource*> raw;
  std::string clock;
  for (const auto& s : sources) {
    cameras.push_back({s->name(), s->width(), s->height(),
                       s->fps() > 0 ? s->fps() : a.trigger_rate_hz, s->pixel_format()});
    raw.push_back(s.get());
    if (clock.empty()) clock = s->clock();
    spdlog::info("{}: {}x{} {} {:.2f} fps, clock {}", s->name(), s->width(), s->height(),
                 s->pixel_format(), s->fps(), s->clock());
  }
  RecorderOptions recorder_options;
  recorder_options.codec = *ParseVideoCodec(a.codec);
  recorder_options.mjpeg_quality = a.quality;
  recorder_options.queue_capacity = a.queue;
  recorder_options.policy = a.block ? QueueFullPolicy::kBlock : QueueFullPolicy::kDropNewest;
  const std::string first_spec = a.cameras[0];
  recorder_options.source = first_spec.substr(0, first_spec.find(':'));
  if (recorder_options.source == "take") recorder_options.source = "import";
  recorder_options.clock = clock;
  recorder_options.overwrite = a.overwrite;
  auto recorder = Recorder::Open(a.out, cameras, recorder_options, &error);
  if (!recorder) throw CommandError{error};

  CaptureOptions options;
  options.frames = a.frames;
  options.seconds = a.seconds;
  options.trigger = settings.trigger;
  options.trigger_rate_hz = a.trigger_rate_hz;
  options.stop_on_camera_loss = a.stop_on_loss;
  options.sync.tolerance_ns = static_cast<int64_t>(a.sync_tolerance_ms * 1e6);
  if (settings.trigger != TriggerMode::kFree)
    options.sync.mode = SynchronizerOptions::Mode::kTrigger;
  if (!a.preview.empty()) {
    options.preview_path = a.preview;
    options.preview_every = a.preview_every;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const CaptureSummary summary =
      RunCapture(raw, recorder.get(), options, PrintStatus, &g_interrupted);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  std::printf("%s", summary.BriefReport().c_str());
  std::printf("%s", summary.sync.BriefReport().c_str());
  std::printf("take written to %s\n", a.out.c_str());
  if (!summary.error.empty()) throw CommandError{summary.error};
}

}  // namespace

void RegisterCaptureCommand(CLI::App& app) {
  auto args = std::make_shared<CaptureArgs>();
  CLI::App* cmd =
      app.add_subcommand("capture", "Record a take from cameras (or repair a cut take)");
  cmd->add_option("--camera", args->cameras,
                  "aravis:<address|serial|id>, v4l2:/dev/videoN or take:<dir>; repeat per camera");
  cmd->add_option("--frames", args->frames, "Frames per camera")->check(CLI::PositiveNumber);
  cmd->add_option("--seconds", args->seconds, "Duration, s")->check(CLI::PositiveNumber);
  cmd->add_option("--out", args->out, "Take folder to write");
  cmd->add_option("--trigger", args->trigger, "free, software (all cameras together) or hardware")
      ->check(CLI::IsMember({"free", "software", "hardware"}));
  cmd->add_option("--trigger-rate", args->trigger_rate_hz, "Software trigger rate, Hz")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--trigger-line", args->trigger_line, "Hardware trigger input (TriggerSource)");
  cmd->add_option("--codec", args->codec,
                  "ffv1 (lossless), ffvhuff (lossless, about 3x cheaper to encode), mjpeg or raw")
      ->check(CLI::IsMember({"ffv1", "ffvhuff", "mjpeg", "raw"}));
  cmd->add_option("--quality", args->quality, "MJPEG quality 1..100")->check(CLI::Range(1, 100));
  cmd->add_option("--pixel-format", args->pixel_format,
                  "GenICam PixelFormat (Mono8) or V4L2 fourcc (MJPG)");
  cmd->add_option("--width", args->width, "Image width, px");
  cmd->add_option("--height", args->height, "Image height, px");
  cmd->add_option("--fps", args->fps, "Camera frame rate, frames/s");
  cmd->add_option("--exposure-us", args->exposure_us, "Exposure time, us");
  cmd->add_option("--gain", args->gain, "Gain (camera units, usually dB)");
  cmd->add_option("--packet-size", args->packet_size, "GigE Vision packet size, bytes");
  cmd->add_option("--gige-socket", args->gige_socket,
                  "GigE Vision receive path: packet (Aravis's packet socket, default) or udp "
                  "(measured better for many free-running cameras on a loaded host)")
      ->check(CLI::IsMember({"packet", "udp"}));
  cmd->add_flag("--no-resend", args->no_resend, "Do not ask GigE Vision cameras to resend packets");
  cmd->add_option("--clock", args->clock, "Timestamps: device or host-monotonic")
      ->check(CLI::IsMember({"device", "host-monotonic"}));
  cmd->add_option("--queue", args->queue, "Frames queued per camera before drops")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--block", args->block,
                "Full queue: wait up to 200 ms before dropping (default: drop at once)");
  cmd->add_flag("--stop-on-loss", args->stop_on_loss,
                "End the take when a camera stops (default: record the others)");
  cmd->add_option("--sync-tolerance-ms", args->sync_tolerance_ms,
                  "Frameset timestamp tolerance, ms")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--preview", args->preview, "Write a mosaic of all views to this PNG");
  cmd->add_option("--preview-every", args->preview_every, "Framesets between previews")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--repair", args->repair,
                  "Repair the take in this folder (after a crash) and exit");
  cmd->add_flag("--overwrite", args->overwrite, "Allow an --out folder that already holds a take");
  cmd->callback([args] { Run(*args); });
}

}  // namespace mvcap
