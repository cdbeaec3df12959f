#include "deform/skinned_mesh.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

namespace mvcap {
namespace {

namespace fs = std::filesystem;

// A tetrahedron (outward faces) on a two-joint chain "root" -> "tip".
SkinnedMesh Tetrahedron() {
  SkinnedMesh s;
  s.mesh.V.resize(4, 3);
  // Coordinates with 16 significant digits, to see what the PLY keeps.
  s.mesh.V << 0.1234567890123457, -0.2718281828459045, 0.0, 1.0000000000000002, 0.0,
      0.0314159265358979, 0.0, 1.4142135623730951, 0.0, 0.0, 0.0, 1.7320508075688772;
  s.mesh.F.resize(4, 3);
  s.mesh.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  s.skeleton.names = {"root", "tip"};
  s.skeleton.parents = {-1, 0};
  s.skeleton.rest_offsets = {Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0.0, 0.0, 1.0 / 3.0)};
  s.labels = {0, 0, 1, 1};
  s.weight_joints.setConstant(4, kMaxSkinInfluences, -1);
  s.weights.setZero(4, kMaxSkinInfluences);
  s.weight_joints(0, 0) = 0;
  s.weights(0, 0) = 1.0;
  s.weight_joints.row(1).head<2>() << 0, 1;
  s.weights.row(1).head<2>() << 0.7, 0.3;
  s.weight_joints.row(2).head<2>() << 1, 0;
  s.weights.row(2).head<2>() << 0.5, 0.5;
  s.weight_joints(3, 0) = 1;
  s.weights(3, 0) = 1.0;
  return s;
}

Pose Bent() {
  Pose p = Pose::Rest(2);
  p.root_translation = Eigen::Vector3d(0.5, -0.25, 0.125);
  p.local_rotations[0] = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  p.local_rotations[1] = Eigen::Quaterniond(Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitX()));
  return p;
}

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() /
            ("mvcap_skinned_mesh_test_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

TEST(SkinnedMesh, RestPoseReturnsRestVerticesExactly) {
  const SkinnedMesh s = Tetrahedron();
  s.Check();
  const Eigen::MatrixX3d V = SkinVertices(s, Pose::Rest(2));
  EXPECT_TRUE((V.array() == s.mesh.V.array()).all());
}

TEST(SkinnedMesh, BlendsTheJointTransforms) {
  const SkinnedMesh s = Tetrahedron();
  const Pose pose = Bent();
  const std::vector<Eigen::Isometry3d> T = SkinningTransforms(s.skeleton, pose);
  const Eigen::MatrixX3d V = SkinVertices(s, pose);
  constexpr double kTolerance = 1e-14;  // a few ulps of metre-sized coordinates
  auto x = [&](int i) { return Eigen::Vector3d(s.mesh.V.row(i).transpose()); };
  EXPECT_LT((V.row(0).transpose() - T[0] * x(0)).norm(), kTolerance);  // rigid with root
  EXPECT_LT((V.row(3).transpose() - T[1] * x(3)).norm(), kTolerance);  // rigid with tip
  EXPECT_LT((V.row(1).transpose() - (0.7 * (T[0] * x(1)) + 0.3 * (T[1] * x(1)))).norm(),
            kTolerance);
  EXPECT_LT((V.row(2).transpose() - 0.5 * (T[0] * x(2) + T[1] * x(2))).norm(), kTolerance);
  // The bend actually moved the tip-weighted vertices differently from the root ones.
  EXPECT_GT((T[1] * x(3) - T[0] * x(3)).norm(), 0.1);
}

TEST(SkinnedMesh, ContractViolationsThrow) {
  SkinnedMesh s = Tetrahedron();
  EXPECT_THROW(SkinVertices(s, Pose::Rest(3)), std::invalid_argument);
  s.weights(1, 0) = 0.6;  // sums to 0.9
  EXPECT_THROW(s.Check(), std::invalid_argument);
  s = Tetrahedron();
  s.labels[2] = 5;
  EXPECT_THROW(s.Check(), std::invalid_argument);
  s = Tetrahedron();
  s.weight_joints(0, 0) = 7;
  EXPECT_THROW(s.Check(), std::invalid_argument);
  std::string error;
  EXPECT_THROW(WriteSkinnedMesh("/tmp/x.ply", "/tmp/x.json", s, &error), std::invalid_argument);
}

TEST(SkinnedMesh, RoundTripsThroughPlyAndJson) {
  TempDir dir;
  const SkinnedMesh s = Tetrahedron();
  std::string error;
  ASSERT_TRUE(WriteSkinnedMesh(dir.File("body.ply"), dir.File("body.json"), s, &error)) << error;
  SkinnedMesh r;
  ASSERT_TRUE(ReadSkinnedMesh(dir.File("body.ply"), dir.File("body.json"), &r, &error)) << error;
  EXPECT_EQ(r.skeleton.names, s.skeleton.names);
  EXPECT_EQ(r.skeleton.parents, s.skeleton.parents);
  for (int j = 0; j < 2; ++j) EXPECT_TRUE(r.skeleton.rest_offsets[j] == s.skeleton.rest_offsets[j]);
  EXPECT_EQ(r.labels, s.labels);
  EXPECT_TRUE((r.weights.array() == s.weights.array()).all());
  EXPECT_TRUE((r.weight_joints.array() == s.weight_joints.array()).all());
  EXPECT_TRUE((r.mesh.F.array() == s.mesh.F.array()).all());
  // deform/mesh_io writes PLY vertices as 32-bit floats (OpenMesh's PLY writer): the positions
  // come back rounded to float, i.e. within half a float ulp, relative 2^-24.
  const double kFloatRelative = std::ldexp(1.0, -24);
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 3; ++k) {
      EXPECT_LE(std::abs(r.mesh.V(i, k) - s.mesh.V(i, k)),
                kFloatRelative * std::abs(s.mesh.V(i, k)))
          << "vertex " << i;
      EXPECT_EQ(r.mesh.V(i, k), static_cast<double>(static_cast<float>(s.mesh.V(i, k))));
    }
  // A second round trip of what was read is exact (float values are representable).
  ASSERT_TRUE(WriteSkinnedMesh(dir.File("again.ply"), dir.File("again.json"), r, &error)) << error;
  SkinnedMesh r2;
  ASSERT_TRUE(ReadSkinnedMesh(dir.File("again.ply"), dir.File("again.json"), &r2, &error)) << error;
  EXPECT_TRUE((r2.mesh.V.array() == r.mesh.V.array()).all());
  fs::remove(dir.File("again.ply"));
  fs::remove(dir.File("again.json"));
  // No temporaries left behind.
  int files = 0;
  for (const auto& e : fs::directory_iterator(fs::path(dir.File("")))) files += e.is_regular_file();
  EXPECT_EQ(files, 2);
}

