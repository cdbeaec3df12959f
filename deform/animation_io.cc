#include "deform/animation_io.h"
#include "core/atomic_file.h"
#include "deform/gltf_axes.h"

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <tiny_gltf.h>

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
  const std::string tmp = TemporaryPathFor(path);
  std::ofstream out(tmp, std::ios::binary);
  out.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
  out.close();
  if (!out) {
    std::filesystem::remove(tmp);
    *error = path + ": cannot write PC2 file";
    return false;
  }
  return RenameIntoPlace(tmp, path, error);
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
  const int n = static_cast<int>(V_rest.rows());
  const int T = static_cast<int>(frames.size());
  tinygltf::Model model;
  tinygltf::Buffer buffer;
  std::vector<unsigned char>& b = buffer.data;
  auto add_view = [&](size_t offset, size_t length, int target) {
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = offset;
    view.byteLength = length;
    if (target) view.target = target;
    model.bufferViews.push_back(view);
    return static_cast<int>(model.bufferViews.size()) - 1;
  };
  auto add_vec3 = [&](const Eigen::MatrixX3d& P) {
    const size_t offset = b.size();
    std::vector<double> lo(3, 1e300), hi(3, -1e300);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d g = GltfFromWorld(P.row(i).transpose());
      const float v[3] = {static_cast<float>(g.x()), static_cast<float>(g.y()),
                          static_cast<float>(g.z())};
      for (int c = 0; c < 3; ++c) {
        Append<float>(&b, v[c]);
        lo[c] = std::min(lo[c], double(v[c]));
        hi[c] = std::max(hi[c], double(v[c]));
      }
    }
    tinygltf::Accessor acc;
    acc.bufferView = add_view(offset, b.size() - offset, TINYGLTF_TARGET_ARRAY_BUFFER);
    acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    acc.count = n;
    acc.type = TINYGLTF_TYPE_VEC3;
    acc.minValues = lo;
    acc.maxValues = hi;
    model.accessors.push_back(acc);
    return static_cast<int>(model.accessors.size()) - 1;
  };
  // Indices.
  size_t offset = b.size();
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) Append<uint32_t>(&b, static_cast<uint32_t>(F(f, c)));
  tinygltf::Accessor indices;
  indices.bufferView = add_view(offset, b.size() - offset, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  indices.count = static_cast<size_t>(F.size());
  indices.type = TINYGLTF_TYPE_SCALAR;
  model.accessors.push_back(indices);
  const int indices_acc = static_cast<int>(model.accessors.size()) - 1;
  const int position_acc = add_vec3(V_rest);
  tinygltf::Primitive prim;
  prim.attributes["POSITION"] = position_acc;
  prim.indices = indices_acc;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  std::vector<tinygltf::Value> target_names;
  for (int t = 0; t < T; ++t) {
    const Eigen::MatrixX3d D = frames[t] - V_rest;
    prim.targets.push_back({{"POSITION", add_vec3(D)}});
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
  // Animation: weights one-hot at each frame's time.
  offset = b.size();
  float tmin = 1e30f, tmax = -1e30f;
  for (double t : times_s) {
    Append<float>(&b, static_cast<float>(t));
    tmin = std::min(tmin, float(t));
    tmax = std::max(tmax, float(t));
  }
  tinygltf::Accessor input;
  input.bufferView = add_view(offset, b.size() - offset, 0);
  input.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  input.count = T;
  input.type = TINYGLTF_TYPE_SCALAR;
  input.minValues = {tmin};
  input.maxValues = {tmax};
  model.accessors.push_back(input);
  const int input_acc = static_cast<int>(model.accessors.size()) - 1;
  offset = b.size();
  for (int k = 0; k < T; ++k)
    for (int t = 0; t < T; ++t) Append<float>(&b, k == t ? 1.0f : 0.0f);
  tinygltf::Accessor output;
  output.bufferView = add_view(offset, b.size() - offset, 0);
  output.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  output.count = static_cast<size_t>(T) * T;
  output.type = TINYGLTF_TYPE_SCALAR;
  model.accessors.push_back(output);
  const int output_acc = static_cast<int>(model.accessors.size()) - 1;
  tinygltf::Animation anim;
  anim.name = "deformation";
  tinygltf::AnimationSampler sampler;
  sampler.input = input_acc;
  sampler.output = output_acc;
  sampler.interpolation = "LINEAR";
  anim.samplers.push_back(sampler);
  tinygltf::AnimationChannel channel;
  channel.sampler = 0;
  channel.target_node = 0;
  channel.target_path = "weights";
  anim.channels.push_back(channel);
  model.animations.push_back(anim);
  model.buffers.push_back(buffer);
  model.asset.version = "2.0";
  model.asset.generator = "mvcap";
  tinygltf::Value::Object timeline;
  timeline["fps"] = tinygltf::Value(fps);
  timeline["first_frame"] = tinygltf::Value(names.front());
  timeline["frames"] = tinygltf::Value(T);
  tinygltf::Value::Object asset_extras;
  asset_extras["mvcap_timeline"] = tinygltf::Value(timeline);
  model.asset.extras = tinygltf::Value(asset_extras);

  const std::string tmp = TemporaryPathFor(path);
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToFile(&model, tmp, true, true, false, true)) {
    std::filesystem::remove(tmp);
    *error = path + ": cannot write glb";
    return false;
  }
  return RenameIntoPlace(tmp, path, error);
}

bool ReadGlbMorphFrames(const std::string& path, Eigen::MatrixX3d* V_rest, Eigen::MatrixX3i* F,
                        std::vector<Eigen::MatrixX3d>* frames, std::string* error) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  if (!loader.LoadBinaryFromFile(&model, &err, &warn, path)) {
    *error = path + ": cannot read glb: " + err;
    return false;
  }
  if (model.meshes.size() != 1 || model.meshes[0].primitives.size() != 1) {
    *error = path + ": expected one mesh with one primitive";
    return false;
  }
  const tinygltf::Primitive& prim = model.meshes[0].primitives[0];
  auto read_vec3 = [&](int acc_index) {
    const tinygltf::Accessor& acc = model.accessors[acc_index];
    const tinygltf::BufferView& view = model.bufferViews[acc.bufferView];
    const float* p = reinterpret_cast<const float*>(model.buffers[view.buffer].data.data() +
                                                    view.byteOffset + acc.byteOffset);
    Eigen::MatrixX3d P(static_cast<Eigen::Index>(acc.count), 3);
    for (size_t i = 0; i < acc.count; ++i)
      P.row(i) = WorldFromGltf(Eigen::Vector3d(p[3 * i], p[3 * i + 1], p[3 * i + 2])).transpose();
    return P;
  };
  *V_rest = read_vec3(prim.attributes.at("POSITION"));
  const tinygltf::Accessor& ia = model.accessors[prim.indices];
  const tinygltf::BufferView& iv = model.bufferViews[ia.bufferView];
  const uint32_t* idx = reinterpret_cast<const uint32_t*>(model.buffers[iv.buffer].data.data() +
                                                          iv.byteOffset + ia.byteOffset);
  F->resize(static_cast<Eigen::Index>(ia.count / 3), 3);
  for (size_t i = 0; i < ia.count; ++i) (*F)(i / 3, i % 3) = static_cast<int>(idx[i]);
  frames->clear();
  for (const auto& target : prim.targets) {
    Eigen::MatrixX3d D = read_vec3(target.at("POSITION"));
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
  const std::string tmp = TemporaryPathFor(path);
  {
    std::ofstream out(tmp);
    out << j.dump(1) << "\n";
    if (!out) {
      std::filesystem::remove(tmp);
      *error = path + ": cannot write report";
      return false;
    }
  }
  return RenameIntoPlace(tmp, path, error);
}

}  // namespace mvcap
