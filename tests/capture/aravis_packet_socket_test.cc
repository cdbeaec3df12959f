// Why a packet-socket camera can deliver nothing (capture/README.md, "Inside Aravis 0.8.26").
// Aravis 0.8's packet-socket stream thread opens an AF_PACKET socket for every packet of the
// host, maps its ring, binds it to the interface and only then attaches the BPF filter for its
// own camera. Packets of another camera that arrive in that window stay in the ring and are
// parsed as this camera's: the first one sets the stream's last frame id, and every frame of its
// own whose id is 1..99 below that is then discarded as late (arvgvstream.c, _find_frame_data).
// Cameras start their counters at the same value (the fake camera at 65401), so a camera that
// has streamed d < 100 frames before another's stream is set up makes that stream drop its first
// d frames or more: at 15-25 fps and d near 100, longer than the 5 s stall timeout.
//
// Under load the window is long (the ring's 32 MiB are populated in it); here it is made long on
// purpose: this executable defines setsockopt, which Aravis (a shared library) calls through its
// PLT, and holds SO_ATTACH_FILTER for kFilterDelayMs while a test asks for it. Real GigE Vision
// traffic on loopback, so labelled `hardware` (root, aravis-tools); skips when unavailable.

#include <dlfcn.h>
#include <gtest/gtest.h>
#include <sys/socket.h>

#include <atomic>
#include <chrono>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "capture/aravis_source.h"
#include "tests/support/fake_gv_camera.h"

namespace {
std::atomic<int> g_filter_delay_ms{0};
std::atomic<int> g_filters_attached{0};
}  // namespace

