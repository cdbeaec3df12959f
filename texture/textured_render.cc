#include "texture/textured_render.h"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "render/rasterizer.h"
#include "texture/camera_view.h"

namespace mvcap {

void RenderTextured(const Camera& camera, const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                    const Atlas& atlas, const cv::Mat& atlas_image, cv::Mat* image, cv::Mat* mask) {
  atlas.Check(F.rows());
  if (atlas_image.type() != CV_8UC3 || atlas_image.cols != atlas.width ||
      atlas_image.rows != atlas.height)
    throw std::invalid_argument("RenderTextured: atlas image does not match the atlas size");
  RasterBuffers buffers;
  Rasterize(camera, V, F, Eigen::VectorXi(), RasterOptions(), &buffers);
  *image = cv::Mat(camera.image_height, camera.image_width, CV_8UC3, cv::Scalar(0, 0, 0));
  *mask = buffers.triangle_id >= 0;
  for (int y = 0; y < image->rows; ++y)
    for (int x = 0; x < image->cols; ++x) {
      const int f = buffers.triangle_id.at<int>(y, x);
      if (f < 0) continue;
      const cv::Vec2f b = buffers.barycentric.at<cv::Vec2f>(y, x);
      const Eigen::Vector2d uv = (1 - b[0] - b[1]) * atlas.uv.row(atlas.F_uv(f, 0)) +
                                 b[0] * atlas.uv.row(atlas.F_uv(f, 1)) +
                                 b[1] * atlas.uv.row(atlas.F_uv(f, 2));
      const Eigen::Vector3f c = Bilinear(atlas_image, uv.x(), uv.y());
      image->at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uint8_t>(c[0]), cv::saturate_cast<uint8_t>(c[1]),
                    cv::saturate_cast<uint8_t>(c[2]));
    }
}

void RenderVertexColours(const Camera& camera, const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                         const Eigen::MatrixX3d& bgr, cv::Mat* image, cv::Mat* mask) {
  if (bgr.rows() != V.rows())
    throw std::invalid_argument("RenderVertexColours: one colour per vertex expected");
  RasterBuffers buffers;
  Rasterize(camera, V, F, Eigen::VectorXi(), RasterOptions(), &buffers);
  const cv::Mat c = InterpolateVertexAttribute(buffers, F, bgr);
  *mask = buffers.triangle_id >= 0;
  c.convertTo(*image, CV_8UC3);
  image->setTo(cv::Scalar(0, 0, 0), ~(*mask));
}

ImageComparison CompareInMask(const cv::Mat& rendered, const cv::Mat& real, const cv::Mat& mask) {
  if (rendered.type() != CV_8UC3 || real.type() != CV_8UC3 || mask.type() != CV_8U ||
      rendered.size() != real.size() || mask.size() != real.size())
    throw std::invalid_argument(
        "CompareInMask: need two CV_8UC3 images and a CV_8U mask of one size");
  ImageComparison out;
  double se = 0, abs_grey = 0;
  cv::Mat ga, gb;
  cv::cvtColor(rendered, ga, cv::COLOR_BGR2GRAY);
  cv::cvtColor(real, gb, cv::COLOR_BGR2GRAY);
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) {
      if (!mask.at<uint8_t>(y, x)) continue;
      const cv::Vec3b a = rendered.at<cv::Vec3b>(y, x), b = real.at<cv::Vec3b>(y, x);
      for (int k = 0; k < 3; ++k) se += (double(a[k]) - b[k]) * (double(a[k]) - b[k]);
      abs_grey += std::abs(int(ga.at<uint8_t>(y, x)) - int(gb.at<uint8_t>(y, x)));
      ++out.pixels;
    }
  if (out.pixels == 0) return out;
  const double mse = se / (3.0 * out.pixels);
  out.psnr_db = 10 * std::log10(255.0 * 255.0 / std::max(mse, 1e-10));
  out.mean_abs_grey = abs_grey / out.pixels;
  // SSIM map (Wang et al. 2004) on grey, averaged over the mask.
  // Pixels outside the mask are set equal (0) in both, so windows at the mask's edge compare
  // only what lies inside.
  cv::Mat a, b;
  ga.setTo(0, mask == 0);
  gb.setTo(0, mask == 0);
  ga.convertTo(a, CV_64F);
  gb.convertTo(b, CV_64F);
  const cv::Size win(7, 7);
  const double sigma = 1.5, c1 = std::pow(0.01 * 255, 2), c2 = std::pow(0.03 * 255, 2);
  cv::Mat mu_a, mu_b, aa, bb, ab;
  cv::GaussianBlur(a, mu_a, win, sigma);
  cv::GaussianBlur(b, mu_b, win, sigma);
  cv::GaussianBlur(a.mul(a), aa, win, sigma);
  cv::GaussianBlur(b.mul(b), bb, win, sigma);
  cv::GaussianBlur(a.mul(b), ab, win, sigma);
  double ssim_sum = 0;
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) {
      if (!mask.at<uint8_t>(y, x)) continue;
      const double ma = mu_a.at<double>(y, x), mb = mu_b.at<double>(y, x);
      const double va = aa.at<double>(y, x) - ma * ma, vb = bb.at<double>(y, x) - mb * mb;
      const double cov = ab.at<double>(y, x) - ma * mb;
      ssim_sum +=
          ((2 * ma * mb + c1) * (2 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2));
    }
  out.ssim = ssim_sum / out.pixels;
  return out;
}

}  // namespace mvcap
