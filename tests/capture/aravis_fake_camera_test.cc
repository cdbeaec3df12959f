// Real GigE Vision traffic on loopback: Aravis's fake camera (arv-fake-gv-camera-0.8) on
// 127.0.0.2.. with the AravisSource, the capture loop and the recorder. Needs root (loopback
// aliases) and aravis-tools: labelled `hardware`; skips with a message when either is missing.
// Short runs (2-3 cameras, 2-4 s): the 60 s, 8-camera figures come from bench/capture_bench.cc.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "capture/aravis_source.h"
#include "capture/capture_session.h"
#include "capture/recorder.h"
#include "capture/take.h"
#include "capture/take_repair.h"
#include "capture/take_source.h"
#include "tests/capture/capture_test_util.h"
#include "tests/support/fake_gv_camera.h"

namespace mvcap {
namespace {

using testing::TempDir;

// Starts `n` fake cameras on 127.0.0.<first>.. with serials FAKE<k>; skips the test on failure.
#define START_FAKE_CAMERAS(cameras, n, first, loss)                           \
  do {                                                                        \
    for (int k_ = 0; k_ < (n); ++k_) {                                        \
      FakeGvCameraOptions o_;                                                 \
      o_.address = "127.0.0." + std::to_string((first) + k_);                 \
      o_.serial = "FAKE" + std::to_string((first) + k_);                      \
      o_.lost_packets_per_thousand = (loss);                                  \
      std::string e_;                                                         \
      auto c_ = FakeGvCamera::Start(o_, &e_);                                 \
      if (!c_) GTEST_SKIP() << "fake GigE Vision camera unavailable: " << e_; \
      (cameras).push_back(std::move(c_));                                     \
    }                                                                         \
  } while (0)

std::vector<std::unique_ptr<FrameSource>> OpenAll(
    const std::vector<std::unique_ptr<FakeGvCamera>>& fakes, const AravisSourceOptions& base) {
  std::vector<std::unique_ptr<FrameSource>> sources;
  for (const auto& fake : fakes) {
    AravisSourceOptions options = base;
    options.device = fake->address();
    std::string error;
    auto source = AravisSource::Open(options, &error);
    EXPECT_TRUE(source) << error;
    if (source) sources.push_back(std::move(source));
  }
  return sources;
}

std::vector<RecorderCamera> RecorderCameras(
    const std::vector<std::unique_ptr<FrameSource>>& sources) {
  std::vector<RecorderCamera> cameras;
  for (const auto& s : sources)
    cameras.push_back({s->name(), s->width(), s->height(), s->fps(), s->pixel_format()});
  return cameras;
}

std::vector<FrameSource*> Raw(const std::vector<std::unique_ptr<FrameSource>>& sources) {
  std::vector<FrameSource*> out;
  for (const auto& s : sources) out.push_back(s.get());
  return out;
}

// Every camera: frames on disk + counted drops = its frame-index span; the take reads back with
// strictly increasing device timestamps.
void ExpectConsistentTake(const std::string& dir, const CaptureSummary& summary) {
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake(dir, ReadTakeOptions{}, &take, &error)) << error;
  ASSERT_EQ(take.cameras.size(), summary.cameras.size());
  EXPECT_EQ(take.clock, "device");
  for (size_t c = 0; c < take.cameras.size(); ++c) {
    const TakeCamera& cam = take.cameras[c];
    const CaptureCameraSummary& s = summary.cameras[c];
    EXPECT_EQ(cam.name, s.name);
    EXPECT_EQ(cam.frames, s.written);
    EXPECT_EQ(cam.frames + cam.dropped, s.span) << cam.name;
    EXPECT_GT(cam.frames, 0) << cam.name;
    for (size_t i = 1; i < cam.timestamps_ns.size(); ++i)
      ASSERT_GT(cam.timestamps_ns[i], cam.timestamps_ns[i - 1]) << cam.name << " frame " << i;
  }
}

// Aravis's fake camera starts its frame counter at 65400 ("to trigger circular counter bugs
// sooner"), so its first frame is 65401 and ids wrap from 65535 to 1.
constexpr int64_t kFakeFirstFrameId = 65401;
// How many frames the fake camera made before frame `id`; -1 stays -1.
int64_t FakeFrameIndex(int64_t id) {
  if (id < 0) return -1;
  return id >= kFakeFirstFrameId ? id - kFakeFirstFrameId : id + (65535 - kFakeFirstFrameId);
}

}  // namespace