/// Interposes libc's setsockopt for the whole process: counts SO_ATTACH_FILTER calls and delays
/// them by g_filter_delay_ms; everything else goes straight to libc.
extern "C" int setsockopt(int fd, int level, int name, const void* value, socklen_t size) noexcept {
  using Real = int (*)(int, int, int, const void*, socklen_t);
  static const Real real = reinterpret_cast<Real>(dlsym(RTLD_NEXT, "setsockopt"));
  if (level == SOL_SOCKET && name == SO_ATTACH_FILTER) {
    ++g_filters_attached;
    const int delay_ms = g_filter_delay_ms.load();
    if (delay_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
  }
  return real(fd, level, name, value, size);
}

namespace mvcap {
namespace {

constexpr int kFilterDelayMs = 1000;  // about 25 frames of the other camera at 25 fps
constexpr int kHeadStartFrames = 15;  // the other camera's frames before the stream is set up
constexpr int64_t kFakeFirstFrameId = 65401;  // the fake camera's first frame id (65400 + 1)

// Frames the fake camera made before frame `id` (its ids wrap from 65535 to 1); -1 stays -1.
int64_t FakeFrameIndex(int64_t id) {
  if (id < 0) return -1;
  return id >= kFakeFirstFrameId ? id - kFakeFirstFrameId : id + (65535 - kFakeFirstFrameId);
}

struct TwoCameras {
  std::unique_ptr<FakeGvCamera> fake_a, fake_b;
  std::unique_ptr<AravisSource> a, b;
  std::string skip;  // why the test cannot run, empty when it can
};

// Fake cameras on 127.0.0.40 and .41 (not used by the other fake-camera tests), opened with the
// packet socket (AravisSourceOptions' default).
TwoCameras OpenTwoCameras() {
  TwoCameras t;
  std::string error;
  FakeGvCameraOptions fake;
  fake.address = "127.0.0.40";
  fake.serial = "FAKE40";
  t.fake_a = FakeGvCamera::Start(fake, &error);
  fake.address = "127.0.0.41";
  fake.serial = "FAKE41";
  if (t.fake_a) t.fake_b = FakeGvCamera::Start(fake, &error);
  if (!t.fake_a || !t.fake_b) {
    t.skip = "fake GigE Vision camera unavailable: " + error;
    return t;
  }
  AravisSourceOptions options;
  options.stall_timeout_ms = 0;  // the test waits itself; the stall clock would end it at 5 s
  options.device = t.fake_a->address();
  t.a = AravisSource::Open(options, &error);
  options.device = t.fake_b->address();
  if (t.a) t.b = AravisSource::Open(options, &error);
  if (!t.a || !t.b) t.skip = "cannot open the fake camera: " + error;
  return t;
}

// Grabs frames until one is delivered or `timeout_ms` pass; the frame's id, -1 when none came.
int64_t GrabOne(AravisSource* source, int timeout_ms) {
  Frame frame;
  std::string error;
  return source->Grab(timeout_ms, &frame, &error) == GrabStatus::kOk ? frame.frame_id : -1;
}

// Lets camera A stream `frames` frames; the index of the last one A delivered.
int64_t StreamFor(AravisSource* a, int frames) {
  int64_t last = -1;
  for (int i = 0; i < frames; ++i) {
    const int64_t id = GrabOne(a, 5000);
    if (id >= 0) last = FakeFrameIndex(id);
  }
  return last;
}

// Whether one of A's packets lands in B's ring in the window depends on the host's timing: at
// load 6-9 it did in 6 of 8 runs (B's first frame 17-28 with A at frame 14), and in the others
// B delivered its frame 0. So up to kAttempts pairs of fresh cameras: B must deliver in every
// one, and in at least one B's first frame must come after A's frame at that moment.
TEST(AravisPacketSocket, StreamSetUpWhileAnotherCameraStreamsDropsItsFramesUpToThatCamerasId) {
  constexpr int kAttempts = 4;
  bool dropped = false;
  for (int attempt = 0; attempt < kAttempts && !dropped; ++attempt) {
    TwoCameras t = OpenTwoCameras();
    if (!t.skip.empty()) GTEST_SKIP() << t.skip;
    std::string error;
    ASSERT_TRUE(t.a->Start(&error)) << error;
    const int64_t a_before = StreamFor(t.a.get(), kHeadStartFrames);
    ASSERT_GE(a_before, kHeadStartFrames - 1) << "camera A did not stream";
    const int filters_before = g_filters_attached.load();
    g_filter_delay_ms = kFilterDelayMs;
    const bool prepared = t.b->Prepare(&error);  // A streams on while B's filter waits
    g_filter_delay_ms = 0;
    ASSERT_TRUE(prepared) << error;
    if (g_filters_attached.load() == filters_before)
      GTEST_SKIP()
          << "Aravis attached no socket filter: the packet socket is not in use (not root?)";
    ASSERT_TRUE(t.b->Start(&error)) << error;
    const int64_t b_first = FakeFrameIndex(GrabOne(t.b.get(), 20000));
    std::cout << "attempt " << attempt << ": camera A at frame " << a_before
              << " when B's stream was set up; B's first frame: " << b_first << "\n";
    ASSERT_GE(b_first, 0) << "B delivered nothing in 20 s";
    // B's own frames 0..a_before and on were taken for late frames of the id A's stray packets
    // set: none of them reaches the caller.
    dropped = b_first > a_before;
  }
  EXPECT_TRUE(dropped) << "no attempt of " << kAttempts << " dropped B's first frames";
}

// What RunCapture does (FrameSource::Prepare): every stream, with its filter, exists before any
// camera streams, so no stream's ring holds another camera's packets.
TEST(AravisPacketSocket, StreamsPreparedBeforeAnyCameraStartsKeepTheirFirstFrames) {
  TwoCameras t = OpenTwoCameras();
  if (!t.skip.empty()) GTEST_SKIP() << t.skip;
  std::string error;
  g_filter_delay_ms = kFilterDelayMs;  // the same long window, now while nothing streams
  const bool prepared = t.a->Prepare(&error) && t.b->Prepare(&error);
  g_filter_delay_ms = 0;
  ASSERT_TRUE(prepared) << error;
  ASSERT_TRUE(t.a->Start(&error)) << error;
  const int64_t a_before = StreamFor(t.a.get(), kHeadStartFrames);
  ASSERT_TRUE(t.b->Start(&error)) << error;
  const int64_t b_first = FakeFrameIndex(GrabOne(t.b.get(), 20000));
  std::cout << "camera A at frame " << a_before << " when B started; B's first frame: " << b_first
            << "\n";
  // Its first frame, or one of the next few when the loaded host loses packets at start.
  constexpr int64_t kFramesLostAtStart = 3;
  EXPECT_GE(b_first, 0);
  EXPECT_LE(b_first, kFramesLostAtStart);
}

}  // namespace
}  // namespace mvcap
