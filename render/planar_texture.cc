#include "render/planar_texture.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <stdexcept>

#include "render/internal/pixel_rays.h"

namespace mvcap {
namespace {

// Bilinear lookup between texel centres in a CV_32FC3 texture; (u, v) in continuous texture
// coordinates (texel (c, r) centre at (c + 0.5, r + 0.5)).
inline void Bilinear(const cv::Mat& tex, double u, double v, double* bgr) {
  const double x = std::clamp(u - 0.5, 0.0, tex.cols - 1.0);
  const double y = std::clamp(v - 0.5, 0.0, tex.rows - 1.0);
  const int c0 = static_cast<int>(x), r0 = static_cast<int>(y);
  const int c1 = std::min(c0 + 1, tex.cols - 1), r1 = std::min(r0 + 1, tex.rows - 1);
  const double a = x - c0, b = y - r0;
  const float* p0 = tex.ptr<float>(r0);
  const float* p1 = tex.ptr<float>(r1);
  for (int k = 0; k < 3; ++k)
    bgr[k] = (1 - b) * ((1 - a) * p0[3 * c0 + k] + a * p0[3 * c1 + k]) +
             b * ((1 - a) * p1[3 * c0 + k] + a * p1[3 * c1 + k]);
}

// Throws std::invalid_argument unless image (and depth, when given) have the camera's size
// and type, the texture is CV_8U/CV_32F with 1 or 3 channels and the rectangle has a size.
void CheckPlanarTextureArgs(const Camera& camera, const cv::Mat& texture, double width_m,
                            double height_m, const cv::Mat* image, const cv::Mat* depth) {
  const int W = camera.image_width, H = camera.image_height;
  if (image == nullptr || (image->type() != CV_8UC3 && image->type() != CV_32FC3) ||
      image->rows != H || image->cols != W)
    throw std::invalid_argument(
        "RenderPlanarTexture: image must be CV_8UC3/CV_32FC3 of the camera size");
  if (depth != nullptr && (depth->type() != CV_32F || depth->rows != H || depth->cols != W))
    throw std::invalid_argument("RenderPlanarTexture: depth must be CV_32F of the camera size");
  if (texture.empty() || (texture.depth() != CV_8U && texture.depth() != CV_32F) ||
      (texture.channels() != 1 && texture.channels() != 3))
    throw std::invalid_argument(
        "RenderPlanarTexture: texture must be CV_8U/CV_32F, 1 or 3 channels");
  if (!(width_m > 0) || !(height_m > 0))
    throw std::invalid_argument("RenderPlanarTexture: width_m and height_m must be positive");
}

// The texture as CV_32FC3 (a grey one repeated in the three channels).
cv::Mat Float3Texture(const cv::Mat& texture) {
  cv::Mat tex_f;
  texture.convertTo(tex_f, CV_32F);
  if (tex_f.channels() == 1) {
    cv::Mat planes[3] = {tex_f, tex_f, tex_f};
    cv::merge(planes, 3, tex_f);
  }
  return tex_f;
}

// Pixel box that holds the image of the width_m x height_m rectangle spanned from `o` by `ex`
// and `ey` (camera frame): its densely sampled outline with a 3 px margin, clipped to the image,
// or the whole image when part of it is behind the camera. Empty (zero width or height, at the
// clipped corner) when the rectangle's image lies wholly outside the image.
cv::Rect PlaneImageBox(const Camera& camera, const Eigen::Vector3d& o, const Eigen::Vector3d& ex,
                       const Eigen::Vector3d& ey, double width_m, double height_m) {
  const int W = camera.image_width, H = camera.image_height;
  int x_begin = 0, x_end = W - 1, y_begin = 0, y_end = H - 1;
  constexpr int kSamples = 64;
  double min_x = 1e300, max_x = -1e300, min_y = 1e300, max_y = -1e300;
  bool all_in_front = true;
  const Eigen::Vector2d corners[4] = {{0, 0}, {width_m, 0}, {width_m, height_m}, {0, height_m}};
  for (int e = 0; e < 4 && all_in_front; ++e) {
    for (int s = 0; s < kSamples; ++s) {
      const Eigen::Vector2d q =
          corners[e] + (corners[(e + 1) % 4] - corners[e]) * (double(s) / kSamples);
      const Eigen::Vector3d x_in_cam = o + q.x() * ex + q.y() * ey;
      const auto px = camera.ProjectFromCam(x_in_cam);
      // Behind the camera, or far outside the image where the distortion polynomial may fold
      // back: scan the whole image instead.
      if (!px || x_in_cam.z() < 1e-3 || std::abs(px->x() - 0.5 * W) > W ||
          std::abs(px->y() - 0.5 * H) > H) {
        all_in_front = false;
        break;
      }
      min_x = std::min(min_x, px->x());
      max_x = std::max(max_x, px->x());
      min_y = std::min(min_y, px->y());
      max_y = std::max(max_y, px->y());
    }
  }
  if (all_in_front) {
    constexpr double kMarginPx = 3.0;
    x_begin = std::max(0, static_cast<int>(std::floor(min_x - kMarginPx)));
    x_end = std::min(W - 1, static_cast<int>(std::ceil(max_x + kMarginPx)));
    y_begin = std::max(0, static_cast<int>(std::floor(min_y - kMarginPx)));
    y_end = std::min(H - 1, static_cast<int>(std::ceil(max_y + kMarginPx)));
  }
  // Not cv::Rect(Point, Point): it orders the two corners, which would turn an empty box (the
  // rectangle wholly beyond one side of the image) into pixels outside the image.
  return cv::Rect(x_begin, y_begin, std::max(0, x_end + 1 - x_begin),
                  std::max(0, y_end + 1 - y_begin));
}

}  // namespace

void PlanarTextureOptions::Check() const {
  if (supersampling < 1 || supersampling > 16)
    throw std::invalid_argument("PlanarTextureOptions: supersampling must lie in 1..16");
  if (!(gain >= 0)) throw std::invalid_argument("PlanarTextureOptions: gain must be >= 0");
}

cv::Mat RenderPlanarTexture(const Camera& camera, const Rigid3d& world_from_plane,
                            const cv::Mat& texture, double width_m, double height_m,
                            const PlanarTextureOptions& options, cv::Mat* image, cv::Mat* depth) {
  options.Check();
  camera.Check();
  CheckPlanarTextureArgs(camera, texture, width_m, height_m, image, depth);
  const int W = camera.image_width, H = camera.image_height;
  const cv::Mat tex_f = Float3Texture(texture);

  // Plane in the camera frame.
  const Rigid3d cam_from_plane = camera.cam_from_world * world_from_plane;
  const Eigen::Matrix3d R = cam_from_plane.rotation.toRotationMatrix();
  const Eigen::Vector3d o = cam_from_plane.translation;
  const Eigen::Vector3d ex = R.col(0), ey = R.col(1), n = R.col(2);
  const double n_dot_o = n.dot(o);
  const bool front = n_dot_o > 0;  // camera centre on the plane's -z side

  const cv::Rect box = PlaneImageBox(camera, o, ex, ey, width_m, height_m);
  const int x_begin = box.x, x_end = box.x + box.width - 1;
  const int y_begin = box.y, y_end = box.y + box.height - 1;
  cv::Mat coverage(H, W, CV_8U, cv::Scalar(0));
  const PixelUndistorter undistort(camera);
  const int ns = options.supersampling;
  const double inv_samples = 1.0 / (ns * ns);
  const double u_scale = tex_f.cols / width_m, v_scale = tex_f.rows / height_m;
  for (int y = y_begin; y <= y_end; ++y) {
    Eigen::Vector2d guess = undistort.Guess(Eigen::Vector2d(x_begin, y));
    for (int x = x_begin; x <= x_end; ++x) {
      int hits = 0;
      double sum[3] = {0, 0, 0};
      double depth_sum = 0;
      const float pixel_depth =
          depth ? depth->at<float>(y, x) : std::numeric_limits<float>::infinity();
      for (int j = 0; j < ns; ++j) {
        for (int i = 0; i < ns; ++i) {
          const Eigen::Vector2d px(x + (i + 0.5) / ns - 0.5, y + (j + 0.5) / ns - 0.5);
          const Eigen::Vector2d xn = undistort.Normalized(px, guess);
          guess = xn;
          const Eigen::Vector3d d(xn.x(), xn.y(), 1.0);  // z_in_cam = s
          const double n_dot_d = n.dot(d);
          if (n_dot_d == 0) continue;
          const double s = n_dot_o / n_dot_d;
          if (!(s > 0)) continue;
          const Eigen::Vector3d rel = s * d - o;
          const double u = rel.dot(ex) * u_scale, v = rel.dot(ey) * v_scale;
          if (!(u >= 0 && u <= tex_f.cols && v >= 0 && v <= tex_f.rows)) continue;
          if (!(s < pixel_depth)) continue;
          ++hits;
          depth_sum += s;
          if (front) {
            double bgr[3];
            Bilinear(tex_f, u, v, bgr);
            for (int k = 0; k < 3; ++k) sum[k] += bgr[k];
          } else {
            for (int k = 0; k < 3; ++k) sum[k] += options.back_grey;
          }
        }
      }
      if (hits == 0) continue;
      const double a = hits * inv_samples;
      for (int k = 0; k < 3; ++k) sum[k] = options.gain * sum[k] / hits;
      if (image->type() == CV_8UC3) {
        cv::Vec3b& p = image->at<cv::Vec3b>(y, x);
        for (int k = 0; k < 3; ++k) p[k] = cv::saturate_cast<uchar>((1 - a) * p[k] + a * sum[k]);
      } else {
        cv::Vec3f& p = image->at<cv::Vec3f>(y, x);
        for (int k = 0; k < 3; ++k) p[k] = static_cast<float>((1 - a) * p[k] + a * sum[k]);
      }
      coverage.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(255.0 * a);
      if (depth && a >= 0.5) {
        float& dz = depth->at<float>(y, x);
        dz = std::min(dz, static_cast<float>(depth_sum / hits));
      }
    }
  }
  return coverage;
}

}  // namespace mvcap