// RunCapture prepares every camera's stream before any camera starts (FrameSource::Prepare).
// Measured with 8 packet-socket cameras at load 18-26 (capture/README.md, "Capture under
// load"): started one after another, some cameras lost their first 2-94 frames in every take;
// prepared together, all but 3 of 24 delivered from their first frame. Here: every camera of
// three takes reaches its last frame, none stalls; the first frame of each is printed.
TEST(CaptureSession, PacketSocketCamerasPreparedTogetherAllDeliver) {
  constexpr int kCameras = 8, kTakes = 3, kFrames = 50;
  for (int take = 0; take < kTakes; ++take) {
    std::vector<std::unique_ptr<FakeGvCamera>> fakes;  // fresh cameras: frame counters from 65400
    START_FAKE_CAMERAS(fakes, kCameras, 2, 0);
    auto sources = OpenAll(fakes, AravisSourceOptions{});
    ASSERT_EQ(sources.size(), static_cast<size_t>(kCameras));
    CaptureOptions options;
    options.frames = kFrames;
    const CaptureSummary summary = RunCapture(Raw(sources), nullptr, options, {}, nullptr);
    double load[1] = {0};
    getloadavg(load, 1);
    std::cout << "take " << take << " (load " << load[0] << "), first frames:";
    for (const auto& source : sources)
      std::cout << " " << FakeFrameIndex(source->stats().first_frame_id);
    std::cout << "\n" << summary.BriefReport();
    for (const auto& c : summary.cameras) {
      EXPECT_EQ(c.span, kFrames) << "take " << take << " " << c.name;
      EXPECT_GT(c.delivered, 0) << "take " << take << " " << c.name;
      EXPECT_FALSE(c.stopped) << "take " << take << " " << c.name << ": " << c.error;
    }
  }
}

TEST(AravisSource, OpensFakeCameraBySerialAndAddress) {
  std::vector<std::unique_ptr<FakeGvCamera>> fakes;
  START_FAKE_CAMERAS(fakes, 1, 2, 0);
  for (const std::string& device : {std::string("127.0.0.2"), std::string("FAKE2")}) {
    AravisSourceOptions options;
    options.device = device;
    std::string error;
    auto source = AravisSource::Open(options, &error);
    ASSERT_TRUE(source) << error;
    EXPECT_EQ(source->serial(), "FAKE2");
    EXPECT_EQ(source->name(), "FAKE2");
    EXPECT_EQ(source->width(), 512);
    EXPECT_EQ(source->height(), 512);
    EXPECT_EQ(source->pixel_format(), "mono8");
    EXPECT_DOUBLE_EQ(source->fps(), 25.0);
  }
  AravisSourceOptions missing;
  missing.device = "NO-SUCH-CAMERA";
  std::string error;
  EXPECT_FALSE(AravisSource::Open(missing, &error));
  EXPECT_NE(error.find("NO-SUCH-CAMERA"), std::string::npos) << error;
}

TEST(AravisSource, DeliversFramesWithIdsAndDeviceTimestamps) {
  std::vector<std::unique_ptr<FakeGvCamera>> fakes;
  START_FAKE_CAMERAS(fakes, 1, 2, 0);
  AravisSourceOptions options;
  options.device = "127.0.0.2";
  options.pixel_format = "RGB8";  // converted to BGR
  std::string error;
  auto source = AravisSource::Open(options, &error);
  ASSERT_TRUE(source) << error;
  EXPECT_EQ(source->pixel_format(), "bgr8");
  ASSERT_TRUE(source->Start(&error)) << error;
  int64_t previous_ts = 0;
  for (int i = 0; i < 10; ++i) {
    Frame frame;
    ASSERT_EQ(source->Grab(2000, &frame, &error), GrabStatus::kOk) << error;
    EXPECT_EQ(frame.image.type(), CV_8UC3);
    EXPECT_GT(frame.timestamp_ns, previous_ts);
    previous_ts = frame.timestamp_ns;
  }
  const SourceStats stats = source->stats();
  source->Stop();
  EXPECT_EQ(stats.delivered, 10);
  // Every id between the first and the last is delivered or counted dropped.
  EXPECT_EQ(stats.delivered + stats.dropped, stats.last_frame_id - stats.first_frame_id + 1);
}

