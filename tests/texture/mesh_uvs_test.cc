// A mesh file's own UVs: PLY texture coordinates under their three usual names (ASCII and
// binary), glTF TEXCOORD_0 as WriteTexturedGlb writes it, and OBJ vt through the one OBJ reader.

#include "texture/mesh_uvs.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>

#include "texture/atlas.h"
#include "texture/textured_mesh_io.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

/// Two triangles sharing an edge (a unit square in z = 0), normalised UVs per vertex.
constexpr double kXyz[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
constexpr double kUv[4][2] = {{0.0, 0.0}, {0.5, 0.0}, {0.5, 0.25}, {0.0, 0.25}};

void WritePly(const fs::path& path, const std::string& u, const std::string& v, bool binary) {
  std::ofstream o(path, std::ios::binary);
  o << "ply\nformat " << (binary ? "binary_little_endian" : "ascii") << " 1.0\nelement vertex 4\n"
    << "property float x\nproperty float y\nproperty float z\nproperty float " << u
    << "\nproperty float " << v
    << "\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 4; ++i) {
    const float row[5] = {float(kXyz[i][0]), float(kXyz[i][1]), float(kXyz[i][2]), float(kUv[i][0]),
                          float(kUv[i][1])};
    if (binary)
      o.write(reinterpret_cast<const char*>(row), sizeof(row));
    else
      o << row[0] << " " << row[1] << " " << row[2] << " " << row[3] << " " << row[4] << "\n";
  }
  const int faces[2][3] = {{0, 1, 2}, {0, 2, 3}};
  for (const auto& f : faces) {
    if (binary) {
      const unsigned char n = 3;
      o.write(reinterpret_cast<const char*>(&n), 1);
      o.write(reinterpret_cast<const char*>(f), sizeof(f));
    } else {
      o << "3 " << f[0] << " " << f[1] << " " << f[2] << "\n";
    }
  }
}

TEST(ReadMeshWithUvs, ReadsPlyTextureCoordinatesUnderEachName) {
  constexpr int kWidth = 256, kHeight = 128;
  for (const auto& [u, v] :
       {std::pair<std::string, std::string>{"s", "t"}, {"u", "v"}, {"texture_u", "texture_v"}})
    for (bool binary : {false, true}) {
      const fs::path path =
          fs::temp_directory_path() / ("mvcap_uvs_" + u + (binary ? "_bin" : "_ascii") + ".ply");
      WritePly(path, u, v, binary);
      TriMesh mesh;
      Atlas atlas;
      bool has_uvs = false;
      std::string error;
      ASSERT_TRUE(ReadMeshWithUvs(path.string(), kWidth, kHeight, &mesh, &atlas, &has_uvs, &error))
          << error;
      ASSERT_TRUE(has_uvs) << u << "," << v;
      ASSERT_EQ(mesh.V.rows(), 4);
      ASSERT_EQ(atlas.uv.rows(), 4);
      EXPECT_EQ(atlas.F_uv, mesh.F);
      EXPECT_EQ(atlas.num_charts, 1);
      // (u, v) = (0.5, 0.25) -> texel (0.5 * 256 - 0.5, (1 - 0.25) * 128 - 0.5), as OBJ's vt.
      EXPECT_NEAR(atlas.uv(2, 0), 127.5, 1e-4) << u;
      EXPECT_NEAR(atlas.uv(2, 1), 95.5, 1e-4) << u;
      fs::remove(path);
    }
}

TEST(ReadMeshWithUvs, PlyWithoutTextureCoordinatesHasNone) {
  const fs::path path = fs::temp_directory_path() / "mvcap_uvs_none.ply";
  std::ofstream(path)
      << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      << "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      << "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  TriMesh mesh;
  Atlas atlas;
  bool has_uvs = true;
  std::string error;
  ASSERT_TRUE(ReadMeshWithUvs(path.string(), 64, 64, &mesh, &atlas, &has_uvs, &error)) << error;
  EXPECT_FALSE(has_uvs);
  EXPECT_EQ(mesh.F.rows(), 1);
  fs::remove(path);
}

