#include "texture/face_adjacency.h"

#include <algorithm>
#include <map>

namespace mvcap {

Eigen::MatrixX3i FaceAdjacency(const Eigen::MatrixX3i& F) {
  std::map<std::pair<int, int>, std::pair<int, int>> edges;
  Eigen::MatrixX3i N = Eigen::MatrixX3i::Constant(F.rows(), 3, -1);
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const auto key = std::minmax(F(f, k), F(f, (k + 1) % 3));
      auto it = edges.find(key);
      if (it == edges.end()) {
        edges.emplace(key, std::make_pair(f, k));
      } else if (N(it->second.first, it->second.second) < 0) {
        N(f, k) = it->second.first;
        N(it->second.first, it->second.second) = f;
      }
    }
  return N;
}

}  // namespace mvcap
