#include "tracking/hull_consistency.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "render/primitives.h"
#include "render/rasterizer.h"
#include "tests/tracking/synthetic_scene.h"

namespace mvcap {
namespace {

// A box standing on the floor off the rig's centre, seen by the 8-camera ring (640 x 480,
// distorted lenses, 4 m away).
const Eigen::Vector3d kBoxSize(0.5, 0.4, 1.2);
const Eigen::Vector3d kBoxCentre(0.2, -0.1, 0.6);
// The hull's box around it (a margin of 0.25 m: fast, and wide enough to never clip the box).
const Eigen::AlignedBox3d kHullBox(Eigen::Vector3d(-0.3, -0.55, 0.0),
                                   Eigen::Vector3d(0.7, 0.35, 1.45));

std::vector<cv::Mat> BoxMasks(const Rig& rig) {
  TriMesh box = MakeBoxMesh(kBoxSize, 4);
  box.V.rowwise() += kBoxCentre.transpose();
  std::vector<cv::Mat> masks(rig.cameras.size());
  for (size_t c = 0; c < rig.cameras.size(); ++c)
    RasterizeSilhouette(rig.cameras[c], box.V, box.F, RasterOptions(), &masks[c]);
  return masks;
}

// Fraction of `truth` kept by `mask`.
double Recall(const cv::Mat& mask, const cv::Mat& truth) {
  cv::Mat both;
  cv::bitwise_and(mask, truth, both);
  return static_cast<double>(cv::countNonZero(both)) / std::max(1, cv::countNonZero(truth));
}

// Pixels of `mask` farther than `margin_px` from `truth`.
int PixelsFartherThan(const cv::Mat& mask, const cv::Mat& truth, int margin_px) {
  cv::Mat grown, outside;
  cv::dilate(
      truth, grown,
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * margin_px + 1, 2 * margin_px + 1)));
  cv::bitwise_and(mask, ~grown, outside);
  return cv::countNonZero(outside);
}

// The cut keeps the dilated projection of the occupied voxels: a voxel's footprint (3 cm at
// >= 3.3 m with fx <= 600 px: <= 6 px) plus the dilation (1 + ceil(5.4 / 4) = 3 cells of 4 px =
// 12 px) plus the rounding of a voxel centre to its cell at 1/4 (<= 2 px) and of the nearest-
// neighbour upsampling (<= 4 px): 24 px. Nothing of the blob may remain farther out.
constexpr int kCutMarginPx = 24;
// The box itself is convex: the closing adds nothing inside the image and the hull (min views
// 7 of 8) contains it; 1% allows for the edge pixels whose cell at 1/4 is less than a quarter
// covered (the votes use INTER_AREA cells).
constexpr double kMinRecall = 0.99;

TEST(HullConsistency, RemovesABlobOneViewSeesAndKeepsTheBox) {
  const Rig rig = testing::TestRig();
  const std::vector<cv::Mat> truth = BoxMasks(rig);
  std::vector<cv::Mat> masks = truth;
  for (auto& m : masks) m = m.clone();
  // A reflection-like blob attached below the box in cam00 (KeepPerformer alone keeps it: it is
  // connected to the box).
  const cv::Rect bb = cv::boundingRect(truth[0]);
  ASSERT_GT(bb.area(), 0);
  const cv::Point blob_centre(bb.x + bb.width / 2, bb.y + bb.height + 40);
  ASSERT_LT(blob_centre.y + 45, truth[0].rows);
  cv::ellipse(masks[0], blob_centre, cv::Size(bb.width / 2, 45), 0, 0, 360, cv::Scalar(255), -1);
  const double iou_before = MaskIoU(masks[0], truth[0]);
  ASSERT_GT(PixelsFartherThan(masks[0], truth[0], kCutMarginPx), 1000);

  const HullConsistency hull(rig.cameras, kHullBox, HullConsistencyOptions{});
  EXPECT_EQ(hull.min_views(), 7);
  const std::vector<double> removed = hull.Apply(&masks);
  ASSERT_EQ(removed.size(), rig.cameras.size());
  EXPECT_GT(removed[0], 0.1);
  EXPECT_EQ(PixelsFartherThan(masks[0], truth[0], kCutMarginPx), 0);
  const double iou_after = MaskIoU(masks[0], truth[0]);
  RecordProperty("cam00_iou_before", std::to_string(iou_before));
  RecordProperty("cam00_iou_after", std::to_string(iou_after));
  // What may stay of the blob: the band within the dilation (12 px) below the box, across its
  // width: about 12 / bb.height = 5% of the box's area; 0.93 allows for that plus the edges.
  constexpr double kMinIoUAfterCut = 0.93;
  EXPECT_GT(iou_after, kMinIoUAfterCut) << "before the cut " << iou_before;
  for (size_t c = 0; c < truth.size(); ++c) {
    EXPECT_GE(Recall(masks[c], truth[c]), kMinRecall) << rig.cameras[c].name;
    EXPECT_EQ(PixelsFartherThan(masks[c], truth[c], kCutMarginPx), 0) << rig.cameras[c].name;
  }
}

TEST(HullConsistency, AGapInOneViewIsClosedNotCarved) {
  const Rig rig = testing::TestRig();
  const std::vector<cv::Mat> truth = BoxMasks(rig);
  std::vector<cv::Mat> masks = truth;
  for (auto& m : masks) m = m.clone();
  // A 16 px band across the box in cam03 (the torso a background kept): two components.
  const cv::Rect bb = cv::boundingRect(truth[3]);
  masks[3](cv::Rect(0, bb.y + bb.height / 2 - 8, masks[3].cols, 16)).setTo(0);
  ASSERT_LT(Recall(masks[3], truth[3]), 0.95);
  const HullConsistency hull(rig.cameras, kHullBox, HullConsistencyOptions{});
  hull.Apply(&masks);
  EXPECT_GE(Recall(masks[3], truth[3]), kMinRecall);
  EXPECT_EQ(PixelsFartherThan(masks[3], truth[3], kCutMarginPx), 0);
  // With every view required the band carves the hull and the other views lose it too.
  std::vector<cv::Mat> strict = truth;
  for (auto& m : strict) m = m.clone();
  strict[3](cv::Rect(0, bb.y + bb.height / 2 - 8, strict[3].cols, 16)).setTo(0);
  const int all = static_cast<int>(rig.cameras.size());
  EXPECT_LT(hull.Occupied(strict, all).size(), hull.Occupied(truth, all).size());
}

TEST(HullConsistency, AMissingViewGetsNoVoteAndStaysEmpty) {
  const Rig rig = testing::TestRig();
  const std::vector<cv::Mat> truth = BoxMasks(rig);
  std::vector<cv::Mat> masks = truth;
  for (auto& m : masks) m = m.clone();
  masks[2] = cv::Mat();  // no frame from cam02
  const HullConsistency hull(rig.cameras, kHullBox, HullConsistencyOptions{});
  // 7 of 8 views required and 7 left: the hull is the 7-view hull, so the others keep the box.
  const std::vector<double> removed = hull.Apply(&masks);
  EXPECT_TRUE(masks[2].empty());
  EXPECT_EQ(removed[2], 0.0);
  for (size_t c = 0; c < truth.size(); ++c) {
    if (c == 2) continue;
    EXPECT_GE(Recall(masks[c], truth[c]), kMinRecall) << rig.cameras[c].name;
  }
}

TEST(HullConsistency, FindHullBoxLocatesTheBox) {
  const Rig rig = testing::TestRig();
  const std::vector<cv::Mat> masks = BoxMasks(rig);
  HullBox box;
  std::string error;
  ASSERT_TRUE(FindHullBox(rig.cameras, masks, HullBoxOptions{}, 5, &box, &error)) << error;
  // The median of a symmetric hull's 6 cm voxels lies within one voxel of the box's centre; the
  // visual hull of 8 views overestimates the top by at most a voxel or two (cameras look down
  // from 0.9-2.4 m).
  constexpr double kCentreTolM = 0.06, kTopTolM = 0.12;
  EXPECT_NEAR(box.centre_xy_m.x(), kBoxCentre.x(), kCentreTolM);
  EXPECT_NEAR(box.centre_xy_m.y(), kBoxCentre.y(), kCentreTolM);
  EXPECT_NEAR(box.top_m, kBoxSize.z(), kTopTolM);
  EXPECT_GT(box.coarse_voxels, 0);
  EXPECT_TRUE(box.box.contains(kBoxCentre + 0.5 * kBoxSize));
  EXPECT_TRUE(box.box.contains(kBoxCentre - 0.5 * kBoxSize));

  std::vector<cv::Mat> empty;
  for (const Camera& c : rig.cameras)
    empty.push_back(cv::Mat::zeros(c.image_height, c.image_width, CV_8U));
  EXPECT_FALSE(FindHullBox(rig.cameras, empty, HullBoxOptions{}, 5, &box, &error));
  EXPECT_EQ(error.rfind("frame 5:", 0), 0u) << error;
}

TEST(HullConsistency, BrokenContractsThrow) {
  const Rig rig = testing::TestRig();
  HullConsistencyOptions bad;
  bad.voxel_m = 0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = HullConsistencyOptions{};
  bad.hole_fraction = 1.5;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  EXPECT_THROW(HullConsistency({}, kHullBox, HullConsistencyOptions{}), std::invalid_argument);
  EXPECT_THROW(HullConsistency(rig.cameras, Eigen::AlignedBox3d(), HullConsistencyOptions{}),
               std::invalid_argument);
  HullConsistencyOptions coarse;
  coarse.voxel_m = 0.1;
  const HullConsistency hull(rig.cameras, kHullBox, coarse);
  std::vector<cv::Mat> masks(rig.cameras.size() - 1, cv::Mat::zeros(480, 640, CV_8U));
  EXPECT_THROW(hull.Occupied(masks, 2), std::invalid_argument);
  masks.push_back(cv::Mat::zeros(480, 641, CV_8U));
  EXPECT_THROW(hull.Apply(&masks), std::invalid_argument);
  EXPECT_THROW(hull.VoxelCentre(hull.num_voxels()), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
