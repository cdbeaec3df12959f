#include "console/mesh_wire.h"

#include <cstdint>
#include <cstring>

namespace mvcap {

std::string MeshToWire(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
  const uint32_t counts[2] = {static_cast<uint32_t>(V.rows()), static_cast<uint32_t>(F.rows())};
  std::string blob(sizeof(counts) + 12 * (V.rows() + F.rows()), '\0');
  char* out = blob.data();
  std::memcpy(out, counts, sizeof(counts));
  out += sizeof(counts);
  for (int i = 0; i < V.rows(); ++i)
    for (int k = 0; k < 3; ++k, out += 4) {
      const float value = static_cast<float>(V(i, k));
      std::memcpy(out, &value, 4);
    }
  for (int i = 0; i < F.rows(); ++i)
    for (int k = 0; k < 3; ++k, out += 4) {
      const uint32_t index = static_cast<uint32_t>(F(i, k));
      std::memcpy(out, &index, 4);
    }
  return blob;
}

}  // namespace mvcap