TEST(AravisSource, ConfiguresHardwareTrigger) {
  std::vector<std::unique_ptr<FakeGvCamera>> fakes;
  START_FAKE_CAMERAS(fakes, 1, 2, 0);
  AravisSourceOptions options;
  options.device = "127.0.0.2";
  options.trigger = TriggerMode::kHardware;
  options.trigger_line = "Line0";
  std::string error;
  auto source = AravisSource::Open(options, &error);
  ASSERT_TRUE(source) << error;
  std::string value;
  ASSERT_TRUE(source->GetFeature("TriggerMode", &value, &error)) << error;
  EXPECT_EQ(value, "On");
  ASSERT_TRUE(source->GetFeature("TriggerSource", &value, &error)) << error;
  EXPECT_EQ(value, "Line0");
  options.trigger = TriggerMode::kFree;
  source.reset();  // release the camera's control channel first
  source = AravisSource::Open(options, &error);
  ASSERT_TRUE(source) << error;
  ASSERT_TRUE(source->GetFeature("TriggerMode", &value, &error)) << error;
  EXPECT_EQ(value, "Off");
}

TEST(AravisSource, SoftwareTriggerMakesOneFramePerTrigger) {
  std::vector<std::unique_ptr<FakeGvCamera>> fakes;
  START_FAKE_CAMERAS(fakes, 1, 2, 0);
  AravisSourceOptions options;
  options.device = "127.0.0.2";
  options.trigger = TriggerMode::kSoftware;
  std::string error;
  auto source = AravisSource::Open(options, &error);
  ASSERT_TRUE(source) << error;
  ASSERT_TRUE(source->Start(&error)) << error;
  Frame frame;
  EXPECT_EQ(source->Grab(500, &frame, &error), GrabStatus::kTimeout) << "frame without trigger";
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(source->SoftwareTrigger(&error)) << error;
    ASSERT_EQ(source->Grab(2000, &frame, &error), GrabStatus::kOk) << error << " trigger " << i;
    EXPECT_EQ(frame.trigger_index, i);
  }
  EXPECT_EQ(source->Grab(300, &frame, &error), GrabStatus::kTimeout) << "extra frame";
}

TEST(CaptureSession, RecordsFakeCamerasWithEveryFrameAccounted) {
  std::vector<std::unique_ptr<FakeGvCamera>> fakes;
  START_FAKE_CAMERAS(fakes, 3, 2, 0);
  auto sources = OpenAll(fakes, AravisSourceOptions{});
  ASSERT_EQ(sources.size(), 3u);
  TempDir dir("cap_fake");
  std::string error;
  auto recorder = Recorder::Open(dir.path(), RecorderCameras(sources), RecorderOptions{}, &error);
  ASSERT_TRUE(recorder) << error;
  CaptureOptions options;
  options.frames = 50;  // 2 s at 25 fps
  const CaptureSummary summary = RunCapture(Raw(sources), recorder.get(), options, {}, nullptr);
  std::cout << summary.BriefReport();
  EXPECT_EQ(summary.termination, CaptureTermination::kFramesReached);
  for (const auto& c : summary.cameras) {
    EXPECT_EQ(c.span, 50) << c.name;
    EXPECT_FALSE(c.stopped) << c.name << ": " << c.error;
  }
  ExpectConsistentTake(dir.path(), summary);
  EXPECT_GT(summary.sync.framesets, 0);
}

// Capture under load: with Aravis's packet socket (its default as root), starting 8 cameras'
// streams took 3.4-6.2 s under a load average of 16-31 and in 7 of 9 takes one or two of them
// ignored every packet until the stall timeout (no frame at all). With UDP sockets
// (AravisSourceOptions::packet_socket = false) every camera of every take delivered. Three takes
// of 8 UDP-socket cameras: every camera reaches its last frame and none stalls. Meant to run on a
// loaded machine (it is labelled hardware with the other fake-camera tests).
TEST(CaptureSession, EightCamerasAllDeliverUnderLoad) {
  constexpr int kCameras = 8, kTakes = 3, kFrames = 50;
  std::vector<std::unique_ptr<FakeGvCamera>> fakes;
  START_FAKE_CAMERAS(fakes, kCameras, 2, 0);
  for (int take = 0; take < kTakes; ++take) {
    AravisSourceOptions udp;
    udp.packet_socket = false;
    auto sources = OpenAll(fakes, udp);
    ASSERT_EQ(sources.size(), static_cast<size_t>(kCameras));
    CaptureOptions options;
    options.frames = kFrames;
    const CaptureSummary summary = RunCapture(Raw(sources), nullptr, options, {}, nullptr);
    double load[1] = {0};
    getloadavg(load, 1);
    std::cout << "take " << take << " (load " << load[0] << ")\n" << summary.BriefReport();
    for (const auto& c : summary.cameras) {
      EXPECT_EQ(c.span, kFrames) << "take " << take << " " << c.name;
      EXPECT_GT(c.delivered, 0) << "take " << take << " " << c.name;
      EXPECT_FALSE(c.stopped) << "take " << take << " " << c.name << ": " << c.error;
    }
  }
}

