// The tracking stage on the embedded performance fixture (testdata/performance): 8 cameras,
// 480x360, MJPEG, clean plates. Measures joint error against performance_gt/joints.csv and the
// IoU of the tracked template against the exact silhouettes, with all cameras and with cam07
// held out. Labelled `slow`. Prints the figures (fixture_error_sources_test separates the
// silhouettes' share of the error from the fit's).

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <opencv2/imgcodecs.hpp>

#include "calibration/rig.h"
#include "capture/take.h"
#include "deform/mesh_io.h"
#include "deform/skinned_mesh.h"
#include "tracking/pose_tracker.h"
#include "tracking/take_tracker.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

const fs::path kData = MVCAP_TESTDATA_DIR;

struct Figures {
  double mean_error = 0, worst_error = 0;
  std::vector<double> iou_exact;  // per rig camera
};

Figures RunFixture(const std::vector<std::string>& cameras, const std::string& out) {
  Figures fig;
  Take take;
  Rig rig;
  SkinnedMesh body;
  std::string error;
  EXPECT_TRUE(ReadTake((kData / "performance").string(), ReadTakeOptions(), &take, &error))
      << error;
  EXPECT_TRUE(ReadRig((kData / "rig.yaml").string(), &rig, &error)) << error;
  EXPECT_TRUE(ReadSkinnedMesh((kData / "bodies/template.ply").string(),
                              (kData / "bodies/template.json").string(), &body, &error))
      << error;
  TakeTrackOptions options;
  options.cameras = cameras;
  options.write_overlays = false;
  TrackReport report;
  EXPECT_TRUE(TrackTake(take, rig, body, options, out, &report, &error)) << error;
  std::map<int, Eigen::MatrixX3d> truth, ours;
  EXPECT_TRUE(ReadJointsCsv((kData / "performance_gt/joints.csv").string(), body.skeleton.names,
                            &truth, &error))
      << error;
  EXPECT_TRUE(ReadJointsCsv(out + "/joints.csv", body.skeleton.names, &ours, &error)) << error;
  fig.iou_exact.assign(rig.cameras.size(), 0);
  int n = 0;
  for (const auto& [f, J] : ours) {
    const double e = (J - truth.at(f)).rowwise().norm().mean();
    fig.mean_error += e;
    fig.worst_error = std::max(fig.worst_error, e);
    char name[32];
    std::snprintf(name, sizeof name, "%06d", f);
    TriMesh m;
    EXPECT_TRUE(ReadMesh(out + "/template_mesh/" + name + ".ply", &m, &error)) << error;
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      const cv::Mat gt = cv::imread((kData / "performance_gt/silhouettes" / rig.cameras[c].name /
                                     (std::string(name) + ".png"))
                                        .string(),
                                    cv::IMREAD_GRAYSCALE);
      fig.iou_exact[c] += SilhouetteIoU(rig.cameras[c], m.V, m.F, gt);
    }
    ++n;
  }
  fig.mean_error /= n;
  for (double& v : fig.iou_exact) v /= n;
  std::cerr << "frames " << n << ", fps " << report.fps << " (silhouettes "
            << report.timings_s["silhouettes"] / n * 1e3 << " ms, fit "
            << report.timings_s["fit"] / n * 1e3 << " ms, iou " << report.timings_s["iou"] / n * 1e3
            << " ms per frame), joint error mean " << fig.mean_error * 1e3 << " mm, worst frame "
            << fig.worst_error * 1e3 << " mm\n";
  for (size_t c = 0; c < rig.cameras.size(); ++c)
    std::cerr << "  " << rig.cameras[c].name << ": IoU vs exact " << fig.iou_exact[c] << "\n";
  for (size_t c = 0; c < report.cameras.size(); ++c)
    std::cerr << "  " << report.cameras[c] << ": IoU vs extracted "
              << report.MeanIoU(static_cast<int>(c)) << "\n";
  return fig;
}

TEST(FixtureTrack, AllCamerasAndHeldOutCamera) {
  if (!fs::exists(kData / "performance/take.json")) GTEST_SKIP() << "no fixtures in " << kData;
  const fs::path out =
      fs::temp_directory_path() / ("mvcap_fixture_track_" + std::to_string(::getpid()));
  const Figures all = RunFixture({}, (out / "all").string());
  const Figures held = RunFixture({"cam00", "cam01", "cam02", "cam03", "cam04", "cam05", "cam06"},
                                  (out / "held").string());
  // The tracking targets, asserted as they stand. Measured with the defaults (8 cameras): joint
  // error mean 4.7 mm, worst frame 17 mm; IoU against the exact silhouettes 0.967-0.973 per
  // camera; cam07 held out: 0.966, joints 5.1 / 33 mm. The run is deterministic on one
  // platform; the margins to the targets (>= 0.017 IoU, >= 2.5x on the joint error) absorb a
  // different MJPEG decoder or floating-point order, which move the extracted silhouettes by
  // single edge pixels (0.001-0.003 IoU in fixture_error_sources_test).
  constexpr double kMaxMeanJointError = 0.020, kMaxWorstFrameJointError = 0.050;  // m
  constexpr double kMinMeanIoU = 0.95, kMinHeldOutIoU = 0.92;
  EXPECT_LT(all.mean_error, kMaxMeanJointError);
  EXPECT_LT(all.worst_error, kMaxWorstFrameJointError);
  for (size_t c = 0; c < all.iou_exact.size(); ++c)
    EXPECT_GE(all.iou_exact[c], kMinMeanIoU) << "camera " << c;
  EXPECT_LT(held.mean_error, kMaxMeanJointError);
  EXPECT_LT(held.worst_error, kMaxWorstFrameJointError);
  EXPECT_GE(held.iou_exact.back(), kMinHeldOutIoU) << "held-out cam07";
  std::error_code ec;
  fs::remove_all(out, ec);
}

}  // namespace
}  // namespace mvcap
