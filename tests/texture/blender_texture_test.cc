// `mvcap texture`'s .glb in Blender 3.4 (labelled slow: starts Blender; skipped without it): the
// fixture's ground-truth body in frames 0 and 40 (40 steps of the walk and the turn apart),
// textured from cam00-cam06 with `--render cam07`, then the .glb imported into Blender
// (tests/texture/blender_texture_render.py) and rendered from cam07 at scene frame 40 (the morph
// animation: a body left in frame 0's pose would miss the silhouette by far more than 1 px).
// Blender's render must match mvcap's
// `--render` image: silhouettes within 1 px, mean colour within 3 grey levels (the issue's
// targets). cam07 is made a pinhole camera (no distortion, fy = fx) in the test's rig, since a
// Blender camera has neither.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calibration/rig.h"
#include "deform/mesh_io.h"
#include "deform/skinned_mesh.h"
#include "render/rasterizer.h"
#include "studio/fixture_poses.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

// Silhouette: every pixel where exactly one of the two renders covers the body lies within 1 px
// (8-neighbourhood) of the other's silhouette. Colour: mean grey over the pixels both cover, 1 px
// in from either outline (edge pixels mix with the transparent background), within 3 grey levels.
constexpr int kSilhouettePx = 1;
constexpr double kMeanGreyLevels = 3.0;
constexpr int kFrame = 40;  // the frame rendered, besides frame 0

const fs::path kFixtures = MVCAP_TESTDATA_DIR;

bool HaveBlender() { return std::system("blender --version > /dev/null 2>&1") == 0; }