TEST(ReadMeshWithUvs, ReadsGltfTexcoordsBackAsWritten) {
  // A square of two charts (the second triangle has its own UVs): the glb splits vertex 0 and
  // 2 into two each; reading welds them back into one mesh of 4 vertices.
  TriMesh square;
  square.V.resize(4, 3);
  for (int i = 0; i < 4; ++i) square.V.row(i) << kXyz[i][0], kXyz[i][1], kXyz[i][2];
  square.F.resize(2, 3);
  square.F << 0, 1, 2, 0, 2, 3;
  Atlas atlas;
  atlas.width = 64, atlas.height = 32;
  atlas.uv.resize(6, 2);
  atlas.uv << 2, 2, 20, 2, 20, 12, 40, 2, 58, 12, 40, 12;
  atlas.F_uv.resize(2, 3);
  atlas.F_uv << 0, 1, 2, 3, 4, 5;
  atlas.face_chart.resize(2);
  atlas.face_chart << 0, 1;
  atlas.num_charts = 2;
  const fs::path path = fs::temp_directory_path() / "mvcap_uvs.glb";
  std::string error;
  ASSERT_TRUE(WriteTexturedGlb(path.string(), square.V, square.F, atlas,
                               cv::Mat(32, 64, CV_8UC3, cv::Scalar(9, 9, 9)), {}, {}, &error))
      << error;
  TriMesh mesh;
  Atlas read;
  bool has_uvs = false;
  ASSERT_TRUE(ReadMeshWithUvs(path.string(), 64, 32, &mesh, &read, &has_uvs, &error)) << error;
  EXPECT_TRUE(has_uvs);
  ASSERT_EQ(mesh.V.rows(), 4) << "split vertices are welded";
  ASSERT_EQ(mesh.F.rows(), 2);
  EXPECT_EQ(read.num_charts, 2);
  // Each face corner: the same position and the same texel (float precision of the file).
  for (int f = 0; f < 2; ++f)
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT((mesh.V.row(mesh.F(f, k)) - square.V.row(square.F(f, k))).norm(), 1e-6);
      EXPECT_LT((read.uv.row(read.F_uv(f, k)) - atlas.uv.row(atlas.F_uv(f, k))).norm(), 1e-4);
    }
  fs::remove(path);
}

TEST(ReadMeshWithUvs, ObjVtAndAGltfWithoutTexcoordsFail) {
  const fs::path obj = fs::temp_directory_path() / "mvcap_uvs.obj";
  std::ofstream(obj) << "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 -2\nf 1/1 2/2 3/-1\n";
  TriMesh mesh;
  Atlas atlas;
  bool has_uvs = false;
  std::string error;
  ASSERT_TRUE(ReadMeshWithUvs(obj.string(), 10, 10, &mesh, &atlas, &has_uvs, &error)) << error;
  EXPECT_TRUE(has_uvs);
  EXPECT_EQ(atlas.F_uv(0, 2), 2) << "relative vt index";
  EXPECT_DOUBLE_EQ(atlas.uv(2, 1), 29.5);  // (1 - (-2)) * 10 - 0.5
  std::ofstream(obj) << "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3/2\n";
  EXPECT_FALSE(ReadMeshWithUvs(obj.string(), 10, 10, &mesh, &atlas, &has_uvs, &error));
  EXPECT_NE(
      error.find(obj.string() + ":5: face 0 refers to texture coordinate 2 but the file has 1"),
      std::string::npos)
      << error;
  fs::remove(obj);
  const fs::path glb = fs::temp_directory_path() / "mvcap_uvs_broken.glb";
  std::ofstream(glb) << "not a glb";
  EXPECT_FALSE(ReadMeshWithUvs(glb.string(), 10, 10, &mesh, &atlas, &has_uvs, &error));
  EXPECT_NE(error.find(glb.string() + ": not a readable glTF"), std::string::npos) << error;
  fs::remove(glb);
}

}  // namespace
}  // namespace mvcap
