// `mvcap blender` end to end on the fixtures (labelled slow: starts Blender; skipped without it):
// a few tracked frames of testdata/performance and the scan animated by them, built into one
// .blend with .abc and .fbx, read back by tests/export/blender_scene_check.py. And the template
// .glb and the animation .glb of the same pose coincide in Blender.

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "calibration/rig.h"
#include "deform/animation_io.h"
#include "deform/mesh_io.h"
#include "deform/skinned_mesh.h"
#include "studio/body_generator.h"
#include "tracking/gltf_template.h"
#include "tracking/track_io.h"

// After Eigen (opencv2/core/eigen.hpp needs it).
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace fs = std::filesystem;

namespace mvcap {
namespace {

// Blender holds positions as float32: a coordinate under 4 m rounds by at most 2^-22 m = 2.4e-7
// m per conversion; the .glb (base + morph offset), the shape-key blend, Alembic's and FBX's own
// float storage add a few such roundings, far below the 0.01 mm required of the export.
constexpr double kVertexTolerance = 1e-5;     // m, the export's required 0.01 mm
constexpr double kProjectionTolerance = 0.5;  // px, the export's target (no distortion)
constexpr double kFbxJointTolerance = 1e-3;   // m, the export's required 1 mm

bool HaveBlender() { return std::system("blender --version > /dev/null 2>&1") == 0; }

// Debian 12's Blender 3.4 is built without Alembic (bpy.app.build_options.alembic is False).
bool BlenderHasAlembic() {
  return std::system(
             "blender -b --factory-startup --python-expr \"import bpy, sys; "
             "sys.exit(0 if bpy.app.build_options.alembic else 3)\" > /dev/null 2>&1") == 0;
}

int RunLogged(const std::string& cmd, const fs::path& log) {
  const std::string full = cmd + " > '" + log.string() + "' 2>&1";
  const int s = std::system(full.c_str());
  return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

std::string Mvcap(const std::string& args) { return std::string("'") + MVCAP_BINARY + "' " + args; }

std::string Check(const std::string& args) {
  return "blender -b --factory-startup --python-exit-code 1 --python '" MVCAP_SOURCE_DIR
         "/tests/export/blender_scene_check.py' -- " +
         args;
}

Eigen::MatrixX3d Points(const nlohmann::json& list) {
  Eigen::MatrixX3d P(static_cast<Eigen::Index>(list.size()), 3);
  for (size_t i = 0; i < list.size(); ++i)
    for (int c = 0; c < 3; ++c) P(static_cast<Eigen::Index>(i), c) = list[i][c].get<double>();
  return P;
}

// For each row of `query`, the row of `reference` nearest to it (a 1 cm grid; the meshes'
// vertices are distinct at that scale's neighbourhood search). -1 when none within 1 cm.
std::vector<int> NearestRows(const Eigen::MatrixX3d& reference, const Eigen::MatrixX3d& query) {
  constexpr double kCell = 0.01;
  std::map<std::array<long, 3>, std::vector<int>> grid;
  auto key = [&](const Eigen::RowVector3d& p) {
    return std::array<long, 3>{std::lround(std::floor(p.x() / kCell)),
                               std::lround(std::floor(p.y() / kCell)),
                               std::lround(std::floor(p.z() / kCell))};
  };
  for (Eigen::Index i = 0; i < reference.rows(); ++i) grid[key(reference.row(i))].push_back(int(i));
  std::vector<int> out(static_cast<size_t>(query.rows()), -1);
  for (Eigen::Index i = 0; i < query.rows(); ++i) {
    const auto k = key(query.row(i));
    double best = kCell;
    for (long dx = -1; dx <= 1; ++dx)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find({k[0] + dx, k[1] + dy, k[2] + dz});
          if (it == grid.end()) continue;
          for (int r : it->second) {
            const double d = (reference.row(r) - query.row(i)).norm();
            if (d < best) best = d, out[static_cast<size_t>(i)] = r;
          }
        }
  }
  return out;
}

// max_i |blender.row(i) - expected.row(map[i])|.
double MaxMappedDistance(const Eigen::MatrixX3d& blender, const Eigen::MatrixX3d& expected,
                         const std::vector<int>& map) {
  double worst = 0;
  for (Eigen::Index i = 0; i < blender.rows(); ++i) {
    const int r = map[static_cast<size_t>(i)];
    worst = std::max(worst, r < 0 ? 1e9 : (blender.row(i) - expected.row(r)).norm());
  }
  return worst;
}

class BlenderScene : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!HaveBlender()) return;
    dir_ = fs::temp_directory_path() / ("mvcap_blender_scene_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const std::string td = MVCAP_TESTDATA_DIR;
    // Four frames from source frame 3: the exports must keep the take's frame numbers.
    status_ = RunLogged(
        Mvcap("track --take '" + td + "/performance' --rig '" + td + "/rig.yaml' --template '" +
              td + "/bodies/template.json' --out '" + (dir_ / "results/tracking").string() +
              "' --first-frame 3 --max-frames 4 --no-overlays"),
        dir_ / "track.log");
    if (status_ != 0) return;
    for (const char* format : {"glb", "ply"}) {
      const fs::path out = dir_ / (std::string(format) == "glb" ? "results/animation" : "ply");
      status_ = RunLogged(
          Mvcap("animate --scan '" + td + "/bodies/scan.ply' --template-seq '" +
                (dir_ / "results/tracking/template_mesh").string() + "' --template-skin '" + td +
                "/bodies/template.json' --out '" + out.string() + "' --format " + format),
          dir_ / (std::string("animate_") + format + ".log"));
      if (status_ != 0) return;
    }
    alembic_ = BlenderHasAlembic();
    const std::string abc = alembic_ ? (dir_ / "take.abc").string() : "-";
    status_ = RunLogged(
        Mvcap("blender --results '" + (dir_ / "results").string() + "' --take '" + td +
              "/performance' --rig '" + td + "/rig.yaml' --out '" + (dir_ / "take.blend").string() +
              "' --fbx '" + (dir_ / "take.fbx").string() + "'" +
              (alembic_ ? " --abc '" + abc + "'" : std::string())),
        dir_ / "blender.log");
    if (status_ != 0) return;
    status_ = RunLogged(
        Check("scene '" + (dir_ / "take.blend").string() + "' '" + abc + "' '" +
              (dir_ / "take.fbx").string() + "' 3,5,6 '" + (dir_ / "check.json").string() + "'"),
        dir_ / "check.log");
    if (status_ != 0) return;
    std::ifstream in(dir_ / "check.json");
    check_ = nlohmann::json::parse(in);
    // The scan as a PC2 point cache on its rest mesh instead of a .glb, alone in its folder.
    status_ = RunLogged(Mvcap("animate --scan '" + td + "/bodies/scan.ply' --template-seq '" +
                              (dir_ / "results/tracking/template_mesh").string() +
                              "' --template-skin '" + td + "/bodies/template.json' --out '" +
                              (dir_ / "results_pc2/animation").string() + "' --format pc2"),
                        dir_ / "animate_pc2.log");
    if (status_ != 0) return;
    status_ = RunLogged(Mvcap("blender --results '" + (dir_ / "results_pc2").string() +
                              "' --out '" + (dir_ / "pc2.blend").string() + "'"),
                        dir_ / "blender_pc2.log");
    if (status_ != 0) return;
    status_ = RunLogged(Check("scene '" + (dir_ / "pc2.blend").string() + "' - - 3,5,6 '" +
                              (dir_ / "check_pc2.json").string() + "'"),
                        dir_ / "check_pc2.log");
    if (status_ != 0) return;
    std::ifstream in_pc2(dir_ / "check_pc2.json");
    check_pc2_ = nlohmann::json::parse(in_pc2);
  }
  static void TearDownTestSuite() {
    if (!dir_.empty() && !::testing::Test::HasFailure()) fs::remove_all(dir_);
  }
  void SetUp() override {
    if (!HaveBlender()) GTEST_SKIP() << "blender not found on the PATH";
    ASSERT_EQ(status_, 0) << "a stage failed; logs in " << dir_;
  }
  // Source frames 3..6 were tracked: first, middle and last.
  static constexpr int kFrames[3] = {3, 5, 6};
  static fs::path dir_;
  static int status_;
  static bool alembic_;
  static nlohmann::json check_, check_pc2_;
};
fs::path BlenderScene::dir_;
int BlenderScene::status_ = -1;
bool BlenderScene::alembic_ = false;
nlohmann::json BlenderScene::check_;
nlohmann::json BlenderScene::check_pc2_;
constexpr int BlenderScene::kFrames[3];

