#include "core/glb_buffer.h"

#include <algorithm>
#include <cstring>
#include <filesystem>

#include "core/atomic_file.h"

namespace mvcap {

void GlbBuffer::AppendBytes(const void* data, size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  bytes_.insert(bytes_.end(), p, p + n);
}

int GlbBuffer::AddView(size_t offset, int target) {
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = offset;
  view.byteLength = bytes_.size() - offset;
  if (target) view.target = target;
  model_->bufferViews.push_back(view);
  while (bytes_.size() % 4) bytes_.push_back(0);
  return static_cast<int>(model_->bufferViews.size()) - 1;
}

int GlbBuffer::AddAccessor(int view, int component_type, int type, size_t count,
                           std::vector<double> min_values, std::vector<double> max_values) {
  tinygltf::Accessor accessor;
  accessor.bufferView = view;
  accessor.componentType = component_type;
  accessor.type = type;
  accessor.count = count;
  accessor.minValues = std::move(min_values);
  accessor.maxValues = std::move(max_values);
  model_->accessors.push_back(accessor);
  return static_cast<int>(model_->accessors.size()) - 1;
}

int GlbBuffer::AddFloatVec3(const std::vector<float>& xyz) {
  const size_t offset = size();
  std::vector<double> lo(3, 1e300), hi(3, -1e300);
  for (size_t i = 0; i < xyz.size(); ++i) {
    Append<float>(xyz[i]);
    lo[i % 3] = std::min(lo[i % 3], static_cast<double>(xyz[i]));
    hi[i % 3] = std::max(hi[i % 3], static_cast<double>(xyz[i]));
  }
  return AddAccessor(AddView(offset, TINYGLTF_TARGET_ARRAY_BUFFER), TINYGLTF_COMPONENT_TYPE_FLOAT,
                     TINYGLTF_TYPE_VEC3, xyz.size() / 3, lo, hi);
}

int GlbBuffer::AddIndices(const std::vector<uint32_t>& indices) {
  const size_t offset = size();
  for (uint32_t i : indices) Append<uint32_t>(i);
  return AddAccessor(AddView(offset, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                     TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size());
}

int GlbBuffer::AddFloatScalars(const std::vector<float>& values, bool with_range) {
  const size_t offset = size();
  for (float v : values) Append<float>(v);
  std::vector<double> lo, hi;
  if (with_range && !values.empty()) {
    lo = {*std::min_element(values.begin(), values.end())};
    hi = {*std::max_element(values.begin(), values.end())};
  }
  return AddAccessor(AddView(offset, 0), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR,
                     values.size(), lo, hi);
}

void GlbBuffer::Finish() {
  tinygltf::Buffer buffer;
  buffer.data = std::move(bytes_);
  model_->buffers.push_back(std::move(buffer));
  bytes_.clear();
}

void AddMorphWeightsAnimation(const std::vector<double>& times_s, int node, const std::string& name,
                              GlbBuffer* buffer, tinygltf::Model* model) {
  const size_t T = times_s.size();
  const std::vector<float> times(times_s.begin(), times_s.end());
  std::vector<float> weights(T * T, 0.0f);
  for (size_t k = 0; k < T; ++k) weights[k * T + k] = 1.0f;
  tinygltf::AnimationSampler sampler;
  sampler.input = buffer->AddFloatScalars(times, true);
  sampler.output = buffer->AddFloatScalars(weights, false);
  sampler.interpolation = "LINEAR";
  tinygltf::AnimationChannel channel;
  channel.sampler = 0;
  channel.target_node = node;
  channel.target_path = "weights";
  tinygltf::Animation animation;
  animation.name = name;
  animation.samplers.push_back(sampler);
  animation.channels.push_back(channel);
  model->animations.push_back(animation);
}

namespace {

// Most elements an accessor may hold (a larger count is a corrupt file, refused before the
// values are allocated).
constexpr size_t kMaxAccessorCount = 100000000;
}  // namespace

bool ReadGltfAccessor(const tinygltf::Model& model, int index, int want_type,
                      std::vector<double>* out, int* count, std::string* why) {
  if (index < 0 || index >= static_cast<int>(model.accessors.size())) {
    *why = "accessor index out of range";
    return false;
  }
  const tinygltf::Accessor& acc = model.accessors[index];
  if (acc.type != want_type) {
    *why = "accessor " + std::to_string(index) + " has the wrong type";
    return false;
  }
  const int ncomp = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(acc.type));
  const int csize = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(acc.componentType));
  if (ncomp <= 0 || csize <= 0) {
    *why = "accessor " + std::to_string(index) + " has an unknown component type";
    return false;
  }
  if (acc.count > kMaxAccessorCount) {
    *why = "accessor " + std::to_string(index) + " count " + std::to_string(acc.count) +
           " is more than " + std::to_string(kMaxAccessorCount);
    return false;
  }
  if (acc.sparse.isSparse) {
    *why = "accessor " + std::to_string(index) + " is sparse (not supported)";
    return false;
  }
  if (acc.bufferView >= static_cast<int>(model.bufferViews.size())) {
    *why = "accessor " + std::to_string(index) + " names bufferView " +
           std::to_string(acc.bufferView) + " of " + std::to_string(model.bufferViews.size());
    return false;
  }
  if (acc.bufferView < 0) {  // all zeros
    *count = static_cast<int>(acc.count);
    out->assign(acc.count * static_cast<size_t>(ncomp), 0.0);
    return true;
  }
  const tinygltf::BufferView& view = model.bufferViews[static_cast<size_t>(acc.bufferView)];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size())) {
    *why = "bufferView " + std::to_string(acc.bufferView) + " names buffer " +
           std::to_string(view.buffer) + " of " + std::to_string(model.buffers.size());
    return false;
  }
  const tinygltf::Buffer& buffer = model.buffers[static_cast<size_t>(view.buffer)];
  const int stride = acc.ByteStride(view);
  // Every term is bounded (offsets by the buffer's size, count by kMaxAccessorCount, stride by
  // glTF's 252), so the sum cannot overflow a size_t.
  const size_t size = buffer.data.size();
  if (stride <= 0 || stride > 4096 || view.byteOffset > size || acc.byteOffset > size ||
      (acc.count > 0 && view.byteOffset + acc.byteOffset +
                                (acc.count - 1) * static_cast<size_t>(stride) +
                                static_cast<size_t>(ncomp * csize) >
                            size)) {
    *why = "accessor " + std::to_string(index) + " runs past its buffer";
    return false;
  }
  const size_t start = view.byteOffset + acc.byteOffset;
  *count = static_cast<int>(acc.count);
  out->assign(acc.count * static_cast<size_t>(ncomp), 0.0);
  for (size_t i = 0; i < acc.count; ++i) {
    const unsigned char* p = buffer.data.data() + start + i * static_cast<size_t>(stride);
    for (int c = 0; c < ncomp; ++c) {
      const unsigned char* q = p + c * csize;
      double v = 0;
      switch (acc.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: {
          float f;
          std::memcpy(&f, q, 4);
          v = f;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_DOUBLE: {
          std::memcpy(&v, q, 8);
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
          v = *q;
          if (acc.normalized) v /= 255.0;
          break;
        case TINYGLTF_COMPONENT_TYPE_BYTE:
          v = static_cast<signed char>(*q);
          if (acc.normalized) v = std::max(v / 127.0, -1.0);
          break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
          uint16_t s;
          std::memcpy(&s, q, 2);
          v = s;
          if (acc.normalized) v /= 65535.0;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_SHORT: {
          int16_t s;
          std::memcpy(&s, q, 2);
          v = s;
          if (acc.normalized) v = std::max(v / 32767.0, -1.0);
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
          uint32_t u;
          std::memcpy(&u, q, 4);
          v = u;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_INT: {
          int32_t u;
          std::memcpy(&u, q, 4);
          v = u;
          break;
        }
        default:
          *why = "accessor " + std::to_string(index) + " has an unknown component type";
          return false;
      }
      (*out)[i * static_cast<size_t>(ncomp) + static_cast<size_t>(c)] = v;
    }
  }
  return true;
}

bool WriteGlbAtomic(tinygltf::Model* model, const std::string& path, std::string* error) {
  const std::string tmp = TemporaryPathFor(path);
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToFile(model, tmp, /*embedImages=*/true, /*embedBuffers=*/true,
                                   /*prettyPrint=*/false, /*writeBinary=*/true)) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    *error = path + ": cannot write glb";
    return false;
  }
  return RenameIntoPlace(tmp, path, error);
}

}  // namespace mvcap
