#pragma once
// Independent topology and geometry checks of triangle meshes for the studio tests.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <string>
#include <vector>

namespace mvcap::test {

struct Topology {
  bool edges_two_faces_opposite = true;  // every edge in exactly two faces, opposite directions
  bool vertex_fans_single = true;        // every vertex's faces form one closed fan
  int components = 0;
  long euler = 0;
  std::string first_problem;
};

inline Topology CheckTopology(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
  Topology t;
  const int nv = static_cast<int>(V.rows());
  std::map<std::pair<int, int>, int> directed;
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) ++directed[{F(f, k), F(f, (k + 1) % 3)}];
  long undirected = 0;
  for (const auto& [e, count] : directed) {
    const auto it = directed.find({e.second, e.first});
    if (count != 1 || it == directed.end() || it->second != 1) {
      if (t.edges_two_faces_opposite)
        t.first_problem = "edge " + std::to_string(e.first) + "-" + std::to_string(e.second);
      t.edges_two_faces_opposite = false;
    }
    if (e.first < e.second) ++undirected;
  }
  // Vertex fans: the link edges (b -> c for face (v, b, c)) must form one cycle.
  std::vector<std::vector<std::pair<int, int>>> link(nv);
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) link[F(f, k)].push_back({F(f, (k + 1) % 3), F(f, (k + 2) % 3)});
  for (int v = 0; v < nv && t.vertex_fans_single; ++v) {
    if (link[v].empty()) {
      t.vertex_fans_single = false;
      t.first_problem = "isolated vertex " + std::to_string(v);
      break;
    }
    std::map<int, int> next;
    for (const auto& [b, c] : link[v]) next[b] = c;
    int steps = 0, cur = link[v][0].first;
    do {
      const auto it = next.find(cur);
      if (it == next.end()) break;
      cur = it->second;
      ++steps;
    } while (cur != link[v][0].first && steps <= static_cast<int>(link[v].size()));
    if (steps != static_cast<int>(link[v].size())) {
      t.vertex_fans_single = false;
      t.first_problem = "vertex " + std::to_string(v) + " is not a single fan";
    }
  }
  std::vector<int> parent(nv);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) parent[find(F(f, k))] = find(F(f, (k + 1) % 3));
  for (int v = 0; v < nv; ++v) t.components += find(v) == v;
  t.euler = nv - undirected + static_cast<long>(F.rows());
  return t;
}

inline double Volume(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
  double vol = 0.0;
  for (int f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    vol += a.dot(b.cross(c)) / 6.0;
  }
  return vol;
}

// Generalized winding number of a closed mesh around p (1 inside, 0 outside).
inline double WindingNumber(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                            const Eigen::Vector3d& p) {
  double omega = 0.0;
  for (int f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)).transpose() - p;
    const Eigen::Vector3d b = V.row(F(f, 1)).transpose() - p;
    const Eigen::Vector3d c = V.row(F(f, 2)).transpose() - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    omega += 2.0 * std::atan2(num, den);
  }
  return omega / (4.0 * M_PI);
}

// Smallest interior angle of each face, degrees.
inline std::vector<double> MinAnglesDeg(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
  std::vector<double> out(F.rows());
  for (int f = 0; f < F.rows(); ++f) {
    double m = 180.0;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d a = V.row(F(f, k)), b = V.row(F(f, (k + 1) % 3)),
                            c = V.row(F(f, (k + 2) % 3));
      const double cosang = (b - a).normalized().dot((c - a).normalized());
      m = std::min(m, std::acos(std::clamp(cosang, -1.0, 1.0)) * 180.0 / M_PI);
    }
    out[f] = m;
  }
  return out;
}

}  // namespace mvcap::test