TEST_F(BlenderScene, TimelineIsTheTakes) {
  EXPECT_DOUBLE_EQ(check_["fps"].get<double>(), 25.0);  // testdata/performance/take.json
  EXPECT_EQ(check_["frame_start"].get<int>(), 3);
  EXPECT_EQ(check_["frame_end"].get<int>(), 6);
}

TEST_F(BlenderScene, CamerasShowTheirVideoFromSourceFrameZero) {
  const nlohmann::json& bg = check_["backgrounds"];
  ASSERT_EQ(bg.size(), 8u) << bg.dump();
  for (const auto& [cam, clip] : bg.items()) {
    EXPECT_EQ(clip[0].get<std::string>(), cam + ".avi");
    EXPECT_EQ(clip[1].get<int>(), 0) << cam;   // video frame k at scene frame k
    EXPECT_EQ(clip[2].get<int>(), 60) << cam;  // testdata/performance has 60 frames
  }
}

TEST_F(BlenderScene, AlembicTimelineIsTheTakes) {
  if (!alembic_) GTEST_SKIP() << "this Blender has no Alembic: .abc timing not checked";
  EXPECT_EQ(check_["abc"]["frame_start"].get<int>(), 3);
  EXPECT_EQ(check_["abc"]["frame_end"].get<int>(), 6);
}

