// End to end on a rendered take: colour frames with room, lit body, shadows, sensor noise and
// MJPEG compression, clean plates; silhouettes + tracking + outputs.

#include "tracking/take_tracker.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "capture/take_reader.h"
#include "render/scene.h"
#include "studio/body_generator.h"
#include "studio/fixtures.h"
#include "studio/motion.h"
#include "studio/take_writer.h"
#include "tests/tracking/synthetic_scene.h"
#include "tracking/track_io.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

constexpr int kFrames = 10;

// Minimal BVH reader for the check of our own writer: joint world positions per frame, in the
// BVH's Y-up frame converted back to world z-up.
struct BvhJoint {
  std::string name;
  int parent = -1;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  int channels = 0;
};

bool ReadBvhPositions(const std::string& path, std::vector<std::string>* names,
                      std::vector<Eigen::MatrixX3d>* frames) {
  std::ifstream f(path);
  std::string tok;
  std::vector<BvhJoint> joints;
  std::vector<int> stack;
  bool end_site = false;
  while (f >> tok) {
    if (tok == "ROOT" || tok == "JOINT") {
      BvhJoint j;
      f >> j.name;
      j.parent = stack.empty() ? -1 : stack.back();
      joints.push_back(j);
    } else if (tok == "End") {
      f >> tok;
      end_site = true;
    } else if (tok == "{") {
      stack.push_back(end_site ? -2 : static_cast<int>(joints.size()) - 1);
      end_site = false;
    } else if (tok == "}") {
      stack.pop_back();
    } else if (tok == "OFFSET") {
      Eigen::Vector3d o;
      f >> o.x() >> o.y() >> o.z();
      if (stack.back() >= 0) joints[stack.back()].offset = o;
    } else if (tok == "CHANNELS") {
      f >> joints.back().channels;
      for (int i = 0; i < joints.back().channels; ++i) f >> tok;
    } else if (tok == "MOTION") {
      break;
    }
  }
  int n = 0;
  double ft;
  f >> tok >> n >> tok >> tok >> ft;  // "Frames:" n "Frame" "Time:" t
  Eigen::Matrix3d C;                  // world from BVH: (x, y, z)_bvh = (x, z, -y)_world
  C << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  names->clear();
  for (const BvhJoint& j : joints) names->push_back(j.name);
  for (int k = 0; k < n; ++k) {
    Eigen::MatrixX3d P(joints.size(), 3);
    std::vector<Eigen::Matrix3d> R(joints.size());
    std::vector<Eigen::Vector3d> pos(joints.size());
    for (size_t j = 0; j < joints.size(); ++j) {
      Eigen::Vector3d t = joints[j].offset;
      if (joints[j].channels == 6) f >> t.x() >> t.y() >> t.z();
      double z, x, y;
      f >> z >> x >> y;
      const double d = M_PI / 180;
      const Eigen::Matrix3d local = (Eigen::AngleAxisd(z * d, Eigen::Vector3d::UnitZ()) *
                                     Eigen::AngleAxisd(x * d, Eigen::Vector3d::UnitX()) *
                                     Eigen::AngleAxisd(y * d, Eigen::Vector3d::UnitY()))
                                        .toRotationMatrix();
      const int p = joints[j].parent;
      R[j] = p < 0 ? local : Eigen::Matrix3d(R[p] * local);
      pos[j] = p < 0 ? t : Eigen::Vector3d(pos[p] + R[p] * joints[j].offset);
      P.row(j) = (C * pos[j]).transpose();
    }
    frames->push_back(P);
  }
  return n > 0;
}

