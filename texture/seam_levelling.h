#pragma once
/// Global seam levelling (Waechter, Moehrle and Goesele 2014, "Let there be color!", section
/// 5.1): an additive colour correction per vertex and chart (one unknown per chart-side copy of
/// a vertex), found by sparse least squares so that the two sides of every chart seam agree
/// while neighbouring corrections within a chart stay close; each texel then gets the
/// correction interpolated over its face (barycentrics of the face's corners in its chart).

#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cstdint>
#include <opencv2/core/types.hpp>
#include <string>
#include <vector>

#include "texture/atlas.h"
#include "texture/texel_map.h"

namespace mvcap {

struct SeamLevellingOptions {
  /// Weight of each in-chart mesh edge's smoothness term (g_a - g_b)^2 against each seam
  /// edge's term (the mean over its samples of the squared jump left after correction).
  /// Measured on the fixture's tracked template (static, 1024 atlas) and on Pose2Sim's (dynamic
  /// frames' static texture, 2048), seam jump in grey levels: 10 -> 0.82 / 8.11, 1 -> 0.71 /
  /// 6.57, 0.1 -> 0.62 / 5.60, 0.01 -> 0.60 / 5.55 (unlevelled 0.95 / 7.94), with the in-chart
  /// jump within 0.01 / 0.05 of the unlevelled one.
  double smoothness = 0.1;
  /// Ridge weight per unknown (g^2): fixes the free constant of every group of charts joined
  /// by seams (the correction splits each jump between the two sides) and leaves charts
  /// without seams unchanged.
  double damping = 1e-3;
  /// Points per seam edge where the two sides' colours are compared (at t = (k + 0.5) / n).
  int samples_per_edge = 3;
  void Check() const;
};

/// What one levelling did, in grey levels (mean over B, G, R).
struct SeamLevellingSummary {
  int unknowns = 0;                ///< chart-side vertex copies
  int seam_samples = 0;            ///< seam points compared (both sides textured)
  double seam_jump_before = 0;     ///< mean |left - right| colour at the seam points
  double seam_jump_after = 0;      ///< the same after the correction
  double mean_abs_correction = 0;  ///< over mapped texels
  double max_abs_correction = 0;
  std::string BriefReport() const;
};

/// Precompute (the seam points, their texel lookups and the factorised normal equations of one
/// atlas) once; Level per texture (the static one, or every dynamic frame): only the right-hand
/// side changes.
class SeamLeveller {
 public:
  /// `F` the mesh's faces, `atlas` its UVs and charts, `map` = BuildTexelMap(atlas, F.rows())
  /// (kept by reference: it must outlive the leveller). Throws std::invalid_argument when they
  /// disagree or the options are invalid.
  SeamLeveller(const Eigen::MatrixX3i& F, const Atlas& atlas, const TexelMap& map,
               const SeamLevellingOptions& options = SeamLevellingOptions());

  /// Adds the correction to every mapped texel's colour (`bgr`, TexelMap order, grey levels;
  /// results clamped to [0, 255]). `weight` (per mapped texel, may be empty): texels with
  /// weight 0 (never textured) are not used for the seam colours; a seam point with no
  /// textured texel on a side counts as having no jump. In parallel over texels on
  /// `threads` threads; the result does not depend on the count.
  SeamLevellingSummary Level(std::vector<Eigen::Vector3f>* bgr, const std::vector<float>& weight,
                             int threads) const;
  /// The same on 8-bit colours (a dynamic frame).
  SeamLevellingSummary Level(std::vector<cv::Vec3b>* bgr, int threads) const;

  int unknowns() const { return static_cast<int>(solver_rows_); }

 private:
  /// One side of a seam point: up to 4 texels (bilinear, same chart) and the side's unknowns.
  struct Side {
    int32_t texel[4];
    float texel_weight[4];
    int n_texels = 0;
    int32_t unknown_a, unknown_b;  ///< the edge's two vertex copies in the side's chart
    float t;                       ///< position along the edge, from a to b
  };
  struct SeamPoint {
    Side left, right;
  };

  template <typename Colour>
  SeamLevellingSummary LevelColours(std::vector<Colour>* bgr, const std::vector<float>& weight,
                                    int threads) const;
  void AddSeamPoints(const Eigen::MatrixX3i& F, const Atlas& atlas, const TexelMap& map);
  void Factorise(const Eigen::MatrixX3i& F);

  SeamLevellingOptions options_;
  Eigen::MatrixX3i corner_unknown_;  ///< #F x 3: unknown of each face corner
  std::vector<SeamPoint> points_;
  const TexelMap* map_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver_;
  int64_t solver_rows_ = 0;
};

}  // namespace mvcap
