#include "texture/seam_metrics.h"

#include <stdexcept>

#include "texture/camera_view.h"
#include "texture/face_adjacency.h"

namespace mvcap {
Eigen::Vector2d InsideEdgePoint(const Atlas& atlas, int f, int k, double t) {
  const Eigen::Vector2d a = atlas.uv.row(atlas.F_uv(f, k)),
                        b = atlas.uv.row(atlas.F_uv(f, (k + 1) % 3)),
                        c = atlas.uv.row(atlas.F_uv(f, (k + 2) % 3));
  const Eigen::Vector2d p = (1 - t) * a + t * b;
  const Eigen::Vector2d to_centre = (a + b + c) / 3.0 - p;
  const double len = to_centre.norm();
  return len > 0.5 ? Eigen::Vector2d(p + 0.5 * to_centre / len)
                   : Eigen::Vector2d((a + b + c) / 3.0);
}

int SharedEdgeCorner(const Eigen::MatrixX3i& F, int f, int k, int g) {
  for (int j = 0; j < 3; ++j)
    if (F(g, j) == F(f, (k + 1) % 3) && F(g, (j + 1) % 3) == F(f, k)) return j;
  return -1;
}

SeamJumps MeasureSeams(const Eigen::MatrixX3i& F, const Atlas& atlas, const cv::Mat& atlas_image) {
  atlas.Check(F.rows());
  if (atlas_image.type() != CV_8UC3 || atlas_image.cols != atlas.width ||
      atlas_image.rows != atlas.height)
    throw std::invalid_argument("MeasureSeams: atlas image does not match the atlas");
  const Eigen::MatrixX3i nbr = FaceAdjacency(F);
  SeamJumps s;
  double seam = 0, inside = 0;
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int g = nbr(f, k);
      if (g < f) continue;                          // each edge once (and skips boundaries)
      const int kg = SharedEdgeCorner(F, f, k, g);  // the same edge in g, with g's corner order
      if (kg < 0) continue;
      double jump = 0;
      for (double t : {0.25, 0.5, 0.75}) {
        const Eigen::Vector2d pf = InsideEdgePoint(atlas, f, k, t),
                              pg = InsideEdgePoint(atlas, g, kg, 1 - t);
        jump += (Bilinear(atlas_image, pf.x(), pf.y()) - Bilinear(atlas_image, pg.x(), pg.y()))
                    .cwiseAbs()
                    .sum() /
                3.0;
      }
      jump /= 3.0;
      if (atlas.face_chart[f] != atlas.face_chart[g])
        seam += jump, ++s.seam_edges;
      else
        inside += jump, ++s.in_chart_edges;
    }
  s.seam_mean = s.seam_edges ? seam / s.seam_edges : 0;
  s.in_chart_mean = s.in_chart_edges ? inside / s.in_chart_edges : 0;
  return s;
}

}  // namespace mvcap