class RenderedTake : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() /
                        ("mvcap_track_take_" + std::to_string(::getpid())));
    fs::create_directories(*dir_ / "take");
    rig_ = new Rig(MakeRingRig(FixtureOptions::DefaultRig()));
    const SkinnedMesh& body = testing::TemplateBody();
    poses_ = new std::vector<Pose>(PerformanceMotion(body.skeleton, 48, 25.0));
    poses_->resize(kFrames);
    exact_ = new std::vector<cv::Mat>();
    std::string error;
    auto writer =
        SyntheticTakeWriter::Open((*dir_ / "take").string(), *rig_, SyntheticTakeOptions(), &error);
    ASSERT_TRUE(writer) << error;
    Eigen::VectorXi labels(body.mesh.F.rows());
    for (Eigen::Index f = 0; f < body.mesh.F.rows(); ++f)
      labels[f] = body.labels[body.mesh.F(f, 0)];
    std::vector<std::unique_ptr<SceneRenderer>> scenes;
    SceneRenderer::Options so;
    so.room_supersampling = 1;
    for (size_t c = 0; c < rig_->cameras.size(); ++c) {
      scenes.push_back(std::make_unique<SceneRenderer>(rig_->cameras[c], so));
      ASSERT_TRUE(
          writer->SetBackground(static_cast<int>(c), scenes[c]->RenderCleanPlate(17 + c), &error));
    }
    for (int f = 0; f < kFrames; ++f) {
      const Eigen::MatrixX3d V = SkinVertices(body, (*poses_)[f]);
      std::vector<cv::Mat> images(rig_->cameras.size());
      for (size_t c = 0; c < rig_->cameras.size(); ++c) {
        cv::Mat sil;
        scenes[c]->RenderFrame(V, body.mesh.F, labels, body.mesh.V, 1000 * f + c, &images[c], &sil);
        exact_->push_back(sil);
      }
      writer->Add(images);
    }
    ASSERT_TRUE(writer->Finish(&error)) << error;
    ASSERT_TRUE(WriteRig((*dir_ / "rig.yaml").string(), *rig_, &error)) << error;
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    if (!std::getenv("MVCAP_KEEP_TEST_OUTPUT")) fs::remove_all(*dir_, ec);
    delete dir_;
    delete rig_;
    delete poses_;
    delete exact_;
  }
  static fs::path* dir_;
  static Rig* rig_;
  static std::vector<Pose>* poses_;
  static std::vector<cv::Mat>* exact_;  // [frame * cameras + camera]
};
std::vector<cv::Mat>* RenderedTake::exact_ = nullptr;
fs::path* RenderedTake::dir_ = nullptr;
Rig* RenderedTake::rig_ = nullptr;
std::vector<Pose>* RenderedTake::poses_ = nullptr;

TEST_F(RenderedTake, TracksFromColourVideoAndWritesConsistentOutputs) {
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake((*dir_ / "take").string(), ReadTakeOptions(), &take, &error)) << error;
  const SkinnedMesh& body = testing::TemplateBody();
  TakeTrackOptions options;
  for (size_t c = 0; c + 1 < rig_->cameras.size(); ++c)
    options.cameras.push_back(rig_->cameras[c].name);
  options.write_overlays = true;
  const std::string out = (*dir_ / "out").string();
  TrackReport report;
  ASSERT_TRUE(TrackTake(take, *rig_, body, options, out, &report, &error)) << error;
  ASSERT_EQ(static_cast<int>(report.frames.size()), kFrames);
  ASSERT_EQ(report.cameras.size(), rig_->cameras.size());  // 7 fitted + the held-out one
  EXPECT_EQ(report.cameras.back(), rig_->cameras.back().name);

  // Joints against the ground truth.
  std::map<int, Eigen::MatrixX3d> joints;
  ASSERT_TRUE(ReadJointsCsv(out + "/joints.csv", body.skeleton.names, &joints, &error)) << error;
  ASSERT_EQ(static_cast<int>(joints.size()), kFrames);
  double sum = 0, worst = 0;
  for (int f = 0; f < kFrames; ++f) {
    const double e =
        (joints[f] - JointPositions(body.skeleton, (*poses_)[f])).rowwise().norm().mean();
    sum += e;
    worst = std::max(worst, e);
  }
  std::cerr << "joint error mean " << sum / kFrames << " m, worst frame " << worst << " m\n";
  for (size_t c = 0; c < report.cameras.size(); ++c)
    std::cerr << report.cameras[c] << " mean IoU " << report.MeanIoU(static_cast<int>(c)) << "\n";
  // Regression bounds measured on this rendered video (mean 34 mm, worst 55 mm, IoU 0.79-0.87
  // against the extracted silhouettes), NOT the targets (20 / 50 mm, 0.95): the
  // silhouettes of MJPEG video (IoU 0.85-0.93 against the exact ones, skin-coloured forearms
  // over the wooden floor are lost) limit it. On exact silhouettes the tracker meets the
  // targets (pose_tracker_test); on the 60-frame fixture the defaults reach 13 mm
  // (fixture_track_test): these first 10 frames start from the visual-hull initialization.
  constexpr double kMaxMeanJointError = 0.060, kMaxWorstJointError = 0.080;
  constexpr double kMinIoU = 0.75, kMinHeldOutIoU = 0.70;
  EXPECT_LT(sum / kFrames, kMaxMeanJointError);
  EXPECT_LT(worst, kMaxWorstJointError);
  for (size_t c = 0; c + 1 < report.cameras.size(); ++c)
    EXPECT_GT(report.MeanIoU(static_cast<int>(c)), kMinIoU) << report.cameras[c];
  EXPECT_GT(report.MeanIoU(static_cast<int>(report.cameras.size()) - 1), kMinHeldOutIoU)
      << "held out";

  // The BVH reproduces joints.csv.
  std::vector<std::string> names;
  std::vector<Eigen::MatrixX3d> bvh;
  ASSERT_TRUE(ReadBvhPositions(out + "/motion.bvh", &names, &bvh));
  ASSERT_EQ(static_cast<int>(bvh.size()), kFrames);
  ASSERT_EQ(names.size(), body.skeleton.names.size());
  EXPECT_EQ(names[0], "Hips");
  constexpr double kBvhTolerance = 1e-5;  // 8 significant digits of degrees and metres
  for (int f = 0; f < kFrames; ++f)
    EXPECT_LT((bvh[f] - joints[f]).cwiseAbs().maxCoeff(), kBvhTolerance) << "frame " << f;

  // The moving template and the report.
  EXPECT_TRUE(fs::exists(out + "/template_mesh/000000.ply"));
  EXPECT_TRUE(fs::exists(out + "/template_mesh/000009.ply"));
  EXPECT_TRUE(fs::exists(out + "/overlay/cam00.avi"));
  std::ifstream rj(out + "/report.json");
  const nlohmann::json j = nlohmann::json::parse(rj);
  EXPECT_EQ(j["iou"]["cam00"].size(), static_cast<size_t>(kFrames));
  EXPECT_GT(j["fps"].get<double>(), 0);
  EXPECT_TRUE(j["timings_s"].contains("silhouettes"));
  // Per frame: the confidence is the weakest fitted camera's IoU (the held-out one excluded),
  // the state one of the tracker's.
  ASSERT_EQ(j["confidence"].size(), static_cast<size_t>(kFrames));
  ASSERT_EQ(j["state"].size(), static_cast<size_t>(kFrames));
  const std::set<std::string> states = {"tracked", "initialized", "reinitialized", "recovered",
                                        "backward"};
  for (int f = 0; f < kFrames; ++f) {
    double weakest = 1;
    for (size_t c = 0; c + 1 < report.cameras.size(); ++c)
      weakest = std::min(weakest, report.iou[c][f]);
    EXPECT_NEAR(j["confidence"][f].get<double>(), weakest, 1e-12) << "frame " << f;
    EXPECT_TRUE(states.count(j["state"][f].get<std::string>())) << j["state"][f];
  }
  // The shape stage (on by default) initialized the first frame and re-fitted its pose; the
  // take continues from that pose instead of initializing a second time.
  EXPECT_TRUE(j["state"][0] == "tracked" || j["state"][0] == "backward") << j["state"][0];
}

