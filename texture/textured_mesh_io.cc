#include "texture/textured_mesh_io.h"

#include <tiny_gltf.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "calibration/calibration_report.h"
#include "core/atomic_file.h"
#include "core/glb_buffer.h"
#include "deform/gltf_axes.h"

namespace mvcap {
namespace {

/// glTF vertices: one per distinct (mesh vertex, uv index) corner.
struct SplitVertices {
  std::vector<int> mesh_vertex, uv_index;
  Eigen::MatrixX3i F;
};

SplitVertices Split(const Eigen::MatrixX3i& F, const Atlas& atlas) {
  SplitVertices s;
  s.F.resize(F.rows(), 3);
  std::map<std::pair<int, int>, int> ids;
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const auto key = std::make_pair(F(f, k), atlas.F_uv(f, k));
      auto [it, inserted] = ids.emplace(key, static_cast<int>(s.mesh_vertex.size()));
      if (inserted) s.mesh_vertex.push_back(key.first), s.uv_index.push_back(key.second);
      s.F(f, k) = it->second;
    }
  return s;
}

/// The corners of `F` row by row (#F*3), as glTF triangle indices.
std::vector<uint32_t> TriangleIndices(const Eigen::MatrixX3i& F) {
  std::vector<uint32_t> indices;
  indices.reserve(F.size());
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) indices.push_back(static_cast<uint32_t>(F(f, k)));
  return indices;
}

/// The split vertices' positions in glTF axes (#split*3 floats); minus `base`'s when given
/// (morph target displacements).
std::vector<float> SplitPositionsInGltf(const SplitVertices& sv, const Eigen::MatrixX3d& P,
                                        const Eigen::MatrixX3d* base) {
  std::vector<float> xyz;
  xyz.reserve(3 * sv.mesh_vertex.size());
  for (int i : sv.mesh_vertex) {
    Eigen::Vector3d x = GltfFromWorld(P.row(i).transpose());
    if (base) x -= GltfFromWorld(base->row(i).transpose());
    for (int c = 0; c < 3; ++c) xyz.push_back(static_cast<float>(x[c]));
  }
  return xyz;
}

/// TEXCOORD_0 of the split vertices: texel centres over the atlas size (glTF: v down).
int AddTexcoords(const SplitVertices& sv, const Atlas& atlas, GlbBuffer* buffer) {
  const size_t offset = buffer->size();
  for (int uv : sv.uv_index) {
    buffer->Append<float>(static_cast<float>((atlas.uv(uv, 0) + 0.5) / atlas.width));
    buffer->Append<float>(static_cast<float>((atlas.uv(uv, 1) + 0.5) / atlas.height));
  }
  return buffer->AddAccessor(buffer->AddView(offset, TINYGLTF_TARGET_ARRAY_BUFFER),
                             TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, sv.uv_index.size());
}

/// The atlas as an embedded PNG, its sampler and texture, and the unlit material 0 using it.
/// False when the image cannot be encoded.
bool AddAtlasMaterial(const cv::Mat& atlas_image, GlbBuffer* buffer, tinygltf::Model* model) {
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", atlas_image, png)) return false;
  const size_t offset = buffer->size();
  buffer->AppendBytes(png.data(), png.size());
  tinygltf::Image image;
  image.bufferView = buffer->AddView(offset, 0);
  image.mimeType = "image/png";
  image.name = "atlas";
  model->images.push_back(image);
  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
  sampler.wrapS = sampler.wrapT = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  model->samplers.push_back(sampler);
  tinygltf::Texture texture;
  texture.source = 0;
  texture.sampler = 0;
  model->textures.push_back(texture);
  tinygltf::Material material;
  material.name = "captured";
  material.pbrMetallicRoughness.baseColorTexture.index = 0;
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 1.0;
  material.extensions["KHR_materials_unlit"] = tinygltf::Value(tinygltf::Value::Object());
  model->materials.push_back(material);
  model->extensionsUsed.push_back("KHR_materials_unlit");
  return true;
}

