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

Eigen::Vector3f Bilinear(const cv::Mat& image, float x, float y) {
  x = std::min(std::max(x, 0.0f), static_cast<float>(image.cols - 1));
  y = std::min(std::max(y, 0.0f), static_cast<float>(image.rows - 1));
  const int x0 = std::min(static_cast<int>(x), image.cols - 2 < 0 ? 0 : image.cols - 2);
  const int y0 = std::min(static_cast<int>(y), image.rows - 2 < 0 ? 0 : image.rows - 2);
  const int x1 = std::min(x0 + 1, image.cols - 1), y1 = std::min(y0 + 1, image.rows - 1);
  const float fx = x - x0, fy = y - y0;
  const cv::Vec3b& a = image.at<cv::Vec3b>(y0, x0);
  const cv::Vec3b& b = image.at<cv::Vec3b>(y0, x1);
  const cv::Vec3b& c = image.at<cv::Vec3b>(y1, x0);
  const cv::Vec3b& d = image.at<cv::Vec3b>(y1, x1);
  Eigen::Vector3f out;
  for (int k = 0; k < 3; ++k)
    out[k] = (1 - fy) * ((1 - fx) * a[k] + fx * b[k]) + fy * ((1 - fx) * c[k] + fx * d[k]);
  return out;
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
  cv::Mat inside = view->raster.triangle_id >= 0;
  if (!silhouette.empty()) inside &= (silhouette > 0);
  inside &= ~DepthEdges(view->raster.depth, kDepthEdgeM);
  cv::distanceTransform(inside, view->boundary_px, cv::DIST_L2, cv::DIST_MASK_3);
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

Sight SampleFace(const CameraView& view, const FaceInView& face, float b1, float b2,
                 const ViewWeightOptions& o, float* weight, Eigen::Vector3f* bgr) {
  *weight = 0;
  const float b0 = 1 - b1 - b2;
  auto at = [&](const float* corners) {
    return b0 * corners[0] + b1 * corners[1] + b2 * corners[2];
  };
  const float c = at(face.cos);
  if (!(c > o.min_cos)) return Sight::kHidden;
  const float z = at(face.z), x = at(face.x), y = at(face.y);
  if (!(z > 0) ||
      !(x >= -0.5f && y >= -0.5f && x < view.image.cols - 0.5f && y < view.image.rows - 0.5f))
    return Sight::kHidden;
  const int col = std::min(static_cast<int>(x + 0.5f), view.image.cols - 1);
  const int row = std::min(static_cast<int>(y + 0.5f), view.image.rows - 1);
  if (z > view.raster.depth.at<float>(row, col) + o.depth_tolerance_m) return Sight::kHidden;
  // The bilinear footprint reaches one pixel out: samples start counting 1.5 px inside.
  const float boundary = view.boundary_px.at<float>(row, col) - 1.5f;
  if (boundary <= 0) return Sight::kOutsideSilhouette;
  const float ppm = at(face.px_per_m);
  const float angle_w =
      o.angle_exponent == 2.0 ? c * c : std::pow(c, static_cast<float>(o.angle_exponent));
  const float ppm_ratio = ppm / static_cast<float>(o.reference_px_per_m);
  const float res_w = o.resolution_exponent == 1.0 ? ppm_ratio
                      : o.resolution_exponent > 0
                          ? std::pow(ppm_ratio, static_cast<float>(o.resolution_exponent))
                          : 1.0f;
  *weight = angle_w * std::min(1.0f, boundary / static_cast<float>(o.boundary_falloff_px)) * res_w;
  const Eigen::Vector3f raw = Bilinear(view.image, x, y);
  *bgr = view.correction.gain.cwiseProduct(raw) + view.correction.offset;
  return Sight::kSeen;
}

Sight SampleView(const CameraView& view, const Eigen::MatrixX3i& F, int f, float b1, float b2,
                 const ViewWeightOptions& o, float* weight, Eigen::Vector3f* bgr) {
  FaceInView face;
  GatherFace(view, F, f, &face);
  return SampleFace(view, face, b1, b2, o, weight, bgr);
}

}  // namespace mvcap
