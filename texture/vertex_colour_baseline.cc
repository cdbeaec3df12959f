#include "texture/vertex_colour_baseline.h"

namespace mvcap {

Eigen::MatrixX3d BestCameraVertexColours(const std::vector<CameraView>& views, int num_vertices,
                                         const ViewWeightOptions& o) {
  Eigen::MatrixX3d out = Eigen::MatrixX3d::Zero(num_vertices, 3);
  for (int i = 0; i < num_vertices; ++i) {
    float best = static_cast<float>(o.min_cos);
    for (const CameraView& v : views) {
      const float c = v.cos[i], x = v.px(i, 0), y = v.px(i, 1), z = v.z[i];
      if (!(c > best) || !(z > 0) ||
          !(x >= -0.5f && y >= -0.5f && x < v.image.cols - 0.5f && y < v.image.rows - 0.5f))
        continue;
      const int col = std::min(static_cast<int>(x + 0.5f), v.image.cols - 1);
      const int row = std::min(static_cast<int>(y + 0.5f), v.image.rows - 1);
      if (z > v.raster.depth.at<float>(row, col) + o.depth_tolerance_m) continue;
      if (v.boundary_px.at<float>(row, col) <= 1.5f) continue;  // as SampleView
      best = c;
      out.row(i) = Bilinear(v.image, x, y).cast<double>().transpose();
    }
  }
  return out;
}

}  // namespace mvcap
