#pragma once
// Procedural test meshes for the deform tests and benchmark (closed, outward oriented).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <vector>

namespace mvcap::testing {

/// A closed capped cylinder along +x from x = 0 to x = length: `rings` rings of `segments`
/// vertices, plus one centre vertex per cap. Outward normals.
inline void MakeCylinder(double length, double radius, int rings, int segments, Eigen::MatrixX3d* V,
                         Eigen::MatrixX3i* F) {
  const int n = rings * segments + 2;
  V->resize(n, 3);
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double a = 2 * M_PI * s / segments;
      V->row(r * segments + s) << length * r / (rings - 1), radius * std::cos(a),
          radius * std::sin(a);
    }
  const int c0 = rings * segments, c1 = c0 + 1;
  V->row(c0) << 0, 0, 0;
  V->row(c1) << length, 0, 0;
  std::vector<Eigen::Vector3i> tris;
  for (int r = 0; r + 1 < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const int a = r * segments + s, b = r * segments + (s + 1) % segments;
      const int c = a + segments, d = b + segments;
      tris.emplace_back(a, b, d);
      tris.emplace_back(a, d, c);
    }
  for (int s = 0; s < segments; ++s) {
    tris.emplace_back(c0, (s + 1) % segments, s);
    const int base = (rings - 1) * segments;
    tris.emplace_back(c1, base + s, base + (s + 1) % segments);
  }
  F->resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t i = 0; i < tris.size(); ++i) F->row(i) = tris[i].transpose();
}

/// An icosphere of the given radius centred at the origin, `subdivisions` times refined
/// (10 * 4^s + 2 vertices).
inline void MakeIcosphere(double radius, int subdivisions, Eigen::MatrixX3d* V,
                          Eigen::MatrixX3i* F) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> P = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> T = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : P) p.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      P.push_back((P[a] + P[b]).normalized());
      return mid[key] = static_cast<int>(P.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& f : T) {
      const int a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
      next.emplace_back(f[0], a, c);
      next.emplace_back(f[1], b, a);
      next.emplace_back(f[2], c, b);
      next.emplace_back(a, b, c);
    }
    T.swap(next);
  }
  V->resize(static_cast<Eigen::Index>(P.size()), 3);
  for (size_t i = 0; i < P.size(); ++i) V->row(i) = radius * P[i].transpose();
  F->resize(static_cast<Eigen::Index>(T.size()), 3);
  for (size_t i = 0; i < T.size(); ++i) F->row(i) = T[i].transpose();
}

/// Cylinder "arm" markers: `per_ring` vertices on each of the given rings.
inline std::vector<int> RingMarkers(int segments, const std::vector<int>& rings, int per_ring) {
  std::vector<int> m;
  for (int r : rings)
    for (int k = 0; k < per_ring; ++k) m.push_back(r * segments + k * segments / per_ring);
  return m;
}

/// Rotation about the z axis through the elbow at x = elbow_x: points with x > elbow_x rotate
/// by angle, points at the elbow by half of it (a two-bone arm with a smooth joint marker).
inline Eigen::Vector3d BendAboutElbow(const Eigen::Vector3d& p, double elbow_x, double angle) {
  double a = 0.0;
  if (p.x() > elbow_x + 1e-9)
    a = angle;
  else if (std::abs(p.x() - elbow_x) <= 1e-9)
    a = 0.5 * angle;
  const Eigen::Vector3d pivot(elbow_x, 0, 0);
  return pivot + Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) * (p - pivot);
}

}  // namespace mvcap::testing
