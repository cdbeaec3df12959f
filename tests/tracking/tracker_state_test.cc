// A tracker given another tracker's state (through its JSON file) tracks the next frames as that
// tracker does: how chained track chunks reproduce a track in one piece.

#include "tracking/tracker_state_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "tests/tracking/synthetic_scene.h"
#include "tracking/pose_tracker.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

using testing::MotionParams;
using testing::RenderSilhouettes;
using testing::TemplateBody;
using testing::TestRig;

fs::path TempFile(const std::string& name) {
  return fs::temp_directory_path() / ("mvcap_tracker_state_" + std::to_string(::getpid()) + "_" + name);
}

TEST(TrackerState, ContinuesATrackAsTheTrackerItCameFrom) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  PoseTracker whole(body, rig.cameras, TrackerOptions());
  constexpr int kFrames = 6, kHandOver = 3;  // the second tracker starts after frame 3
  std::vector<std::vector<cv::Mat>> masks;
  for (int f = 0; f <= kFrames; ++f)
    masks.push_back(RenderSilhouettes(rig, body, whole.space().ToPose(MotionParams(whole.space(), f))));
  whole.SetPose(MotionParams(whole.space(), 0));
  std::vector<Eigen::VectorXd> whole_params(kFrames + 1);
  const fs::path file = TempFile("state.json");
  for (int f = 1; f <= kFrames; ++f) {
    whole.Track(masks[f]);
    whole_params[f] = whole.params();
    std::string error;
    if (f == kHandOver) {
      ASSERT_TRUE(WriteTrackerState(file.string(), f, whole.State(), &error)) << error;
    }
  }
  TrackerState state;
  int frame = -1;
  std::string error;
  ASSERT_TRUE(ReadTrackerState(file.string(), &frame, &state, &error)) << error;
  EXPECT_EQ(frame, kHandOver);
  EXPECT_TRUE(state.has_previous) << "frame 3 was tracked: the prediction has a velocity";
  EXPECT_EQ(state.iou_history.size(), rig.cameras.size());
  PoseTracker continued(body, rig.cameras, TrackerOptions());
  continued.SetState(state);
  // The same computation from the same state: only a last-bit difference could arise (none is
  // expected; the JSON keeps every double exactly).
  constexpr double kSameComputation = 1e-12;
  for (int f = kHandOver + 1; f <= kFrames; ++f) {
    const TrackFrameSummary s = continued.Track(masks[f]);
    EXPECT_EQ(s.termination, "tracked") << s.BriefReport();
    EXPECT_LE((continued.params() - whole_params[f]).cwiseAbs().maxCoeff(), kSameComputation) << "frame " << f;
  }
  fs::remove(file);
}

TEST(TrackerState, RejectsAFileThatIsNoStateWithItsName) {
  const fs::path file = TempFile("bad.json");
  std::ofstream(file) << "{\"frame\": 3, \"params\": [0.1, \"x\"], \"iou_history\": []}";
  TrackerState state;
  int frame = 0;
  std::string error;
  EXPECT_FALSE(ReadTrackerState(file.string(), &frame, &state, &error));
  EXPECT_NE(error.find(file.string()), std::string::npos) << error;
  EXPECT_FALSE(ReadTrackerState((file.string() + ".missing"), &frame, &state, &error));
  PoseTracker tracker(TemplateBody(), TestRig().cameras, TrackerOptions());
  state.params = Eigen::VectorXd::Zero(3);
  EXPECT_THROW(tracker.SetState(state), std::invalid_argument);
  fs::remove(file);
}

}  // namespace
}  // namespace mvcap
