// A tracker given another tracker's state (through its JSON file) tracks the next frames as that
// tracker does: how chained track chunks reproduce a track in one piece.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "tests/tracking/synthetic_scene.h"
#include "tracking/pose_tracker.h"
#include "tracking/tracker_state_io.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

using testing::MotionParams;
using testing::RenderSilhouettes;
using testing::TemplateBody;
using testing::TestRig;

fs::path TempFile(const std::string& name) {
  return fs::temp_directory_path() /
         ("mvcap_tracker_state_" + std::to_string(::getpid()) + "_" + name);
}

TEST(TrackerState, ContinuesATrackAsTheTrackerItCameFrom) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  PoseTracker whole(body, rig.cameras, TrackerOptions());
  constexpr int kFrames = 6, kHandOver = 3;  // the second tracker starts after frame 3
  std::vector<std::vector<cv::Mat>> masks;
  for (int f = 0; f <= kFrames; ++f)
    masks.push_back(
        RenderSilhouettes(rig, body, whole.space().ToPose(MotionParams(whole.space(), f))));
  whole.SetPose(MotionParams(whole.space(), 0));
  std::vector<Eigen::VectorXd> whole_params(kFrames + 1);
  const fs::path file = TempFile("state.json");
  // The confidences handed on: a frame without a fitted camera (NaN), then each tracked frame's
  // weakest IoU, which must round-trip exactly.
  std::vector<double> confidences = {std::numeric_limits<double>::quiet_NaN()}, handed_on;
  for (int f = 1; f <= kFrames; ++f) {
    const TrackFrameSummary s = whole.Track(masks[f]);
    confidences.push_back(*std::min_element(s.iou.begin(), s.iou.end()));
    whole_params[f] = whole.params();
    std::string error;
    if (f == kHandOver) {
      handed_on = confidences;
      ASSERT_TRUE(
          WriteTrackerState(file.string(), TrackContinuation{f, whole.State(), handed_on}, &error))
          << error;
    }
  }
  TrackContinuation read;
  std::string error;
  ASSERT_TRUE(ReadTrackerState(file.string(), &read, &error)) << error;
  const TrackerState& state = read.state;
  EXPECT_EQ(read.frame, kHandOver);
  ASSERT_EQ(read.confidences.size(), static_cast<size_t>(kHandOver + 1));
  EXPECT_TRUE(std::isnan(read.confidences[0]))
      << "a frame without a fitted camera reads back as NaN";
  for (size_t i = 1; i < handed_on.size(); ++i) EXPECT_EQ(read.confidences[i], handed_on[i]) << i;
  EXPECT_TRUE(state.has_previous) << "frame 3 was tracked: the prediction has a velocity";
  EXPECT_EQ(state.iou_history.size(), rig.cameras.size());
  PoseTracker continued(body, rig.cameras, TrackerOptions());
  continued.SetState(state);
  // The same computation from the same state: only a last-bit difference could arise (none is
  // expected; the JSON keeps every double exactly).
  constexpr double kSameComputation = 1e-12;
  for (int f = kHandOver + 1; f <= kFrames; ++f) {
    const TrackFrameSummary s = continued.Track(masks[f]);
    EXPECT_EQ(s.termination, TrackTermination::kTracked) << s.BriefReport();
    EXPECT_LE((continued.params() - whole_params[f]).cwiseAbs().maxCoeff(), kSameComputation)
        << "frame " << f;
  }
  fs::remove(file);
}

TEST(TrackerState, RejectsAFileThatIsNoStateWithItsName) {
  const fs::path file = TempFile("bad.json");
  std::ofstream(file) << "{\"frame\": 3, \"params\": [0.1, \"x\"], \"iou_history\": []}";
  TrackContinuation read;
  std::string error;
  EXPECT_FALSE(ReadTrackerState(file.string(), &read, &error));
  EXPECT_NE(error.find(file.string()), std::string::npos) << error;
  EXPECT_FALSE(ReadTrackerState((file.string() + ".missing"), &read, &error));
  TrackerState state;
  PoseTracker tracker(TemplateBody(), TestRig().cameras, TrackerOptions());
  state.params = Eigen::VectorXd::Zero(3);
  EXPECT_THROW(tracker.SetState(state), std::invalid_argument);
  fs::remove(file);
}

}  // namespace
}  // namespace mvcap
