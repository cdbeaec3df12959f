#include "render/primitives.h"

#include <gtest/gtest.h>

#include <map>
#include <utility>

#include "render/mesh_normals.h"

namespace mvcap {
namespace {

// Every undirected edge of a closed, consistently oriented mesh is used once in each direction.
void ExpectClosedAndOriented(const TriMesh& mesh) {
  std::map<std::pair<int, int>, int> directed;
  for (int f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) ++directed[{mesh.F(f, k), mesh.F(f, (k + 1) % 3)}];
  for (const auto& [edge, count] : directed) {
    EXPECT_EQ(count, 1) << "edge " << edge.first << "-" << edge.second << " used twice";
    EXPECT_EQ(directed.count({edge.second, edge.first}), 1u) << "boundary edge";
  }
}

TEST(Primitives, BoxIsClosedWithOutwardNormals) {
  const TriMesh box = MakeBoxMesh(Eigen::Vector3d(0.6, 0.4, 0.8), 5);
  EXPECT_EQ(box.F.rows(), 12 * 25);
  EXPECT_EQ(box.V.rows(), 6 * 25 + 2);  // Euler: V - E + F = 2 with E = 3F / 2
  ExpectClosedAndOriented(box);
  const Eigen::MatrixX3d N = ComputeVertexNormals(box.V, box.F);
  for (int i = 0; i < box.V.rows(); ++i) EXPECT_GT(N.row(i).dot(box.V.row(i)), 0) << i;
}

TEST(Primitives, EllipsoidIsClosedWithOutwardNormals) {
  const TriMesh e = MakeEllipsoidMesh(Eigen::Vector3d(0.25, 0.15, 0.9), 33, 64, 0.05, 3);
  EXPECT_EQ(e.F.rows(), 4096);
  EXPECT_EQ(e.V.rows(), 2 + 32 * 64);
  ExpectClosedAndOriented(e);
  const Eigen::MatrixX3d N = ComputeVertexNormals(e.V, e.F);
  for (int i = 0; i < e.V.rows(); ++i) EXPECT_GT(N.row(i).dot(e.V.row(i)), 0) << i;
  EXPECT_THROW(MakeEllipsoidMesh(Eigen::Vector3d::Ones(), 1, 8), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
