#include "render/primitives.h"

#include <array>
#include <cmath>
#include <map>
#include <stdexcept>
#include <vector>

#include "render/procedural.h"

namespace mvcap {

TriMesh MakeBoxMesh(const Eigen::Vector3d& size_m, int n) {
  if (n < 1) throw std::invalid_argument("MakeBoxMesh: subdivisions must be >= 1");
  std::map<std::array<int, 3>, int> index;
  std::vector<Eigen::Vector3d> verts;
  std::vector<Eigen::Vector3i> faces;
  auto vertex = [&](const std::array<int, 3>& p) {
    auto it = index.find(p);
    if (it != index.end()) return it->second;
    const int id = static_cast<int>(verts.size());
    index.emplace(p, id);
    verts.emplace_back((p[0] / double(n) - 0.5) * size_m.x(), (p[1] / double(n) - 0.5) * size_m.y(),
                       (p[2] / double(n) - 0.5) * size_m.z());
    return id;
  };
  for (int k = 0; k < 3; ++k) {
    for (int side = 0; side < 2; ++side) {
      // a x b = +e_k for the cyclic pair; swapped on the minus side so a x b is outward.
      int ax = (k + 1) % 3, bx = (k + 2) % 3;
      if (side == 0) std::swap(ax, bx);
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          auto at = [&](int di, int dj) {
            std::array<int, 3> p;
            p[k] = side == 0 ? 0 : n;
            p[ax] = i + di;
            p[bx] = j + dj;
            return vertex(p);
          };
          const int v00 = at(0, 0), v10 = at(1, 0), v11 = at(1, 1), v01 = at(0, 1);
          faces.emplace_back(v00, v10, v11);
          faces.emplace_back(v00, v11, v01);
        }
      }
    }
  }
  TriMesh mesh;
  mesh.V.resize(verts.size(), 3);
  for (size_t i = 0; i < verts.size(); ++i) mesh.V.row(i) = verts[i].transpose();
  mesh.F.resize(faces.size(), 3);
  for (size_t i = 0; i < faces.size(); ++i) mesh.F.row(i) = faces[i].transpose();
  return mesh;
}

TriMesh MakeEllipsoidMesh(const Eigen::Vector3d& radii_m, int rings, int segments, double relief,
                          uint64_t seed) {
  if (rings < 2 || segments < 3)
    throw std::invalid_argument("MakeEllipsoidMesh: needs rings >= 2 and segments >= 3");
  if (!(relief >= 0 && relief < 1))
    throw std::invalid_argument("MakeEllipsoidMesh: relief must lie in [0, 1)");
  TriMesh mesh;
  const int num_v = 2 + (rings - 1) * segments;
  mesh.V.resize(num_v, 3);
  mesh.V.row(0) = Eigen::RowVector3d(0, 0, radii_m.z());
  for (int r = 1; r < rings; ++r) {
    const double theta = M_PI * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * M_PI * s / segments;
      const int id = 1 + (r - 1) * segments + s;
      const double scale = 1.0 + relief * (2.0 * HashToUnit(HashCombine(seed, id)) - 1.0);
      mesh.V.row(id) = Eigen::RowVector3d(radii_m.x() * std::sin(theta) * std::cos(phi),
                                          radii_m.y() * std::sin(theta) * std::sin(phi),
                                          radii_m.z() * std::cos(theta)) *
                       scale;
    }
  }
  mesh.V.row(num_v - 1) = Eigen::RowVector3d(0, 0, -radii_m.z());
  mesh.F.resize(2 * segments * (rings - 1), 3);
  int f = 0;
  auto ring_vertex = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s) mesh.F.row(f++) << 0, ring_vertex(1, s), ring_vertex(1, s + 1);
  for (int r = 1; r < rings - 1; ++r) {
    for (int s = 0; s < segments; ++s) {
      const int a = ring_vertex(r, s), b = ring_vertex(r + 1, s), c = ring_vertex(r + 1, s + 1),
                d = ring_vertex(r, s + 1);
      mesh.F.row(f++) << a, b, c;
      mesh.F.row(f++) << a, c, d;
    }
  }
  for (int s = 0; s < segments; ++s)
    mesh.F.row(f++) << num_v - 1, ring_vertex(rings - 1, s + 1), ring_vertex(rings - 1, s);
  return mesh;
}

}  // namespace mvcap