TEST(CaptureSession, LostPacketsAreResentOrCounted) {
  std::vector<std::unique_ptr<FakeGvCamera>> fakes;
  START_FAKE_CAMERAS(fakes, 2, 2, 5);  // -r 5: five GVSP packets per thousand lost
  auto sources = OpenAll(fakes, AravisSourceOptions{});
  ASSERT_EQ(sources.size(), 2u);
  TempDir dir("cap_lossy");
  std::string error;
  auto recorder = Recorder::Open(dir.path(), RecorderCameras(sources), RecorderOptions{}, &error);
  ASSERT_TRUE(recorder) << error;
  CaptureOptions options;
  options.frames = 50;
  const CaptureSummary summary = RunCapture(Raw(sources), recorder.get(), options, {}, nullptr);
  std::cout << summary.BriefReport();
  int64_t resent = 0;
  for (const auto& c : summary.cameras) {
    EXPECT_EQ(c.span, 50) << c.name;
    resent += c.resent_packets;
  }
  // 188 packets per frame x 50 frames x 2 cameras at 0.5% loss: ~90 lost packets; resends or
  // counted drops must account for them.
  int64_t dropped = 0;
  for (const auto& c : summary.cameras) dropped += c.dropped;
  EXPECT_GT(resent + dropped, 0) << "no packet was lost at -r 5?";
  ExpectConsistentTake(dir.path(), summary);
}

TEST(CaptureSession, KilledCameraIsNamedAndOthersKeepRecording) {
  std::vector<std::unique_ptr<FakeGvCamera>> fakes;
  START_FAKE_CAMERAS(fakes, 2, 2, 0);
  auto sources = OpenAll(fakes, AravisSourceOptions{});
  ASSERT_EQ(sources.size(), 2u);
  TempDir dir("cap_kill");
  std::string error;
  auto recorder = Recorder::Open(dir.path(), RecorderCameras(sources), RecorderOptions{}, &error);
  ASSERT_TRUE(recorder) << error;
  CaptureOptions options;
  options.frames = 100;  // 4 s
  options.stop_on_camera_loss = false;
  std::thread killer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(1200));
    fakes[1]->Kill();
  });
  const CaptureSummary summary = RunCapture(Raw(sources), recorder.get(), options, {}, nullptr);
  killer.join();
  std::cout << summary.BriefReport();
  EXPECT_FALSE(summary.ok);
  EXPECT_TRUE(summary.termination == CaptureTermination::kCameraLost ||
              summary.termination == CaptureTermination::kCameraLostTakeEnded)
      << TerminationName(summary.termination);
  EXPECT_TRUE(summary.cameras[1].stopped);
  EXPECT_NE(summary.cameras[1].error.find("FAKE3"), std::string::npos) << summary.cameras[1].error;
  EXPECT_FALSE(summary.cameras[0].stopped);
  EXPECT_EQ(summary.cameras[0].span, 100);
  EXPECT_GT(summary.cameras[1].written, 0);
  ExpectConsistentTake(dir.path(), summary);
  Take take;
  ASSERT_TRUE(ReadTake(dir.path(), ReadTakeOptions{}, &take, &error)) << error;
  EXPECT_TRUE(take.cameras[1].stopped);
  EXPECT_FALSE(take.cameras[0].stopped);
}

TEST(CaptureSession, StopsCleanlyOnCameraLossWhenAsked) {
  std::vector<std::unique_ptr<FakeGvCamera>> fakes;
  START_FAKE_CAMERAS(fakes, 2, 2, 0);
  auto sources = OpenAll(fakes, AravisSourceOptions{});
  ASSERT_EQ(sources.size(), 2u);
  TempDir dir("cap_kill_stop");
  std::string error;
  auto recorder = Recorder::Open(dir.path(), RecorderCameras(sources), RecorderOptions{}, &error);
  ASSERT_TRUE(recorder) << error;
  CaptureOptions options;
  options.frames = 250;  // would be 10 s; the loss ends it after ~1 s + detection
  options.stop_on_camera_loss = true;
  std::thread killer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    fakes[0]->Kill();
  });
  const CaptureSummary summary = RunCapture(Raw(sources), recorder.get(), options, {}, nullptr);
  killer.join();
  std::cout << summary.BriefReport();
  EXPECT_EQ(summary.termination, CaptureTermination::kCameraLostTakeEnded);
  EXPECT_TRUE(summary.cameras[0].stopped);
  EXPECT_LT(summary.cameras[1].span, 250);
  ExpectConsistentTake(dir.path(), summary);
}

