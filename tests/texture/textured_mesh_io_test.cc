// The textured .glb and OBJ writers: the glb reads back with tinygltf with its unlit material,
// embedded texture, texture coordinates and positions in glTF's axes; the OBJ's vt match.

#include "texture/textured_mesh_io.h"

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "deform/gltf_axes.h"
#include "texture/atlas.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

/// A tetrahedron with its own atlas (built, so vertices split across charts).
struct Tet {
  TriMesh mesh;
  Atlas atlas;
  cv::Mat image;
};

Tet MakeTet() {
  Tet t;
  t.mesh.V.resize(4, 3);
  t.mesh.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  t.mesh.F.resize(4, 3);
  t.mesh.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  AtlasOptions o;
  o.size_texels = 64;
  o.min_chart_faces = 1;
  t.atlas = BuildAtlas(t.mesh, {}, o);
  t.image = cv::Mat(64, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  return t;
}

TEST(WriteTexturedGlb, ReadsBackWithUnlitTextureAndGltfAxes) {
  const Tet t = MakeTet();
  const fs::path path = fs::temp_directory_path() / "mvcap_textured_test.glb";
  std::vector<Eigen::MatrixX3d> frames = {t.mesh.V, t.mesh.V.array() + 0.5};
  std::string error;
  ASSERT_TRUE(WriteTexturedGlb(path.string(), t.mesh.V, t.mesh.F, t.atlas, t.image, frames,
                               {0.0, 0.04}, &error))
      << error;
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromFile(&model, &err, &warn, path.string())) << err;
  ASSERT_EQ(model.materials.size(), 1u);
  EXPECT_TRUE(model.materials[0].extensions.count("KHR_materials_unlit"));
  EXPECT_EQ(model.materials[0].pbrMetallicRoughness.baseColorTexture.index, 0);
  ASSERT_EQ(model.images.size(), 1u);
  EXPECT_EQ(model.images[0].width, 64);
  EXPECT_EQ(model.images[0].image[0], 30);  // RGBA after decoding: R of BGR (10, 20, 30)
  const tinygltf::Primitive& prim = model.meshes[0].primitives[0];
  ASSERT_TRUE(prim.attributes.count("TEXCOORD_0"));
  EXPECT_EQ(prim.targets.size(), 2u);
  EXPECT_EQ(model.animations.size(), 1u);
  // Positions: every written vertex is GltfFromWorld of a mesh vertex.
  const tinygltf::Accessor& acc = model.accessors[prim.attributes.at("POSITION")];
  const tinygltf::BufferView& view = model.bufferViews[acc.bufferView];
  const float* p = reinterpret_cast<const float*>(model.buffers[0].data.data() + view.byteOffset +
                                                  acc.byteOffset);
  for (size_t i = 0; i < acc.count; ++i) {
    const Eigen::Vector3d world =
        WorldFromGltf(Eigen::Vector3d(p[3 * i], p[3 * i + 1], p[3 * i + 2]));
    double best = 1e9;
    for (int v = 0; v < 4; ++v) best = std::min(best, (world - t.mesh.V.row(v).transpose()).norm());
    EXPECT_LT(best, 1e-6);
  }
  fs::remove(path);
}

TEST(WriteTexturedObj, WritesMaterialImageAndTextureCoordinates) {
  const Tet t = MakeTet();
  const fs::path dir = fs::temp_directory_path() / "mvcap_textured_obj_test";
  fs::create_directories(dir);
  std::string error;
  ASSERT_TRUE(
      WriteTexturedObj((dir / "m.obj").string(), t.mesh.V, t.mesh.F, t.atlas, t.image, &error))
      << error;
  EXPECT_TRUE(fs::exists(dir / "m.mtl"));
  EXPECT_EQ(cv::imread((dir / "m.png").string()).cols, 64);
  // Round trip through the OBJ reader gives the same texel coordinates.
  TriMesh mesh;
  Atlas atlas;
  ASSERT_TRUE(ReadObjWithUvs((dir / "m.obj").string(), 64, 64, &mesh, &atlas, &error)) << error;
  ASSERT_EQ(atlas.uv.rows(), t.atlas.uv.rows());
  EXPECT_LT((atlas.uv - t.atlas.uv).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_EQ(mesh.F, t.mesh.F);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcap
