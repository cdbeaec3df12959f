#include "studio/makehuman_body.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace mvcap {
namespace {

using J = StandardJoint;
int Idx(J j) { return static_cast<int>(j); }

const std::string kDir = std::string(MVCAP_SHARED_DATA_DIR) + "/body/makehuman";

TEST(MakeHumanBody, StandsOnTheFloorFacingForwardInTheWorldFrame) {
  if (!std::filesystem::exists(kDir + "/base.obj")) GTEST_SKIP() << kDir << " is absent";
  SkinnedMesh body;
  std::string error;
  ASSERT_TRUE(ReadMakeHumanBody(kDir, &body, &error)) << error;
  // ../shared/data/README.md: group `body` has 13,380 vertices.
  EXPECT_EQ(body.num_vertices(), 13380);
  EXPECT_DOUBLE_EQ(body.mesh.V.col(2).minCoeff(), 0.0);
  const double height = body.mesh.V.col(2).maxCoeff();
  EXPECT_GT(height, 1.5);  // an adult, in metres (not decimetres)
  EXPECT_LT(height, 2.0);
  const Eigen::MatrixX3d J = body.skeleton.RestPositions();
  // The performer's left is -x, their front +y, the head above the pelvis.
  EXPECT_LT(J(Idx(J::kLeftShoulder), 0), J(Idx(J::kRightShoulder), 0));
  EXPECT_LT(J(Idx(J::kLeftHip), 0), J(Idx(J::kRightHip), 0));
  EXPECT_GT(J(Idx(J::kLeftToe), 1), J(Idx(J::kLeftAnkle), 1));
  EXPECT_GT(J(Idx(J::kHead), 2), J(Idx(J::kNeck), 2));
  EXPECT_GT(J(Idx(J::kNeck), 2), J(Idx(J::kPelvis), 2));
  // The hands ride with the wrists: the vertices beyond the wrist, within a hand's length of it,
  // are labelled wrist.
  int beyond = 0, wrist = 0;
  const Eigen::Vector3d elbow = J.row(Idx(J::kLeftElbow)), w = J.row(Idx(J::kLeftWrist));
  for (int i = 0; i < body.num_vertices(); ++i)
    if (const Eigen::Vector3d d = Eigen::Vector3d(body.mesh.V.row(i)) - w;
        d.dot(w - elbow) > 0.04 * (w - elbow).norm() && d.norm() < 0.22)
      ++beyond, wrist += body.labels[i] == Idx(J::kLeftWrist);
  ASSERT_GT(beyond, 100);
  EXPECT_GT(wrist, 0.95 * beyond);
}

}  // namespace
}  // namespace mvcap
