// Imports mvcap's .glb (morph-target animation) and PC2 cache into Blender 3.4 headless and
// checks that Blender plays back the same vertex positions (labelled slow; skipped without
// Blender on the PATH).

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "deform/animation_io.h"
#include "deform/guided_deformation.h"
#include "deform/mesh_io.h"
#include "tests/deform/test_meshes.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

TEST(BlenderCheck, GlbAndPc2PlayBackTheSamePositions) {
  if (std::system("blender --version > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "blender not found on the PATH";
  // A bending arm from the deformation itself: 5 frames.
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  testing::MakeCylinder(0.6, 0.05, 31, 16, &V, &F);
  const std::vector<int> markers = testing::RingMarkers(16, {0, 10, 15, 20, 30}, 4);
  Eigen::MatrixX3d ref(markers.size(), 3);
  for (size_t k = 0; k < markers.size(); ++k) ref.row(k) = V.row(markers[k]);
  GuidedDeformation gd;
  std::string error;
  ASSERT_TRUE(gd.Precompute(V, F, markers, {}, ref, {}, nullptr, &error)) << error;
  std::vector<Eigen::MatrixX3d> frames;
  for (int f = 0; f < 5; ++f) {
    Eigen::MatrixX3d T(ref.rows(), 3);
    for (Eigen::Index k = 0; k < ref.rows(); ++k)
      T.row(k) = testing::BendAboutElbow(ref.row(k).transpose(), 0.3, 0.3 * f).transpose() +
                 Eigen::RowVector3d(0.1 * f, 0, 0.05 * f);
    Eigen::MatrixX3d out;
    ASSERT_TRUE(gd.Solve(T, &out, nullptr, &error)) << error;
    frames.push_back(out);
  }
  const fs::path dir = fs::temp_directory_path() / ("mvcap_blender_" + std::to_string(::getpid()));
  fs::create_directories(dir / "expected");
  for (size_t f = 0; f < frames.size(); ++f) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu.xyz", f);
    std::ofstream out(dir / "expected" / name);
    out.precision(9);
    for (Eigen::Index i = 0; i < frames[f].rows(); ++i)
      out << frames[f](i, 0) << " " << frames[f](i, 1) << " " << frames[f](i, 2) << "\n";
  }
  ASSERT_TRUE(WriteGlbMorphAnimation((dir / "a.glb").string(), V, F, frames,
                                     {0.0, 1.0, 2.0, 3.0, 4.0}, {0, 1, 2, 3, 4}, 1.0, &error))
      << error;
  ASSERT_TRUE(WritePc2((dir / "a.pc2").string(), frames, 0, 1, &error)) << error;
  ASSERT_TRUE(WriteMesh((dir / "rest.ply").string(), {V, F}, &error)) << error;
  const std::string script = std::string(MVCAP_SOURCE_DIR) + "/tests/deform/blender_check.py";
  const std::string cmd = "blender -b --factory-startup --python-exit-code 1 --python " + script +
                          " -- " + (dir / "a.glb").string() + " " + (dir / "a.pc2").string() + " " +
                          (dir / "rest.ply").string() + " " + (dir / "expected").string() + " " +
                          (dir / "result.txt").string() + " > " + (dir / "blender.log").string() +
                          " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "blender failed, see " << (dir / "blender.log");
  std::ifstream in(dir / "result.txt");
  std::string kind;
  double err;
  int count;
  int checked = 0;
  // Both files store float32 positions under 1 m (and the glb adds base + displacement).
  constexpr double kFloatTolerance = 1e-5;
  while (in >> kind >> err >> count) {
    EXPECT_LT(err, kFloatTolerance) << kind;
    EXPECT_EQ(count, 5) << kind;
    std::printf("[ info ] blender %s: max vertex error %.3g m over %d frames\n", kind.c_str(), err,
                count);
    ++checked;
  }
  EXPECT_EQ(checked, 2);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcap
