// libFuzzer target: OBJ with texture coordinates (texture/atlas.h ReadObjWithUvs).
#include <cstdint>
#include <cstdlib>

#include "fuzz/fuzz_input.h"
#include "texture/atlas.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = mvcap::fuzz::WriteInput(data, size, "textured.obj");
  mvcap::TriMesh mesh;
  mvcap::Atlas atlas;
  std::string error;
  if (mvcap::ReadObjWithUvs(path, 256, 256, &mesh, &atlas, &error)) {
    if (!mesh.V.allFinite() || !atlas.uv.allFinite()) std::abort();
    if (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= mesh.V.rows()) std::abort();
  }
  return 0;
}