// The take shows the template itself, so the adapted shape must stay near identity and the
// track must keep the regression bounds of the unadapted run above.
TEST_F(RenderedTake, AdaptsTheShapeFirstAndWritesTheAdaptedTemplate) {
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake((*dir_ / "take").string(), ReadTakeOptions(), &take, &error)) << error;
  const SkinnedMesh& body = testing::TemplateBody();
  TakeTrackOptions options;
  options.adapt_shape = true;
  options.shape_frames = 4;
  options.write_overlays = false;
  options.write_meshes = false;
  const std::string out = (*dir_ / "out_shape").string();
  TrackReport report;
  ASSERT_TRUE(TrackTake(take, *rig_, body, options, out, &report, &error)) << error;
  ASSERT_EQ(static_cast<int>(report.frames.size()), kFrames);
  ASSERT_FALSE(report.notes.empty());
  std::cerr << report.notes.front() << "\n";
  EXPECT_EQ(report.notes.front().rfind("shape ", 0), 0u);
  SkinnedMesh adapted;
  ASSERT_TRUE(ReadSkinnedMesh(out + "/template_adapted.ply", out + "/template_adapted.json",
                              &adapted, &error))
      << error;
  ASSERT_EQ(adapted.num_vertices(), body.num_vertices());
  // Same body: every joint within 5% of a 0.5 m segment (25 mm) of the template's.
  const double joint_shift = (adapted.skeleton.RestPositions() - body.skeleton.RestPositions())
                                 .rowwise()
                                 .norm()
                                 .maxCoeff();
  std::cerr << "largest rest joint shift " << joint_shift << " m\n";
  EXPECT_LT(joint_shift, 0.025);
  std::map<int, Eigen::MatrixX3d> joints;
  ASSERT_TRUE(ReadJointsCsv(out + "/joints.csv", body.skeleton.names, &joints, &error)) << error;
  double sum = 0;
  for (int f = 0; f < kFrames; ++f)
    sum += (joints[f] - JointPositions(body.skeleton, (*poses_)[f])).rowwise().norm().mean();
  std::cerr << "joint error mean " << sum / kFrames << " m\n";
  for (size_t c = 0; c < report.cameras.size(); ++c)
    std::cerr << report.cameras[c] << " mean IoU " << report.MeanIoU(static_cast<int>(c)) << "\n";
  EXPECT_LT(sum / kFrames, 0.060);  // the unadapted run's bound (TracksFromColourVideo...)
  for (size_t c = 0; c < report.cameras.size(); ++c)
    EXPECT_GT(report.MeanIoU(static_cast<int>(c)), 0.75) << report.cameras[c];
}