int RunLogged(const std::string& cmd, const fs::path& log) {
  const std::string full = cmd + " > '" + log.string() + "' 2>&1";
  const int s = std::system(full.c_str());
  return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// The fixture's template skinned to the ground-truth poses of take frames `frames`, written as
/// NNNNNN.ply into `dir` (the input `mvcap texture --mesh-seq` reads).
std::vector<Eigen::MatrixX3d> WriteGroundTruthMeshes(const fs::path& dir,
                                                     const std::vector<int>& frames) {
  SkinnedMesh body;
  std::string error;
  EXPECT_TRUE(ReadSkinnedMesh((kFixtures / "bodies" / "template.ply").string(),
                              (kFixtures / "bodies" / "template.json").string(), &body, &error))
      << error;
  std::vector<FixturePose> poses;
  EXPECT_TRUE(
      ReadFixturePoses((kFixtures / "performance_gt" / "poses.json").string(), &poses, &error))
      << error;
  fs::create_directories(dir);
  std::vector<Eigen::MatrixX3d> V;
  for (int k : frames) {
    const FixturePose& p = poses.at(k);
    EXPECT_EQ(p.frame, k);
    V.push_back(SkinVertices(body, p.pose));
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.ply", p.frame);
    EXPECT_TRUE(WriteMesh((dir / name).string(), TriMesh{V.back(), body.mesh.F}, &error)) << error;
  }
  return V;
}

/// Pixels of `a` farther than kSilhouettePx from every pixel of `b`.
int PixelsBeyondTolerance(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat grown;
  cv::dilate(b, grown,
             cv::getStructuringElement(cv::MORPH_RECT,
                                       cv::Size(2 * kSilhouettePx + 1, 2 * kSilhouettePx + 1)));
  return cv::countNonZero(a & ~grown);
}

TEST(BlenderTexture, GlbRendersInBlenderAsMvcapRendersIt) {
  if (!HaveBlender()) GTEST_SKIP() << "blender not found on the PATH";
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_blender_texture_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::vector<Eigen::MatrixX3d> V = WriteGroundTruthMeshes(dir / "meshes", {0, kFrame});
  SkinnedMesh body;
  std::string error;
  ASSERT_TRUE(ReadSkinnedMesh((kFixtures / "bodies" / "template.ply").string(),
                              (kFixtures / "bodies" / "template.json").string(), &body, &error));

  Rig rig;
  ASSERT_TRUE(ReadRig((kFixtures / "rig.yaml").string(), &rig, &error)) << error;
  const int c7 = rig.Find("cam07");
  ASSERT_GE(c7, 0);
  Camera& cam = rig.cameras[c7];
  cam.dist.assign(cam.dist.size(), 0.0);
  cam.K(1, 1) = cam.K(0, 0);
  ASSERT_TRUE(WriteRig((dir / "rig.yaml").string(), rig, &error)) << error;

  const std::string cmd =
      std::string("'") + MVCAP_BINARY + "' texture --take '" +
      (kFixtures / "performance").string() + "' --rig '" + (dir / "rig.yaml").string() +
      "' --mesh-seq '" + (dir / "meshes").string() +
      "' --cameras cam00,cam01,cam02,cam03,cam04,cam05,cam06 --atlas-size 1024 --render cam07"
      " --render-every 1 --no-reference --out '" +
      (dir / "texture").string() + "'";
  ASSERT_EQ(RunLogged(cmd, dir / "texture.log"), 0) << ReadAll(dir / "texture.log");

  const Eigen::Matrix3d R = cam.cam_from_world.rotation.toRotationMatrix();
  const Eigen::Vector3d t = cam.cam_from_world.translation;
  nlohmann::json job = {{"glb", (dir / "texture" / "textured.glb").string()},
                        {"fps", 25.0},
                        {"frame", kFrame},
                        {"out", (dir / "blender.png").string()},
                        {"summary", (dir / "blender.json").string()}};
  job["camera"] = {
      {"width", cam.image_width},
      {"height", cam.image_height},
      {"fx", cam.fx()},
      {"cx", cam.cx()},
      {"cy", cam.cy()},
      {"R", {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)}},
      {"t", {t.x(), t.y(), t.z()}}};
  std::ofstream(dir / "job.json") << job.dump(2);
  const std::string blender =
      "blender -b --factory-startup --python-exit-code 1 --python '" MVCAP_SOURCE_DIR
      "/tests/texture/blender_texture_render.py' -- '" +
      (dir / "job.json").string() + "'";
  ASSERT_EQ(RunLogged(blender, dir / "blender.log"), 0) << ReadAll(dir / "blender.log");
  const nlohmann::json summary = nlohmann::json::parse(ReadAll(dir / "blender.json"));
  EXPECT_EQ(summary["faces"].get<int>(), body.mesh.F.rows());
  ASSERT_EQ(summary["images"].size(), 1u) << summary.dump();
  EXPECT_EQ(summary["image_sizes"][0][0].get<int>(), 1024);
  EXPECT_EQ(summary["shape_keys"].get<int>(), 3) << "basis and one morph target per frame";

  // mvcap's render (the left half of render_cam07/000040.png) and its silhouette (the same
  // rasterization of the frame's mesh), Blender's render and its alpha.
  const cv::Mat side =
      cv::imread((dir / "texture" / "render_cam07" / "000040.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(side.empty());
  const cv::Mat ours = side(cv::Rect(0, 0, cam.image_width, cam.image_height));
  RasterBuffers buffers;
  Rasterize(cam, V[1], body.mesh.F, Eigen::VectorXi(), RasterOptions(), &buffers);
  const cv::Mat our_mask = buffers.triangle_id >= 0;
  const cv::Mat rgba = cv::imread((dir / "blender.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(rgba.type(), CV_8UC4);
  ASSERT_EQ(rgba.size(), ours.size());
  std::vector<cv::Mat> ch;
  cv::split(rgba, ch);
  const cv::Mat blender_mask = ch[3] > 127;
  cv::Mat blender_bgr;
  cv::cvtColor(rgba, blender_bgr, cv::COLOR_BGRA2BGR);

  const int ours_px = cv::countNonZero(our_mask), blender_px = cv::countNonZero(blender_mask);
  ASSERT_GT(ours_px, 3000) << "the body covers a good part of cam07";
  const int ours_beyond = PixelsBeyondTolerance(our_mask, blender_mask);
  const int blender_beyond = PixelsBeyondTolerance(blender_mask, our_mask);
  EXPECT_EQ(ours_beyond, 0) << "of " << ours_px << " mvcap silhouette pixels";
  EXPECT_EQ(blender_beyond, 0) << "of " << blender_px << " Blender silhouette pixels";

  cv::Mat both = our_mask & blender_mask;
  cv::erode(both, both, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  cv::Mat grey_ours, grey_blender;
  cv::cvtColor(ours, grey_ours, cv::COLOR_BGR2GRAY);
  cv::cvtColor(blender_bgr, grey_blender, cv::COLOR_BGR2GRAY);
  const double mean_ours = cv::mean(grey_ours, both)[0],
               mean_blender = cv::mean(grey_blender, both)[0];
  cv::Mat diff;
  cv::absdiff(grey_ours, grey_blender, diff);
  const double mean_abs = cv::mean(diff, both)[0];
  std::printf(
      "silhouettes: mvcap %d px, Blender %d px, XOR %d px, beyond 1 px %d / %d; mean grey mvcap "
      "%.2f, "
      "Blender %.2f (mean |difference| per pixel %.2f) over %d px\n",
      ours_px, blender_px, cv::countNonZero(our_mask ^ blender_mask), ours_beyond, blender_beyond,
      mean_ours, mean_blender, mean_abs, cv::countNonZero(both));
  ASSERT_GT(cv::countNonZero(both), ours_px / 2)
      << "the renders overlap where the colour is compared";
  EXPECT_NEAR(mean_blender, mean_ours, kMeanGreyLevels);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcap
