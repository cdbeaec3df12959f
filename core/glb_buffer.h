#pragma once
/// Building and reading binary glTF (.glb) files: one buffer that views and accessors are
/// appended to in order, the one-hot morph-weight animation of a mesh sequence, writing the file
/// through a temporary name, and reading an accessor with every bound checked. Axis conversion
/// (mvcap's z-up world to glTF's y-up) is the caller's, with deform/gltf_axes.h, before the numbers
/// reach the buffer.

#include <tiny_gltf.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace mvcap {

/// The binary buffer of one glTF model. Every view starts at a multiple of 4 bytes; a view's
/// byteLength is its data without the padding that follows it.
class GlbBuffer {
 public:
  /// Views and accessors are added to `model` (not owned; must outlive this object).
  explicit GlbBuffer(tinygltf::Model* model) : model_(model) {}

  /// Appends the bytes of one value (float, uint16_t, uint32_t, ...), native (little) endian.
  template <typename T>
  void Append(const T& value) {
    const auto* p = reinterpret_cast<const unsigned char*>(&value);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  /// Appends `n` raw bytes.
  void AppendBytes(const void* data, size_t n);
  /// Bytes appended so far (the offset the next view starts at).
  size_t size() const { return bytes_.size(); }

  /// A buffer view over the bytes appended since `offset`, then zero padding to 4 bytes.
  /// `target`: TINYGLTF_TARGET_ARRAY_BUFFER, ..._ELEMENT_ARRAY_BUFFER or 0 (none). Returns the
  /// view's index.
  int AddView(size_t offset, int target);
  /// An accessor of `count` elements of `type` (TINYGLTF_TYPE_VEC3, ...) and `component_type`
  /// (TINYGLTF_COMPONENT_TYPE_FLOAT, ...) over `view`, with optional per-component min / max.
  /// Returns the accessor's index.
  int AddAccessor(int view, int component_type, int type, size_t count,
                  std::vector<double> min_values = {}, std::vector<double> max_values = {});

  /// Float VEC3 vertex data (`xyz`: #V*3 floats, x y z per vertex, already in glTF axes) as an
  /// ARRAY_BUFFER view with per-component min / max, as glTF requires for POSITION. Returns the
  /// accessor's index.
  int AddFloatVec3(const std::vector<float>& xyz);
  /// Triangle indices (#F*3) as an unsigned-int ELEMENT_ARRAY_BUFFER accessor.
  int AddIndices(const std::vector<uint32_t>& indices);
  /// Float scalars (`values`) of a view with no target (animation inputs and outputs), with
  /// min / max when `with_range` (glTF requires them for animation inputs).
  int AddFloatScalars(const std::vector<float>& values, bool with_range);

  /// Appends the buffer to the model (model->buffers[0]); call once, after the last Add.
  void Finish();

 private:
  tinygltf::Model* model_;
  std::vector<unsigned char> bytes_;
};

/// Adds an animation `name` that shows morph target t alone at `times_s[t]` (weights one-hot,
/// linear between frames) on the weights of node `node`. `times_s`: one per morph target, s;
/// T = times_s.size() >= 1. The input accessor's min / max are the float times.
void AddMorphWeightsAnimation(const std::vector<double>& times_s, int node, const std::string& name,
                              GlbBuffer* buffer, tinygltf::Model* model);

/// Reads accessor `index` of `model` as doubles into `out` (`count` x components, row-major),
/// checking it against its buffer view and buffer; normalized integers are mapped to [0, 1]
/// (or [-1, 1]), an accessor without a buffer view reads as zeros. `want_type`:
/// TINYGLTF_TYPE_VEC3, ... False with the reason in `why` (index out of range, wrong type,
/// unknown component type, sparse, more than 1e8 elements, running past its buffer).
bool ReadGltfAccessor(const tinygltf::Model& model, int index, int want_type,
                      std::vector<double>* out, int* count, std::string* why);

/// Writes `model` as a binary glTF (.glb, embedded buffers and images) to `path` through a
/// temporary name (core/atomic_file.h). False with "<path>: cannot write glb" or the rename's
/// reason in `error`; an existing `path` is replaced only by a complete file.
bool WriteGlbAtomic(tinygltf::Model* model, const std::string& path, std::string* error);

}  // namespace mvcap
