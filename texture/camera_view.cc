#include "texture/camera_view.h"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace mvcap {

void ViewWeightOptions::Check() const {
  if (!(depth_tolerance_m >= 0))
    throw std::invalid_argument("ViewWeightOptions: depth_tolerance_m < 0");
  if (!(boundary_falloff_px > 0))
    throw std::invalid_argument("ViewWeightOptions: boundary_falloff_px <= 0");
  if (!(angle_exponent >= 0)) throw std::invalid_argument("ViewWeightOptions: angle_exponent < 0");
  if (!(min_cos >= 0 && min_cos < 1))
    throw std::invalid_argument("ViewWeightOptions: min_cos not in [0, 1)");
  if (!(resolution_exponent >= 0))
    throw std::invalid_argument("ViewWeightOptions: resolution_exponent < 0");
  if (!(reference_px_per_m > 0))
    throw std::invalid_argument("ViewWeightOptions: reference_px_per_m <= 0");
}

namespace {

/// Depth step (metres) between neighbouring pixels that marks an occlusion edge.
constexpr float kDepthEdgeM = 0.05f;

/// CV_8U 255 where a 4-neighbour's depth differs by more than `step` (both finite): the edges of
/// occluding parts, where a bilinear lookup would mix the occluder and the occluded surface.
cv::Mat DepthEdges(const cv::Mat& depth, float step) {
  cv::Mat edges(depth.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const float d = depth.at<float>(y, x);
      if (!std::isfinite(d)) continue;
      if (x + 1 < depth.cols) {
        const float e = depth.at<float>(y, x + 1);
        if (std::isfinite(e) && std::abs(d - e) > step)
          edges.at<uint8_t>(y, x) = edges.at<uint8_t>(y, x + 1) = 255;
      }
      if (y + 1 < depth.rows) {
        const float e = depth.at<float>(y + 1, x);
        if (std::isfinite(e) && std::abs(d - e) > step)
          edges.at<uint8_t>(y, x) = edges.at<uint8_t>(y + 1, x) = 255;
      }
    }
  return edges;
}

/// The pixels the mesh covers, grown by one pixel on every side (within the image): every pixel
/// outside it is uncovered, so is every pixel on its rim unless the rim is the image's edge.
/// Empty when nothing is covered.
cv::Rect CoveredBoxWithRim(const cv::Mat& triangle_id) {
  int x0 = triangle_id.cols, x1 = -1, y0 = triangle_id.rows, y1 = -1;
  for (int y = 0; y < triangle_id.rows; ++y) {
    const int32_t* row = triangle_id.ptr<int32_t>(y);
    int first = -1, last = -1;
    for (int x = 0; x < triangle_id.cols; ++x)
      if (row[x] >= 0) {
        if (first < 0) first = x;
        last = x;
      }
    if (first < 0) continue;
    x0 = std::min(x0, first), x1 = std::max(x1, last);
    y0 = std::min(y0, y), y1 = y;
  }
  if (x1 < 0) return cv::Rect();
  x0 = std::max(0, x0 - 1), y0 = std::max(0, y0 - 1);
  x1 = std::min(triangle_id.cols - 1, x1 + 1), y1 = std::min(triangle_id.rows - 1, y1 + 1);
  return cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
}

/// CameraView::boundary_px of a rasterized view: the distance transform of silhouette ∩ mesh
/// coverage minus occlusion edges, computed in the covered box only. The 3x3 chamfer distance
/// is a minimum over pixel paths of integer step costs, and every path from inside the box to a
/// pixel outside crosses its uncovered rim (distance 0), so the box gives the whole image's
/// distances bit for bit; pixels outside it are 0 as they would be.
void BoundaryDistance(const RasterBuffers& raster, const cv::Mat& silhouette, cv::Mat* distance) {
  distance->create(raster.depth.size(), CV_32F);
  distance->setTo(0);
  const cv::Rect box = CoveredBoxWithRim(raster.triangle_id);
  if (box.empty()) return;
  cv::Mat inside = raster.triangle_id(box) >= 0;
  if (!silhouette.empty()) inside &= (silhouette(box) > 0);
  inside &= ~DepthEdges(raster.depth(box), kDepthEdgeM);
  cv::Mat in_box;
  cv::distanceTransform(inside, in_box, cv::DIST_L2, cv::DIST_MASK_3);
  in_box.copyTo((*distance)(box));
}

}  // namespace

void PrepareView(const Camera& camera, const cv::Mat& image, const cv::Mat& silhouette,
                 const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX3d& N,
                 CameraView* view) {
  if (image.type() != CV_8UC3 || image.cols != camera.image_width ||
      image.rows != camera.image_height)
    throw std::invalid_argument("PrepareView: " + camera.name +
                                ": image is not BGR of the camera's size");
  if (!silhouette.empty() && (silhouette.type() != CV_8U || silhouette.size() != image.size()))
    throw std::invalid_argument("PrepareView: " + camera.name +
                                ": silhouette is not CV_8U of the image's size");
  view->camera = &camera;
  view->image = image;
  Rasterize(camera, V, F, Eigen::VectorXi(), RasterOptions(), &view->raster);
  BoundaryDistance(view->raster, silhouette, &view->boundary_px);
  const Eigen::MatrixX2d px = camera.ProjectMany(V);
  view->px = px.cast<float>();
  const Eigen::Vector3d centre = camera.CenterInWorld();
  const int nv = V.rows();
  view->z.resize(nv);
  view->cos.resize(nv);
  view->px_per_m.resize(nv);
  const Eigen::Matrix3d R = camera.cam_from_world.rotation.toRotationMatrix();
  const Eigen::Vector3d t = camera.cam_from_world.translation;
  for (int i = 0; i < nv; ++i) {
    const Eigen::Vector3d x = V.row(i).transpose();
    const double z = R.row(2).dot(x) + t.z();
    view->z[i] = z;
    const Eigen::Vector3d to_cam = centre - x;
    view->cos[i] = N.row(i).dot(to_cam) / std::max(to_cam.norm(), 1e-12);
    view->px_per_m[i] = z > 0 ? camera.fx() / z : 0;
  }
}

bool FaceMayBeSeen(const CameraView& view, const Eigen::MatrixX3i& F, int f,
                   const ViewWeightOptions& o) {
  const int i0 = F(f, 0), i1 = F(f, 1), i2 = F(f, 2);
  const float min_cos = static_cast<float>(o.min_cos);
  if (!(view.cos[i0] > min_cos) && !(view.cos[i1] > min_cos) && !(view.cos[i2] > min_cos))
    return false;
  return view.z[i0] > 0 || view.z[i1] > 0 || view.z[i2] > 0;
}

void GatherFace(const CameraView& view, const Eigen::MatrixX3i& F, int f, FaceInView* face) {
  for (int k = 0; k < 3; ++k) {
    const int v = F(f, k);
    face->x[k] = view.px(v, 0);
    face->y[k] = view.px(v, 1);
    face->z[k] = view.z[v];
    face->cos[k] = view.cos[v];
    face->px_per_m[k] = view.px_per_m[v];
  }
}

Sight SampleView(const CameraView& view, const Eigen::MatrixX3i& F, int f, float b1, float b2,
                 const ViewWeightOptions& o, float* weight, Eigen::Vector3f* bgr) {
  FaceInView face;
  GatherFace(view, F, f, &face);
  return SampleFace(view, face, b1, b2, o, weight, bgr);
}

}  // namespace mvcap
