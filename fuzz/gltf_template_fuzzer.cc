// libFuzzer target: glTF templates (tracking/gltf_template.h ReadGltfTemplate), binary .glb
// when the input starts with glTF's magic, JSON .gltf otherwise.
#include <cstdint>
#include <cstring>

#include "fuzz/fuzz_input.h"
#include "tracking/gltf_template.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const bool binary = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  const std::string path = mvcap::fuzz::WriteInput(data, size, binary ? "body.glb" : "body.gltf");
  mvcap::SkinnedMesh skinned;
  std::string error;
  mvcap::ReadGltfTemplate(path, mvcap::GltfTemplateOptions(), &skinned, &error);
  return 0;
}
