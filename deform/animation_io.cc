#include "deform/animation_io.h"

#include <tiny_gltf.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "core/atomic_file.h"
#include "core/glb_buffer.h"
#include "core/gltf_file.h"
#include "deform/gltf_axes.h"

namespace mvcap {
namespace {

void CheckFrames(const std::vector<Eigen::MatrixX3d>& frames, Eigen::Index n, const char* who) {
  if (frames.empty()) throw std::invalid_argument(std::string(who) + ": no frames");
  for (const auto& f : frames)
    if (f.rows() != n) throw std::invalid_argument(std::string(who) + ": vertex counts differ");
}

template <typename T>
void Append(std::vector<unsigned char>* buf, const T& v) {
  const auto* p = reinterpret_cast<const unsigned char*>(&v);
  buf->insert(buf->end(), p, p + sizeof(T));
}

/// The rows of `P` (#V x 3, world) in glTF axes as #V*3 floats.
std::vector<float> FloatsInGltf(const Eigen::MatrixX3d& P) {
  std::vector<float> xyz;
  xyz.reserve(static_cast<size_t>(P.size()));
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const Eigen::Vector3d g = GltfFromWorld(P.row(i).transpose());
    for (int c = 0; c < 3; ++c) xyz.push_back(static_cast<float>(g[c]));
  }
  return xyz;
}

}  // namespace

double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

bool WritePc2(const std::string& path, const std::vector<Eigen::MatrixX3d>& frames,
              double start_frame, double sample_rate, std::string* error) {
  if (frames.empty()) throw std::invalid_argument("WritePc2: no frames");
  CheckFrames(frames, frames[0].rows(), "WritePc2");
  std::vector<unsigned char> buf;
  const char signature[12] = "POINTCACHE2";
  buf.insert(buf.end(), signature, signature + 12);
  Append<int32_t>(&buf, 1);
  Append<int32_t>(&buf, static_cast<int32_t>(frames[0].rows()));
  Append<float>(&buf, static_cast<float>(start_frame));
  Append<float>(&buf, static_cast<float>(sample_rate));
  Append<int32_t>(&buf, static_cast<int32_t>(frames.size()));
  for (const auto& f : frames)
    for (Eigen::Index i = 0; i < f.rows(); ++i)
      for (int c = 0; c < 3; ++c) Append<float>(&buf, static_cast<float>(f(i, c)));
  return WriteFileAtomic(
      path, std::string_view(reinterpret_cast<const char*>(buf.data()), buf.size()), error);
}

bool ReadPc2(const std::string& path, std::vector<Eigen::MatrixX3d>* frames, double* start_frame,
             double* sample_rate, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  char signature[12];
  int32_t version, points, samples;
  float start, rate;
  in.read(signature, 12);
  in.read(reinterpret_cast<char*>(&version), 4);
  in.read(reinterpret_cast<char*>(&points), 4);
  in.read(reinterpret_cast<char*>(&start), 4);
  in.read(reinterpret_cast<char*>(&rate), 4);
  in.read(reinterpret_cast<char*>(&samples), 4);
  if (!in || std::memcmp(signature, "POINTCACHE2", 12) != 0 || points < 0 || samples < 0) {
    *error = path + ": not a PC2 file";
    return false;
  }
  frames->assign(samples, Eigen::MatrixX3d(points, 3));
  std::vector<float> row(static_cast<size_t>(points) * 3);
  for (int s = 0; s < samples; ++s) {
    in.read(reinterpret_cast<char*>(row.data()), static_cast<std::streamsize>(row.size() * 4));
    if (!in) {
      *error = path + ": PC2 file ends in sample " + std::to_string(s);
      return false;
    }
    for (int i = 0; i < points; ++i)
      for (int c = 0; c < 3; ++c) (*frames)[s](i, c) = row[3 * i + c];
  }
  *start_frame = start;
  *sample_rate = rate;
  return true;
}

