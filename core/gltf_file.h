#pragma once
/// Reading glTF 2.0 files (.gltf JSON with its external buffers and images, or .glb) through
/// tinygltf with checked file reads: every file tinygltf opens (the model and each buffer or
/// image its URIs name) must be a regular file of at most kMaxGltfFileBytes, so a URI naming a
/// directory, a device or a FIFO fails with one line instead of a read of unbounded size
/// (tinygltf's own reader sizes a directory at 2^64 - 1 bytes).

#include <tiny_gltf.h>

#include <cstdint>
#include <string>

namespace mvcap {

/// Largest file a glTF model may read (the model, or one of its buffers or images).
constexpr std::uintmax_t kMaxGltfFileBytes = std::uintmax_t{4} << 30;  // 4 GiB

/// Loads `path` into `model`: JSON when its extension is .gltf (any case), binary otherwise.
/// False with "<path>: no such file" or "<path>: not a readable glTF 2.0 file: <tinygltf's first
/// line>" in `error` (tinygltf's exceptions, e.g. from its JSON parser, are caught).
bool LoadGltfFile(const std::string& path, tinygltf::Model* model, std::string* error);

}  // namespace mvcap
