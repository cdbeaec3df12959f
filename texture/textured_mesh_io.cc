#include "texture/textured_mesh_io.h"

#include <tiny_gltf.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <algorithm>
#include <opencv2/imgcodecs.hpp>

#include "calibration/calibration_report.h"
#include "core/atomic_file.h"
#include "deform/gltf_axes.h"

namespace mvcap {
namespace {


template <typename T>
void Append(std::vector<unsigned char>* b, T v) {
  const size_t o = b->size();
  b->resize(o + sizeof(T));
  std::memcpy(b->data() + o, &v, sizeof(T));
}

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

}  // namespace

bool WriteTexturedGlb(const std::string& path, const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                      const Atlas& atlas, const cv::Mat& atlas_image,
                      const std::vector<Eigen::MatrixX3d>& frames, const std::vector<double>& times_s,
                      std::string* error) {
  atlas.Check(F.rows());
  if (frames.size() != times_s.size())
    throw std::invalid_argument("WriteTexturedGlb: one time per frame expected");
  for (const Eigen::MatrixX3d& P : frames)
    if (P.rows() != V.rows()) throw std::invalid_argument("WriteTexturedGlb: frame vertex count differs");
  const SplitVertices sv = Split(F, atlas);
  const int n = sv.mesh_vertex.size();
  tinygltf::Model model;
  tinygltf::Buffer buffer;
  std::vector<unsigned char>& b = buffer.data;
  auto add_view = [&](size_t offset, int target) {
    while (b.size() % 4) b.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = offset;
    view.byteLength = b.size() - offset;
    if (target) view.target = target;
    model.bufferViews.push_back(view);
    return static_cast<int>(model.bufferViews.size()) - 1;
  };
  auto add_accessor = [&](int view, int component, int type, size_t count, std::vector<double> lo,
                          std::vector<double> hi) {
    tinygltf::Accessor acc;
    acc.bufferView = view;
    acc.componentType = component;
    acc.type = type;
    acc.count = count;
    acc.minValues = lo;
    acc.maxValues = hi;
    model.accessors.push_back(acc);
    return static_cast<int>(model.accessors.size()) - 1;
  };
  auto add_positions = [&](const Eigen::MatrixX3d& P, const Eigen::MatrixX3d* minus) {
    const size_t offset = b.size();
    std::vector<double> lo(3, 1e300), hi(3, -1e300);
    for (int i = 0; i < n; ++i) {
      Eigen::Vector3d x = GltfFromWorld(P.row(sv.mesh_vertex[i]).transpose());
      if (minus) x -= GltfFromWorld(minus->row(sv.mesh_vertex[i]).transpose());
      for (int c = 0; c < 3; ++c) {
        const float v = static_cast<float>(x[c]);
        Append<float>(&b, v);
        lo[c] = std::min(lo[c], double(v)), hi[c] = std::max(hi[c], double(v));
      }
    }
    return add_accessor(add_view(offset, TINYGLTF_TARGET_ARRAY_BUFFER), TINYGLTF_COMPONENT_TYPE_FLOAT,
                        TINYGLTF_TYPE_VEC3, n, lo, hi);
  };
  size_t offset = b.size();
  for (int f = 0; f < sv.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) Append<uint32_t>(&b, sv.F(f, k));
  const int indices = add_accessor(add_view(offset, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                                   TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                                   sv.F.size(), {}, {});
  const int positions = add_positions(V, nullptr);
  offset = b.size();
  for (int i = 0; i < n; ++i) {
    Append<float>(&b, static_cast<float>((atlas.uv(sv.uv_index[i], 0) + 0.5) / atlas.width));
    Append<float>(&b, static_cast<float>((atlas.uv(sv.uv_index[i], 1) + 0.5) / atlas.height));
  }
  const int texcoords = add_accessor(add_view(offset, TINYGLTF_TARGET_ARRAY_BUFFER),
                                     TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, n, {}, {});
  // The atlas as an embedded PNG.
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", atlas_image, png)) {
    *error = path + ": cannot encode the atlas";
    return false;
  }
  offset = b.size();
  b.insert(b.end(), png.begin(), png.end());
  tinygltf::Image image;
  image.bufferView = add_view(offset, 0);
  image.mimeType = "image/png";
  image.name = "atlas";
  model.images.push_back(image);
  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
  sampler.wrapS = sampler.wrapT = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  model.samplers.push_back(sampler);
  tinygltf::Texture texture;
  texture.source = 0;
  texture.sampler = 0;
  model.textures.push_back(texture);
  tinygltf::Material material;
  material.name = "captured";
  material.pbrMetallicRoughness.baseColorTexture.index = 0;
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 1.0;
  material.extensions["KHR_materials_unlit"] = tinygltf::Value(tinygltf::Value::Object());
  model.materials.push_back(material);
  model.extensionsUsed.push_back("KHR_materials_unlit");

  tinygltf::Primitive prim;
  prim.attributes["POSITION"] = positions;
  prim.attributes["TEXCOORD_0"] = texcoords;
  prim.indices = indices;
  prim.material = 0;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  tinygltf::Mesh mesh;
  mesh.name = "textured";
  const int T = frames.size();
  for (int t = 0; t < T; ++t) prim.targets.push_back({{"POSITION", add_positions(frames[t], &V)}});
  mesh.primitives.push_back(prim);
  if (T > 0) mesh.weights.assign(T, 0.0);
  model.meshes.push_back(mesh);
  tinygltf::Node node;
  node.mesh = 0;
  node.name = "textured";
  model.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes.push_back(0);
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  if (T > 0) {
    offset = b.size();
    for (double t : times_s) Append<float>(&b, static_cast<float>(t));
    const double t0 = *std::min_element(times_s.begin(), times_s.end());
    const double t1 = *std::max_element(times_s.begin(), times_s.end());
    const int input = add_accessor(add_view(offset, 0), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                   TINYGLTF_TYPE_SCALAR, T, {t0}, {t1});
    offset = b.size();
    for (int k = 0; k < T; ++k)
      for (int t = 0; t < T; ++t) Append<float>(&b, k == t ? 1.0f : 0.0f);
    const int output = add_accessor(add_view(offset, 0), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                    TINYGLTF_TYPE_SCALAR, size_t(T) * T, {}, {});
    tinygltf::Animation anim;
    anim.name = "capture";
    tinygltf::AnimationSampler s;
    s.input = input, s.output = output, s.interpolation = "LINEAR";
    anim.samplers.push_back(s);
    tinygltf::AnimationChannel channel;
    channel.sampler = 0, channel.target_node = 0, channel.target_path = "weights";
    anim.channels.push_back(channel);
    model.animations.push_back(anim);
  }
  model.buffers.push_back(buffer);
  model.asset.version = "2.0";
  model.asset.generator = "mvcap texture";
  const std::string tmp = TemporaryPathFor(path);
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToFile(&model, tmp, true, true, false, true)) {
    std::filesystem::remove(tmp);
    *error = path + ": cannot write glb";
    return false;
  }
  return RenameIntoPlace(tmp, path, error);
}

