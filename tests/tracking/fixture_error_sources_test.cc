// The two error sources of the tracked IoU on the embedded performance fixture, measured apart:
//  (a) the silhouette extraction from the MJPEG video against the exact silhouettes
//      (performance_gt/silhouettes), per camera;
//  (b) the pose fit fed the exact silhouettes: the fit's own limit (IoU and joint error).
// The end-to-end figures (c) are fixture_track_test's. Labelled `slow`; prints the figures.

#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "calibration/rig.h"
#include "capture/take.h"
#include "capture/take_reader.h"
#include "deform/skinned_mesh.h"
#include "tracking/pose_tracker.h"
#include "tracking/silhouette.h"
#include "tracking/take_tracker.h"
#include "tracking/track_io.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

const fs::path kData = MVCAP_TESTDATA_DIR;

cv::Mat ExactSilhouette(const std::string& camera, int frame) {
  char name[32];
  std::snprintf(name, sizeof name, "%06d.png", frame);
  return cv::imread((kData / "performance_gt/silhouettes" / camera / name).string(),
                    cv::IMREAD_GRAYSCALE);
}

TEST(FixtureSilhouettes, ExtractedMatchExactSilhouettes) {
  if (!fs::exists(kData / "performance/take.json")) GTEST_SKIP() << "no fixtures in " << kData;
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake((kData / "performance").string(), ReadTakeOptions(), &take, &error))
      << error;
  std::vector<BackgroundModel> backgrounds;
  ASSERT_TRUE(BuildBackgrounds(take, 25, &backgrounds, &error)) << error;
  const int nc = static_cast<int>(take.cameras.size());
  std::vector<std::unique_ptr<SilhouetteExtractor>> ex;
  const SilhouetteOptions so = VideoSilhouetteOptions();
  for (int c = 0; c < nc; ++c)
    ex.push_back(std::make_unique<SilhouetteExtractor>(backgrounds[c], so));
  auto reader = TakeReader::Open(take, &error);
  ASSERT_TRUE(reader) << error;
  std::vector<double> iou(nc, 0), fp(nc, 0), fn(nc, 0), area(nc, 0);
  std::vector<cv::Mat> images;
  int frames = 0;
  for (int f = 0; reader->Read(&images, &error); ++f, ++frames) {
    for (int c = 0; c < nc; ++c) {
      const cv::Mat truth = ExactSilhouette(take.cameras[c].name, f);
      ASSERT_FALSE(truth.empty()) << take.cameras[c].name << " frame " << f;
      cv::Mat mask;
      ex[c]->Extract(images[c], &mask);
      iou[c] += MaskIoU(mask, truth);
      fp[c] += cv::countNonZero(mask & ~truth);
      fn[c] += cv::countNonZero(~mask & truth);
      area[c] += cv::countNonZero(truth);
    }
  }
  ASSERT_GT(frames, 0);
  for (int c = 0; c < nc; ++c) {
    iou[c] /= frames;
    std::cerr << "  " << take.cameras[c].name << ": extracted vs exact IoU " << iou[c]
              << ", false positives " << fp[c] / frames << " px, false negatives " << fn[c] / frames
              << " px per frame (silhouette " << area[c] / frames << " px)\n";
  }
  // Measured: 0.958-0.981 per camera (before the texture test and the boundary refinement:
  // 0.859-0.921, false negatives twice the false positives: skin over the floor taken for
  // shadow, and a pixel lost at every edge to the chroma smear plus the final erosion). The
  // silhouettes are about 5000 px with an outline of about 600 px, so one edge pixel in ten
  // misjudged costs 0.012: the bound leaves that for a different decoder.
  constexpr double kMinExtractedIoU = 0.945;
  for (int c = 0; c < nc; ++c) EXPECT_GT(iou[c], kMinExtractedIoU) << take.cameras[c].name;
}

TEST(FixtureTrack, ExactSilhouettesFitLimit) {
  if (!fs::exists(kData / "performance/take.json")) GTEST_SKIP() << "no fixtures in " << kData;
  Rig rig;
  SkinnedMesh body;
  std::string error;
  ASSERT_TRUE(ReadRig((kData / "rig.yaml").string(), &rig, &error)) << error;
  ASSERT_TRUE(ReadSkinnedMesh((kData / "bodies/template.ply").string(),
                              (kData / "bodies/template.json").string(), &body, &error))
      << error;
  std::map<int, Eigen::MatrixX3d> truth;
  ASSERT_TRUE(ReadJointsCsv((kData / "performance_gt/joints.csv").string(), body.skeleton.names,
                            &truth, &error))
      << error;
  const TrackerOptions to;
  PoseTracker tracker(body, rig.cameras, to);
  const int nc = static_cast<int>(rig.cameras.size());
  std::vector<double> iou(nc, 0);
  double mean_error = 0, worst_error = 0;
  int frames = 0;
  for (const auto& [f, J] : truth) {
    std::vector<cv::Mat> masks;
    for (const Camera& cam : rig.cameras) masks.push_back(ExactSilhouette(cam.name, f));
    const TrackFrameSummary s = tracker.Track(masks);
    for (int c = 0; c < nc; ++c) iou[c] += s.iou[c];
    const double e = (tracker.Joints() - J).rowwise().norm().mean();
    mean_error += e;
    worst_error = std::max(worst_error, e);
    ++frames;
  }
  ASSERT_GT(frames, 0);
  mean_error /= frames;
  std::cerr << "exact silhouettes: joint error mean " << mean_error * 1e3 << " mm, worst frame "
            << worst_error * 1e3 << " mm\n";
  for (int c = 0; c < nc; ++c)
    std::cerr << "  " << rig.cameras[c].name << ": IoU " << iou[c] / frames << "\n";
  // The template is the performer, so a perfect fit gives IoU 1 and no joint error. Measured:
  // IoU 0.980-0.983 per camera, joints 2.4 mm mean, 13 mm worst frame (before point-to-line
  // cover residuals and the full-resolution iteration: 0.945-0.955, 10 / 23 mm). What remains
  // is the LM stopping short and poses the silhouettes do not fix (twists of the forearms);
  // the bounds keep a margin of about half the remaining IoU error.
  constexpr double kMinFitIoU = 0.97;
  constexpr double kMaxMeanJointError = 0.005, kMaxWorstFrameJointError = 0.025;  // m
  for (int c = 0; c < nc; ++c) EXPECT_GT(iou[c] / frames, kMinFitIoU) << rig.cameras[c].name;
  EXPECT_LT(mean_error, kMaxMeanJointError);
  EXPECT_LT(worst_error, kMaxWorstFrameJointError);
}

}  // namespace
}  // namespace mvcap