bool WriteGlbMorphAnimation(const std::string& path, const Eigen::MatrixX3d& V_rest,
                            const Eigen::MatrixX3i& F, const std::vector<Eigen::MatrixX3d>& frames,
                            const std::vector<double>& times_s, const std::vector<int>& names,
                            double fps, std::string* error) {
  CheckFrames(frames, V_rest.rows(), "WriteGlbMorphAnimation");
  if (!(fps > 0)) throw std::invalid_argument("WriteGlbMorphAnimation: fps must be > 0");
  if (times_s.size() != frames.size() || names.size() != frames.size())
    throw std::invalid_argument("WriteGlbMorphAnimation: times and names need one per frame");
  if (F.size() == 0 || F.minCoeff() < 0 || F.maxCoeff() >= V_rest.rows())
    throw std::invalid_argument("WriteGlbMorphAnimation: bad faces");
  const int T = static_cast<int>(frames.size());
  tinygltf::Model model;
  GlbBuffer buffer(&model);
  std::vector<uint32_t> indices;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) indices.push_back(static_cast<uint32_t>(F(f, c)));
  tinygltf::Primitive prim;
  prim.indices = buffer.AddIndices(indices);
  prim.attributes["POSITION"] = buffer.AddFloatVec3(FloatsInGltf(V_rest));
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  std::vector<tinygltf::Value> target_names;
  for (int t = 0; t < T; ++t) {
    prim.targets.push_back({{"POSITION", buffer.AddFloatVec3(FloatsInGltf(frames[t] - V_rest))}});
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%06d", names[t]);
    target_names.emplace_back(std::string(name));
  }
  tinygltf::Mesh mesh;
  mesh.name = "scan";
  mesh.primitives.push_back(prim);
  mesh.weights.assign(T, 0.0);
  tinygltf::Value::Object extras;
  extras["targetNames"] = tinygltf::Value(target_names);
  mesh.extras = tinygltf::Value(extras);
  model.meshes.push_back(mesh);
  tinygltf::Node node;
  node.mesh = 0;
  node.name = "scan";
  model.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes.push_back(0);
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  AddMorphWeightsAnimation(times_s, 0, "deformation", &buffer, &model);
  buffer.Finish();
  model.asset.version = "2.0";
  model.asset.generator = "mvcap";
  tinygltf::Value::Object timeline;
  timeline["fps"] = tinygltf::Value(fps);
  timeline["first_frame"] = tinygltf::Value(names.front());
  timeline["frames"] = tinygltf::Value(T);
  tinygltf::Value::Object asset_extras;
  asset_extras["mvcap_timeline"] = tinygltf::Value(timeline);
  model.asset.extras = tinygltf::Value(asset_extras);
  return WriteGlbAtomic(&model, path, error);
}

bool ReadGlbMorphFrames(const std::string& path, Eigen::MatrixX3d* V_rest, Eigen::MatrixX3i* F,
                        std::vector<Eigen::MatrixX3d>* frames, std::string* error) {
  tinygltf::Model model;
  if (!LoadGltfFile(path, &model, error)) return false;
  if (model.meshes.size() != 1 || model.meshes[0].primitives.size() != 1) {
    *error = path + ": expected one mesh with one primitive";
    return false;
  }
  const tinygltf::Primitive& prim = model.meshes[0].primitives[0];
  std::string why;
  const auto read_vec3 = [&](int accessor, Eigen::MatrixX3d* P) {
    std::vector<double> xyz;
    int count = 0;
    if (!ReadGltfAccessor(model, accessor, TINYGLTF_TYPE_VEC3, &xyz, &count, &why)) return false;
    P->resize(count, 3);
    for (int i = 0; i < count; ++i)
      P->row(i) =
          WorldFromGltf(Eigen::Vector3d(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2])).transpose();
    return true;
  };
  const auto position = prim.attributes.find("POSITION");
  std::vector<double> idx;
  int ni = 0;
  if (position == prim.attributes.end() || !read_vec3(position->second, V_rest) ||
      !ReadGltfAccessor(model, prim.indices, TINYGLTF_TYPE_SCALAR, &idx, &ni, &why)) {
    *error = path + ": cannot read the mesh: " + (why.empty() ? "no POSITION" : why);
    return false;
  }
  F->resize(ni / 3, 3);
  for (int i = 0; i < ni / 3 * 3; ++i) (*F)(i / 3, i % 3) = static_cast<int>(idx[i]);
  frames->clear();
  for (const auto& target : prim.targets) {
    Eigen::MatrixX3d D;
    const auto it = target.find("POSITION");
    if (it == target.end() || !read_vec3(it->second, &D) || D.rows() != V_rest->rows()) {
      *error = path + ": cannot read morph target " + std::to_string(frames->size()) + ": " +
               (why.empty() ? "no POSITION or a vertex count other than the mesh's" : why);
      return false;
    }
    frames->push_back(*V_rest + D);
  }
  return true;
}

bool WriteAnimationReport(const std::string& path, const AnimationReport& r, std::string* error) {
  nlohmann::json j;
  j["frames"] = r.frames;
  j["precompute_s"] = r.precompute_s;
  j["per_frame_ms"] = r.per_frame_ms;
  j["volume_change_max"] = r.volume_change_max;
  j["volume_change_max_before_correction"] = r.volume_change_max_before_correction;
  j["flipped_triangles"] = r.flipped_triangles;
  j["flipped_triangles_before_repair"] = r.repaired_triangles;
  j["rereferenced_frames"] = r.rereferenced_frames;
  j["markers"] = r.num_markers;
  j["preserve_volume"] = r.preserve_volume;
  j["timeline"] = {{"fps", r.fps},
                   {"first_frame", r.source_frames.empty() ? 0 : r.source_frames.front()},
                   {"frames", r.frames}};
  j["scan"] = r.scan;
  j["motion"] = r.motion;
  j["per_frame"] = {{"source_frame", r.source_frames},
                    {"edge_distortion", r.edge_distortion},
                    {"volume_change", r.volume_change},
                    {"flipped_triangles", r.flipped_per_frame}};
  return WriteFileAtomic(path, j.dump(1) + "\n", error);
}

}  // namespace mvcap