TEST_F(RenderedTake, SilhouettesCommandStageWritesMasksAndStats) {
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake((*dir_ / "take").string(), ReadTakeOptions(), &take, &error)) << error;
  std::vector<SilhouetteTakeStats> stats;
  ASSERT_TRUE(ExtractTakeSilhouettes(take, SilhouetteOptions(), 25, (*dir_ / "sil").string(),
                                     &stats, &error))
      << error;
  ASSERT_EQ(stats.size(), take.cameras.size());
  for (const SilhouetteTakeStats& s : stats) {
    EXPECT_EQ(s.background, "plate");
    EXPECT_EQ(s.frames, kFrames);
    EXPECT_EQ(s.empty_frames, 0);
    EXPECT_GT(s.mean_silhouette_px, 1000);
  }
  EXPECT_TRUE(fs::exists(*dir_ / "sil" / "silhouettes" / "stats.json"));
  EXPECT_TRUE(fs::exists(*dir_ / "sil" / "silhouettes" / "cam00.avi"));
}

TEST_F(RenderedTake, SilhouettesMatchTheRenderersExactSilhouettes) {
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTake((*dir_ / "take").string(), ReadTakeOptions(), &take, &error)) << error;
  std::vector<BackgroundModel> bg;
  ASSERT_TRUE(BuildBackgrounds(take, 25, &bg, &error)) << error;
  auto reader = TakeReader::Open(take, &error);
  ASSERT_TRUE(reader) << error;
  std::vector<cv::Mat> images;
  const int nc = static_cast<int>(take.cameras.size());
  std::vector<double> sum(nc, 0);
  for (int f = 0; f < kFrames; ++f) {
    ASSERT_TRUE(reader->Read(&images, &error)) << error;
    for (int c = 0; c < nc; ++c) {
      SilhouetteOptions so = VideoSilhouetteOptions();
      if (std::getenv("MVCAP_K")) so.k_sigma = std::atof(std::getenv("MVCAP_K"));
      if (std::getenv("MVCAP_PF")) so.prefilter_sigma_px = std::atof(std::getenv("MVCAP_PF"));
      if (std::getenv("MVCAP_SH")) so.shadow_min_brightness = std::atof(std::getenv("MVCAP_SH"));
      if (std::getenv("MVCAP_ER")) so.final_erode_px = std::atoi(std::getenv("MVCAP_ER"));
      if (std::getenv("MVCAP_SF")) so.shadow_chroma_factor = std::atof(std::getenv("MVCAP_SF"));
      if (std::getenv("MVCAP_CL")) so.close_radius_px = std::atoi(std::getenv("MVCAP_CL"));
      SilhouetteExtractor ex(bg[c], so);
      cv::Mat mask;
      ex.Extract(images[c], &mask);
      sum[c] += MaskIoU(mask, (*exact_)[f * nc + c]);
      if (f == 0 && std::getenv("MVCAP_DEBUG_SIL")) {
        cv::Mat vis(mask.size(), CV_8UC3, cv::Scalar(0, 0, 0));
        vis.setTo(cv::Scalar(255, 255, 255), mask & (*exact_)[f * nc + c]);
        vis.setTo(cv::Scalar(0, 0, 255), mask & ~(*exact_)[f * nc + c]);  // false positive red
        vis.setTo(cv::Scalar(255, 0, 0), ~mask & (*exact_)[f * nc + c]);  // missed blue
        cv::imwrite("/tmp/dbg_sil_" + take.cameras[c].name + ".png", vis);
        cv::imwrite("/tmp/dbg_img_" + take.cameras[c].name + ".png", images[c]);
      }
    }
  }
  for (int c = 0; c < nc; ++c) {
    std::cerr << take.cameras[c].name << " silhouette IoU vs exact " << sum[c] / kFrames << "\n";
    // Measured 0.85-0.93 (MJPEG chroma bleed, forearms over the floor): a regression bound.
    constexpr double kMinSilhouetteIoU = 0.82;
    EXPECT_GT(sum[c] / kFrames, kMinSilhouetteIoU) << take.cameras[c].name;
  }
}

TEST(TrackTake, FailsWithAMessageForAnUnknownCamera) {
  Take take;
  take.dir = "/nonexistent";
  TakeCamera tc;
  tc.name = "cam00";
  take.cameras.push_back(tc);
  Rig rig;
  TakeTrackOptions options;
  options.cameras = {"cam07"};
  std::string error;
  EXPECT_FALSE(
      TrackTake(take, rig, testing::TemplateBody(), options, "/tmp/unused", nullptr, &error));
  EXPECT_EQ(error, "cam07: camera not in the take");
}

}  // namespace
}  // namespace mvcap