TEST_F(BlenderScene, AbcWithoutAlembicFailsInOneLineAndWritesNothing) {
  if (alembic_) GTEST_SKIP() << "this Blender has Alembic";
  const fs::path out = dir_ / "never";
  const std::string td = MVCAP_TESTDATA_DIR;
  ASSERT_EQ(RunLogged(Mvcap("blender --results '" + (dir_ / "results").string() + "' --rig '" + td +
                            "/rig.yaml' --out '" + (out / "take.blend").string() + "' --abc '" +
                            (out / "take.abc").string() + "'"),
                      dir_ / "no_alembic.log"),
            1);
  std::ifstream in(dir_ / "no_alembic.log");
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  EXPECT_EQ(last.rfind("mvcap: error: ", 0), 0u) << last;
  EXPECT_NE(last.find("without Alembic"), std::string::npos) << last;
  EXPECT_FALSE(fs::exists(out / "take.blend"));
  EXPECT_FALSE(fs::exists(out / "take.abc"));
}

TEST_F(BlenderScene, CamerasProjectBvhJointsAsOpenCvProjectsJointsCsv) {
  Rig rig;
  std::string error;
  ASSERT_TRUE(ReadRig(std::string(MVCAP_TESTDATA_DIR) + "/rig.yaml", &rig, &error)) << error;
  std::vector<std::string> names;
  for (int j = 0; j < kNumStandardJoints; ++j) names.push_back(StandardJointName(j));
  std::map<int, Eigen::MatrixX3d> csv;
  ASSERT_TRUE(ReadJointsCsv((dir_ / "results/tracking/joints.csv").string(), names, &csv, &error))
      << error;
  double worst = 0;
  int compared = 0;
  for (int f : kFrames) {
    const nlohmann::json& frame = check_["frames"][std::to_string(f)];
    for (const Camera& cam : rig.cameras) {
      ASSERT_TRUE(frame["projections"].contains(cam.name)) << cam.name;
      const nlohmann::json& proj = frame["projections"][cam.name];
      std::vector<cv::Point3d> object;
      for (int j = 0; j < kNumStandardJoints; ++j)
        object.emplace_back(csv[f](j, 0), csv[f](j, 1), csv[f](j, 2));
      cv::Mat K, R;
      cv::eigen2cv(cam.K, K);
      cv::eigen2cv(Eigen::Matrix3d(cam.cam_from_world.rotation.toRotationMatrix()), R);
      cv::Mat rvec, tvec = (cv::Mat_<double>(3, 1) << cam.cam_from_world.translation.x(),
                            cam.cam_from_world.translation.y(), cam.cam_from_world.translation.z());
      cv::Rodrigues(R, rvec);
      std::vector<cv::Point2d> pixels;
      cv::projectPoints(object, rvec, tvec, K, cv::noArray(), pixels);
      for (int j = 0; j < kNumStandardJoints; ++j) {
        // The BVH's root is called Hips (tracking/track_io.h).
        const std::string bone = j == 0 ? "Hips" : names[j];
        ASSERT_TRUE(proj.contains(bone)) << bone;
        const double du = proj[bone][0].get<double>() - pixels[j].x;
        const double dv = proj[bone][1].get<double>() - pixels[j].y;
        worst = std::max(worst, std::hypot(du, dv));
        ++compared;
      }
    }
  }
  std::printf(
      "[ info ] Blender camera vs cv::projectPoints of joints.csv: max %.4f px over %d "
      "joint projections\n",
      worst, compared);
  EXPECT_LT(worst, kProjectionTolerance);
}