// kill -9 of a process recording two fake cameras: the take is readable (after RepairTake) up
// to the last complete frame, and nothing take.json listed before the kill is lost.
TEST(CaptureSession, RecordingKilledWithSigkillIsReadable) {
  std::vector<std::unique_ptr<FakeGvCamera>> fakes;
  START_FAKE_CAMERAS(fakes, 2, 2, 0);
  TempDir dir("cap_kill9");
  // A fresh process (fork + exec of this test binary), not a bare fork: Aravis and GLib keep
  // threads that a forked child would not have.
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    setenv("MVCAP_CHILD_TAKE_DIR", dir.path().c_str(), 1);
    setenv("MVCAP_CHILD_CAMERAS", "127.0.0.2,127.0.0.3", 1);
    execl("/proc/self/exe", "aravis_fake_camera_child",
          "--gtest_filter=CaptureSessionChild.RecordUntilKilled", static_cast<char*>(nullptr));
    _exit(127);
  }
  int64_t listed = 0;  // min over cameras of the frames the last take.json read lists
  std::vector<int64_t> listed_per_camera(2, 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (listed < 25 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    try {
      std::ifstream in(dir / "take.json");
      if (in) {
        const auto j = nlohmann::json::parse(in);
        for (int c = 0; c < 2; ++c) listed_per_camera[c] = j["cameras"][c]["frames"].get<int64_t>();
        listed = std::min(listed_per_camera[0], listed_per_camera[1]);
      }
    } catch (const nlohmann::json::exception& e) {
      ADD_FAILURE() << "unparseable take.json: " << e.what();
    }
  }
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "recording child exited with " << WEXITSTATUS(status);
  ASSERT_GE(listed, 25);
  std::string error;
  RepairSummary repair;
  ASSERT_TRUE(RepairTake(dir.path(), &repair, &error)) << error;
  std::cout << repair.BriefReport() << "\n";
  Take take;
  ASSERT_TRUE(ReadTake(dir.path(), ReadTakeOptions{}, &take, &error)) << error;
  for (int c = 0; c < 2; ++c)
    EXPECT_GE(take.cameras[c].frames, listed_per_camera[c])
        << take.cameras[c].name << " lost listed frames";
  auto source = TakeSource::Open(take, 0, TakeSourceOptions{}, &error);
  ASSERT_TRUE(source) << error;
  ASSERT_TRUE(source->Start(&error)) << error;
  for (int64_t i = 0; i < take.cameras[0].frames; ++i) {
    Frame frame;
    ASSERT_EQ(source->Grab(1000, &frame, &error), GrabStatus::kOk) << error;
    EXPECT_EQ(frame.timestamp_ns, take.cameras[0].timestamps_ns[i]);
  }
}

// Runs only as the child of RecordingKilledWithSigkillIsReadable: records until killed.
TEST(CaptureSessionChild, RecordUntilKilled) {
  const char* dir = std::getenv("MVCAP_CHILD_TAKE_DIR");
  const char* cameras = std::getenv("MVCAP_CHILD_CAMERAS");
  if (!dir || !cameras)
    GTEST_SKIP() << "only run as a child of RecordingKilledWithSigkillIsReadable";
  std::vector<std::unique_ptr<FrameSource>> sources;
  std::stringstream list(cameras);
  std::string address;
  while (std::getline(list, address, ',')) {
    AravisSourceOptions o;
    o.device = address;
    std::string e;
    auto s = AravisSource::Open(o, &e);
    ASSERT_TRUE(s) << e;
    sources.push_back(std::move(s));
  }
  std::string e;
  RecorderOptions ro;
  ro.metadata_interval_ms = 200;
  auto recorder = Recorder::Open(dir, RecorderCameras(sources), ro, &e);
  ASSERT_TRUE(recorder) << e;
  CaptureOptions options;
  options.frames = 100000;
  RunCapture(Raw(sources), recorder.get(), options, {}, nullptr);
}

}  // namespace mvcap