bool WriteTexturedObj(const std::string& obj_path, const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                      const Atlas& atlas, const cv::Mat& atlas_image, std::string* error) {
  atlas.Check(F.rows());
  const std::filesystem::path obj(obj_path);
  const std::string stem = obj.stem().string();
  const std::filesystem::path mtl = obj.parent_path() / (stem + ".mtl");
  const std::filesystem::path png = obj.parent_path() / (stem + ".png");
  if (!WriteImageAtomic(png.string(), atlas_image, error)) return false;
  auto write_text = [&](const std::filesystem::path& p, const std::string& text) {
    const std::string tmp = TemporaryPathFor(p.string());
    {
      std::ofstream out(tmp);
      out << text;
      if (!out) {
        std::filesystem::remove(tmp);
        *error = p.string() + ": cannot write";
        return false;
      }
    }
    return RenameIntoPlace(tmp, p.string(), error);
  };
  std::string m = "newmtl captured\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nillum 0\nmap_Kd " + stem + ".png\n";
  if (!write_text(mtl, m)) return false;
  std::ostringstream o;
  o.precision(9);
  o << "mtllib " << stem << ".mtl\n";
  for (int i = 0; i < V.rows(); ++i) o << "v " << V(i, 0) << " " << V(i, 1) << " " << V(i, 2) << "\n";
  for (int i = 0; i < atlas.uv.rows(); ++i)
    o << "vt " << (atlas.uv(i, 0) + 0.5) / atlas.width << " " << 1.0 - (atlas.uv(i, 1) + 0.5) / atlas.height << "\n";
  o << "usemtl captured\n";
  for (int f = 0; f < F.rows(); ++f) {
    o << "f";
    for (int k = 0; k < 3; ++k) o << " " << F(f, k) + 1 << "/" << atlas.F_uv(f, k) + 1;
    o << "\n";
  }
  return write_text(obj, o.str());
}

}  // namespace mvcap