/// Mesh 0 "textured" holding `prim` (with `num_targets` morph targets, weights 0), node 0 and
/// the default scene.
void AddTexturedScene(const tinygltf::Primitive& prim, size_t num_targets, tinygltf::Model* model) {
  tinygltf::Mesh mesh;
  mesh.name = "textured";
  mesh.primitives.push_back(prim);
  if (num_targets > 0) mesh.weights.assign(num_targets, 0.0);
  model->meshes.push_back(mesh);
  tinygltf::Node node;
  node.mesh = 0;
  node.name = "textured";
  model->nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes.push_back(0);
  model->scenes.push_back(scene);
  model->defaultScene = 0;
}

}  // namespace

bool WriteTexturedGlb(const std::string& path, const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                      const Atlas& atlas, const cv::Mat& atlas_image,
                      const std::vector<Eigen::MatrixX3d>& frames,
                      const std::vector<double>& times_s, std::string* error) {
  atlas.Check(F.rows());
  if (frames.size() != times_s.size())
    throw std::invalid_argument("WriteTexturedGlb: one time per frame expected");
  for (const Eigen::MatrixX3d& P : frames)
    if (P.rows() != V.rows())
      throw std::invalid_argument("WriteTexturedGlb: frame vertex count differs");
  const SplitVertices sv = Split(F, atlas);
  tinygltf::Model model;
  GlbBuffer buffer(&model);
  const int indices = buffer.AddIndices(TriangleIndices(sv.F));
  const int positions = buffer.AddFloatVec3(SplitPositionsInGltf(sv, V, nullptr));
  const int texcoords = AddTexcoords(sv, atlas, &buffer);
  if (!AddAtlasMaterial(atlas_image, &buffer, &model)) {
    *error = path + ": cannot encode the atlas";
    return false;
  }
  tinygltf::Primitive prim;
  prim.attributes["POSITION"] = positions;
  prim.attributes["TEXCOORD_0"] = texcoords;
  prim.indices = indices;
  prim.material = 0;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  for (const Eigen::MatrixX3d& P : frames)
    prim.targets.push_back({{"POSITION", buffer.AddFloatVec3(SplitPositionsInGltf(sv, P, &V))}});
  AddTexturedScene(prim, frames.size(), &model);
  if (!frames.empty()) AddMorphWeightsAnimation(times_s, 0, "capture", &buffer, &model);
  buffer.Finish();
  model.asset.version = "2.0";
  model.asset.generator = "mvcap texture";
  return WriteGlbAtomic(&model, path, error);
}

bool WriteTexturedObj(const std::string& obj_path, const Eigen::MatrixX3d& V,
                      const Eigen::MatrixX3i& F, const Atlas& atlas, const cv::Mat& atlas_image,
                      std::string* error) {
  atlas.Check(F.rows());
  const std::filesystem::path obj(obj_path);
  const std::string stem = obj.stem().string();
  const std::filesystem::path mtl = obj.parent_path() / (stem + ".mtl");
  const std::filesystem::path png = obj.parent_path() / (stem + ".png");
  if (!WriteImageAtomic(png.string(), atlas_image, error)) return false;
  auto write_text = [&](const std::filesystem::path& p, const std::string& text) {
    return WriteFileAtomic(p.string(), text, error);
  };
  std::string m =
      "newmtl captured\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nillum 0\nmap_Kd " + stem + ".png\n";
  if (!write_text(mtl, m)) return false;
  std::ostringstream o;
  o.precision(9);
  o << "mtllib " << stem << ".mtl\n";
  for (int i = 0; i < V.rows(); ++i)
    o << "v " << V(i, 0) << " " << V(i, 1) << " " << V(i, 2) << "\n";
  for (int i = 0; i < atlas.uv.rows(); ++i)
    o << "vt " << (atlas.uv(i, 0) + 0.5) / atlas.width << " "
      << 1.0 - (atlas.uv(i, 1) + 0.5) / atlas.height << "\n";
  o << "usemtl captured\n";
  for (int f = 0; f < F.rows(); ++f) {
    o << "f";
    for (int k = 0; k < 3; ++k) o << " " << F(f, k) + 1 << "/" << atlas.F_uv(f, k) + 1;
    o << "\n";
  }
  return write_text(obj, o.str());
}

}  // namespace mvcap