TEST_F(BlenderScene, ScanMatchesAnimatePlyAtTheSameFrames) {
  TriMesh scan;
  std::string error;
  ASSERT_TRUE(ReadMesh(std::string(MVCAP_TESTDATA_DIR) + "/bodies/scan.ply", &scan, &error))
      << error;
  const std::vector<int> map = NearestRows(scan.V, Points(check_["scan_basis"]));
  double worst_blend = 0, worst_abc = 0, worst_fbx = 0;
  for (int f : kFrames) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.ply", f);
    TriMesh expected;
    ASSERT_TRUE(ReadMesh((dir_ / "ply" / name).string(), &expected, &error)) << error;
    const nlohmann::json& frame = check_["frames"][std::to_string(f)];
    worst_blend = std::max(worst_blend, MaxMappedDistance(Points(frame["scan"]), expected.V, map));
    if (alembic_)
      worst_abc = std::max(
          worst_abc, MaxMappedDistance(Points(check_["abc"]["frames"][std::to_string(f)]["scan"]),
                                       expected.V, map));
    const nlohmann::json& fbx = check_["fbx"]["frames"][std::to_string(f)];
    if (fbx.contains("scan"))
      worst_fbx = std::max(worst_fbx, MaxMappedDistance(Points(fbx["scan"]), expected.V, map));
  }
  std::printf(
      "[ info ] scan vs animate --format ply: .blend max %.3g m, .abc re-imported max %.3g m, "
      ".fbx re-imported (shape keys) max %.3g m\n",
      worst_blend, worst_abc, worst_fbx);
  EXPECT_LT(worst_blend, kVertexTolerance);
  EXPECT_LT(worst_abc, kVertexTolerance);
  // The .fbx carries the scan as shape keys with their animation.
  EXPECT_LT(worst_fbx, kVertexTolerance);
  EXPECT_TRUE(check_["fbx"]["frames"]["3"].contains("scan"));
}

TEST_F(BlenderScene, Pc2ScanMatchesAnimatePlyAtTheSameFrames) {
  TriMesh scan;
  std::string error;
  ASSERT_TRUE(ReadMesh(std::string(MVCAP_TESTDATA_DIR) + "/bodies/scan.ply", &scan, &error))
      << error;
  const std::vector<int> map = NearestRows(scan.V, Points(check_pc2_["scan_basis"]));
  double worst = 0;
  for (int f : kFrames) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.ply", f);
    TriMesh expected;
    ASSERT_TRUE(ReadMesh((dir_ / "ply" / name).string(), &expected, &error)) << error;
    worst =
        std::max(worst, MaxMappedDistance(Points(check_pc2_["frames"][std::to_string(f)]["scan"]),
                                          expected.V, map));
  }
  std::printf(
      "[ info ] scan from animation.pc2 in the .blend vs animate --format ply: max %.3g m\n",
      worst);
  EXPECT_LT(worst, kVertexTolerance);
  // The timeline from the animation's report.json alone.
  EXPECT_EQ(check_pc2_["frame_start"].get<int>(), 3);
  EXPECT_EQ(check_pc2_["frame_end"].get<int>(), 6);
  EXPECT_DOUBLE_EQ(check_pc2_["fps"].get<double>(), 25.0);
}

TEST_F(BlenderScene, TemplateMatchesTemplatePlyAndAlembic) {
  double worst_blend = 0, worst_abc = 0;
  std::string error;
  for (int f : kFrames) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.ply", f);
    TriMesh expected;
    ASSERT_TRUE(
        ReadMesh((dir_ / "results/tracking/template_mesh" / name).string(), &expected, &error))
        << error;
    const Eigen::MatrixX3d blend = Points(check_["frames"][std::to_string(f)]["template"]);
    const std::vector<int> map = NearestRows(expected.V, blend);
    worst_blend = std::max(worst_blend, MaxMappedDistance(blend, expected.V, map));
    if (!alembic_) continue;
    const Eigen::MatrixX3d abc = Points(check_["abc"]["frames"][std::to_string(f)]["template"]);
    ASSERT_EQ(abc.rows(), blend.rows());
    worst_abc = std::max(worst_abc, (abc - blend).rowwise().norm().maxCoeff());
  }
  std::printf(
      "[ info ] template vs template_mesh/*.ply: .blend max %.3g m; .abc vs .blend max %.3g m%s\n",
      worst_blend, worst_abc, alembic_ ? "" : " (no Alembic in this Blender)");
  EXPECT_LT(worst_blend, kVertexTolerance);
  EXPECT_LT(worst_abc, kVertexTolerance);
  if (alembic_) {
    EXPECT_GE(check_["abc"]["cameras"].size(), 8u);
  }
}

TEST_F(BlenderScene, FbxJointsMatchJointsCsv) {
  std::vector<std::string> names;
  for (int j = 0; j < kNumStandardJoints; ++j) names.push_back(StandardJointName(j));
  std::map<int, Eigen::MatrixX3d> csv;
  std::string error;
  ASSERT_TRUE(ReadJointsCsv((dir_ / "results/tracking/joints.csv").string(), names, &csv, &error))
      << error;
  double worst = 0;
  for (int f : kFrames) {
    const nlohmann::json& joints = check_["fbx"]["frames"][std::to_string(f)]["joints"];
    for (int j = 0; j < kNumStandardJoints; ++j) {
      const std::string bone = j == 0 ? "Hips" : names[j];
      ASSERT_TRUE(joints.contains(bone)) << bone;
      const Eigen::Vector3d b(joints[bone][0], joints[bone][1], joints[bone][2]);
      worst = std::max(worst, (b - csv[f].row(j).transpose()).norm());
    }
  }
  std::printf("[ info ] .fbx re-imported joints vs joints.csv: max %.3g m\n", worst);
  EXPECT_LT(worst, kFbxJointTolerance);
}

TEST(BlenderFacing, TemplateGlbAndAnimationGlbOfOnePoseCoincide) {
  if (!HaveBlender()) GTEST_SKIP() << "blender not found on the PATH";
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_blender_facing_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const SkinnedMesh body = GenerateBody(BodyParams::Template());
  std::string error;
  ASSERT_TRUE(WriteGltfTemplate((dir / "template.glb").string(), body, &error)) << error;
  ASSERT_TRUE(WriteGlbMorphAnimation((dir / "animation.glb").string(), body.mesh.V, body.mesh.F,
                                     {body.mesh.V}, {0.0}, {0}, 25.0, &error))
      << error;
  ASSERT_EQ(RunLogged(Check("facing '" + (dir / "template.glb").string() + "' '" +
                            (dir / "animation.glb").string() + "' '" +
                            (dir / "facing.json").string() + "'"),
                      dir / "facing.log"),
            0)
      << "see " << dir / "facing.log";
  std::ifstream in(dir / "facing.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  const Eigen::MatrixX3d templ = Points(j["template"]), anim = Points(j["animation"]);
  // Both land on the body itself in mvcap's world; a half turn about z would move the toes by
  // about 0.3 m and the arms' vertices onto nothing.
  const double t = MaxMappedDistance(templ, body.mesh.V, NearestRows(body.mesh.V, templ));
  const double a = MaxMappedDistance(anim, body.mesh.V, NearestRows(body.mesh.V, anim));
  std::printf(
      "[ info ] in Blender: template .glb vs body max %.3g m, animation .glb vs body max %.3g m\n",
      t, a);
  EXPECT_LT(t, kVertexTolerance);
  EXPECT_LT(a, kVertexTolerance);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcap
