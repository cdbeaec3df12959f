// libFuzzer targets: the mesh reader (ReadMesh through OpenMesh, and ReadScanBody's own OBJ
// parser), one binary per format (MVCAP_FUZZ_MESH_EXT ".ply" or ".obj"). A mesh read must hold
// only finite vertices and face indices into its vertices.
#include <cstdint>
#include <cstdlib>

#include "deform/mesh_io.h"
#include "deform/scan_import.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path =
      mvcap::fuzz::WriteInput(data, size, std::string("mesh") + MVCAP_FUZZ_MESH_EXT);
  mvcap::TriMesh mesh;
  std::string note, error;
  if (mvcap::ReadScanBody(path, &mesh, &note, &error)) {
    if (!mesh.V.allFinite()) std::abort();
    if (mesh.F.size() > 0 && (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= mesh.V.rows()))
      std::abort();
  }
  return 0;
}