// Writes `s`, lets `edit` change the JSON, and returns the reader's error ("" if it read).
std::string ReadAfterEdit(const TempDir& dir, const std::function<void(nlohmann::json*)>& edit) {
  const SkinnedMesh s = Tetrahedron();
  std::string error;
  EXPECT_TRUE(WriteSkinnedMesh(dir.File("m.ply"), dir.File("m.json"), s, &error)) << error;
  nlohmann::json doc;
  {
    std::ifstream in(dir.File("m.json"));
    doc = nlohmann::json::parse(in);
  }
  edit(&doc);
  {
    std::ofstream out(dir.File("m.json"));
    out << doc.dump();
  }
  SkinnedMesh r = Tetrahedron();
  r.labels[0] = 1;  // a marker: a failed read must leave the output untouched
  if (ReadSkinnedMesh(dir.File("m.ply"), dir.File("m.json"), &r, &error)) return "";
  EXPECT_EQ(r.labels[0], 1);
  return error;
}

TEST(SkinnedMesh, ReadReportsClearErrors) {
  TempDir dir;
  std::string e = ReadAfterEdit(dir, [](nlohmann::json* d) { (*d)["vertex_count"] = 5; });
  EXPECT_NE(e.find("vertex count mismatch"), std::string::npos) << e;
  EXPECT_NE(e.find("m.json"), std::string::npos) << e;
  e = ReadAfterEdit(dir, [](nlohmann::json* d) { (*d)["joints"][1]["parent"] = "spine"; });
  EXPECT_NE(e.find("missing parent joint \"spine\""), std::string::npos) << e;
  e = ReadAfterEdit(dir, [](nlohmann::json* d) { (*d)["weights"][1][0][0] = 9; });
  EXPECT_NE(e.find("missing joint 9"), std::string::npos) << e;
  e = ReadAfterEdit(dir, [](nlohmann::json* d) { (*d)["weights"][1][0][1] = 0.5; });
  EXPECT_NE(e.find("sum to 0.8"), std::string::npos) << e;
  e = ReadAfterEdit(dir, [](nlohmann::json* d) { (*d)["labels"].erase(0); });
  EXPECT_NE(e.find("vertex count mismatch"), std::string::npos) << e;
  e = ReadAfterEdit(dir, [](nlohmann::json* d) { (*d)["format"] = "other"; });
  EXPECT_NE(e.find("format"), std::string::npos) << e;
  // Within the file tolerance, weights are accepted and renormalized.
  e = ReadAfterEdit(dir, [](nlohmann::json* d) { (*d)["weights"][1][0][1] = 0.7 + 1e-8; });
  EXPECT_EQ(e, "");
  // Missing files name themselves.
  SkinnedMesh r;
  std::string error;
  EXPECT_FALSE(ReadSkinnedMesh(dir.File("m.ply"), dir.File("none.json"), &r, &error));
  EXPECT_NE(error.find("none.json"), std::string::npos) << error;
  EXPECT_FALSE(ReadSkinnedMesh(dir.File("none.ply"), dir.File("m.json"), &r, &error));
  EXPECT_NE(error.find("none.ply"), std::string::npos) << error;
}

}  // namespace
}  // namespace mvcap
