#include "deform/laplacian.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

namespace mvcap {
namespace {

void CheckFaces(const Eigen::MatrixX3i& F, Eigen::Index n, const char* who) {
  if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= n))
    throw std::invalid_argument(std::string(who) + ": face index out of range");
}

inline uint64_t EdgeKey(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(a) << 32) | static_cast<uint32_t>(b);
}

int Find(std::vector<int>& parent, int x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

}  // namespace

Eigen::SparseMatrix<double> CotangentLaplacian(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                                               CotangentLaplacianStats* stats, double max_cot,
                                               double min_edge_weight) {
  CheckFaces(F, V.rows(), "CotangentLaplacian");
  if (!(max_cot > 0) || !(min_edge_weight > 0))
    throw std::invalid_argument("CotangentLaplacian: max_cot and min_edge_weight must be > 0");
  CotangentLaplacianStats local;
  std::unordered_map<uint64_t, double> weight;
  weight.reserve(static_cast<size_t>(F.rows()) * 2);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d p[3] = {V.row(F(f, 0)).transpose(), V.row(F(f, 1)).transpose(),
                                  V.row(F(f, 2)).transpose()};
    const double scale = std::max(
        {(p[1] - p[0]).squaredNorm(), (p[2] - p[1]).squaredNorm(), (p[0] - p[2]).squaredNorm()});
    const double twice_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    const bool degenerate = !(twice_area > 1e-12 * scale);
    if (degenerate) ++local.num_degenerate_triangles;
    for (int k = 0; k < 3; ++k) {
      // Angle at corner k, opposite edge (k+1, k+2).
      const Eigen::Vector3d a = p[(k + 1) % 3] - p[k], b = p[(k + 2) % 3] - p[k];
      double cot = 0.0;
      if (!degenerate) {
        cot = a.dot(b) / a.cross(b).norm();
        if (std::abs(cot) > max_cot) {
          ++local.num_clamped_angles;
          cot = std::copysign(max_cot, cot);
        }
      }
      weight[EdgeKey(F(f, (k + 1) % 3), F(f, (k + 2) % 3))] += 0.5 * cot;
    }
  }
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(weight.size() * 4);
  for (auto& [key, w] : weight) {
    const int i = static_cast<int>(key >> 32), j = static_cast<int>(key & 0xffffffffu);
    if (i == j) continue;  // a face with a repeated vertex
    if (w < min_edge_weight) {
      ++local.num_clamped_edges;
      w = min_edge_weight;
    }
    triplets.emplace_back(i, j, -w);
    triplets.emplace_back(j, i, -w);
    triplets.emplace_back(i, i, w);
    triplets.emplace_back(j, j, w);
  }
  Eigen::SparseMatrix<double> L(V.rows(), V.rows());
  L.setFromTriplets(triplets.begin(), triplets.end());
  L.makeCompressed();
  if (stats) *stats = local;
  return L;
}

int ConnectedComponents(const Eigen::MatrixX3i& F, int num_vertices, std::vector<int>* labels) {
  CheckFaces(F, num_vertices, "ConnectedComponents");
  std::vector<int> parent(num_vertices);
  std::iota(parent.begin(), parent.end(), 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 1; k < 3; ++k) {
      const int a = Find(parent, F(f, 0)), b = Find(parent, F(f, k));
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  labels->assign(num_vertices, -1);
  std::vector<int> root_label(num_vertices, -1);
  int count = 0;
  for (int v = 0; v < num_vertices; ++v) {
    const int r = Find(parent, v);
    if (root_label[r] < 0) root_label[r] = count++;
    (*labels)[v] = root_label[r];
  }
  return count;
}

bool CheckDeformableMesh(const Eigen::MatrixX3i& F, int num_vertices, std::string* error) {
  CheckFaces(F, num_vertices, "CheckDeformableMesh");
  std::vector<char> used(num_vertices, 0);
  std::unordered_map<uint64_t, int> edge_faces;
  edge_faces.reserve(static_cast<size_t>(F.rows()) * 2);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (F(f, 0) == F(f, 1) || F(f, 1) == F(f, 2) || F(f, 0) == F(f, 2)) {
      *error = "triangle " + std::to_string(f) + " repeats a vertex";
      return false;
    }
    for (int k = 0; k < 3; ++k) {
      used[F(f, k)] = 1;
      const uint64_t key = EdgeKey(F(f, k), F(f, (k + 1) % 3));
      if (++edge_faces[key] > 2) {
        *error = "non-manifold edge (" + std::to_string(key >> 32) + ", " +
                 std::to_string(key & 0xffffffffu) + ") is shared by more than two triangles";
        return false;
      }
    }
  }
  for (int v = 0; v < num_vertices; ++v)
    if (!used[v]) {
      *error = "vertex " + std::to_string(v) + " is in no triangle";
      return false;
    }
  return true;
}

double EnclosedVolume(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
  CheckFaces(F, V.rows(), "EnclosedVolume");
  double six_volume = 0.0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    six_volume += a.dot(b.cross(c));
  }
  return six_volume / 6.0;
}

bool IsClosedSurface(const Eigen::MatrixX3i& F) {
  std::unordered_map<uint64_t, int> edge_faces;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) ++edge_faces[EdgeKey(F(f, k), F(f, (k + 1) % 3))];
  for (const auto& [key, count] : edge_faces)
    if (count != 2) return false;
  return !edge_faces.empty();
}

Eigen::MatrixX2i UniqueEdges(const Eigen::MatrixX3i& F) {
  std::vector<uint64_t> keys;
  keys.reserve(static_cast<size_t>(F.rows()) * 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) keys.push_back(EdgeKey(F(f, k), F(f, (k + 1) % 3)));
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  Eigen::MatrixX2i E(static_cast<Eigen::Index>(keys.size()), 2);
  for (size_t e = 0; e < keys.size(); ++e) {
    E(e, 0) = static_cast<int>(keys[e] >> 32);
    E(e, 1) = static_cast<int>(keys[e] & 0xffffffffu);
  }
  return E;
}

double MeanEdgeLengthDistortion(const Eigen::MatrixX3d& V_rest, const Eigen::MatrixX3d& V,
                                const Eigen::MatrixX3i& F) {
  if (V_rest.rows() != V.rows())
    throw std::invalid_argument("MeanEdgeLengthDistortion: vertex counts differ");
  CheckFaces(F, V.rows(), "MeanEdgeLengthDistortion");
  const Eigen::MatrixX2i E = UniqueEdges(F);
  double sum = 0.0;
  int count = 0;
  for (Eigen::Index e = 0; e < E.rows(); ++e) {
    const double l0 = (V_rest.row(E(e, 0)) - V_rest.row(E(e, 1))).norm();
    if (!(l0 > 0)) continue;
    sum += std::abs((V.row(E(e, 0)) - V.row(E(e, 1))).norm() / l0 - 1.0);
    ++count;
  }
  return count > 0 ? sum / count : 0.0;
}

}  // namespace mvcap
