#include "deform/largest_component.h"

#include <algorithm>
#include <vector>

#include "deform/laplacian.h"

namespace mvcap {

TriMesh LargestComponent(const TriMesh& mesh, int* num_components) {
  std::vector<int> label;
  const int count = ConnectedComponents(mesh.F, static_cast<int>(mesh.V.rows()), &label);
  if (num_components) *num_components = count;
  if (count == 0) return TriMesh();
  std::vector<int> size(count, 0);
  for (int l : label) ++size[l];
  const int keep = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
  std::vector<int> new_index(mesh.V.rows(), -1);
  int n = 0;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v)
    if (label[v] == keep) new_index[v] = n++;
  TriMesh kept;
  kept.V.resize(n, 3);
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v)
    if (new_index[v] >= 0) kept.V.row(new_index[v]) = mesh.V.row(v);
  std::vector<Eigen::Vector3i> faces;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    if (label[mesh.F(f, 0)] == keep)
      faces.emplace_back(new_index[mesh.F(f, 0)], new_index[mesh.F(f, 1)], new_index[mesh.F(f, 2)]);
  kept.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) kept.F.row(f) = faces[f].transpose();
  return kept;
}

}  // namespace mvcap
