#pragma once
/// The relative pose of two cameras from per-frame candidates (each frame both cameras saw the
/// board gives one b_from_a = b_from_board * a_from_board^-1): consensus by exhaustive RANSAC,
/// and the spread of the candidates around a pose.

#include <vector>

#include "calibration/rigid3.h"

namespace mvcap {

struct RelativePoseConsensusOptions {
  double max_rotation_deg = 2.0;  ///< a candidate within this rotation of the hypothesis...
  /// ...and within this fraction of the hypothesis' baseline (or min_translation_m, the larger)
  /// is an inlier.
  double max_translation_fraction = 0.05;
  double min_translation_m = 0.01;
  /// Throws std::invalid_argument on out-of-range values.
  void Check() const;
};

struct RelativePoseConsensus {
  Rigid3d b_from_a;  ///< the mean of the inliers (chordal mean rotation, mean translation)
  int candidates = 0;
  int inliers = 0;
};

/// Every candidate is a hypothesis (one candidate is a minimal sample, and the sets are small, so
/// all are tried: deterministic); the hypothesis with the most inliers wins (ties: the smallest
/// summed rotation deviation), and its inliers are averaged. Throws std::invalid_argument when
/// `candidates` is empty.
RelativePoseConsensus RelativePoseByConsensus(const std::vector<Rigid3d>& candidates,
                                              const RelativePoseConsensusOptions& options = {});

struct RelativePoseSpread {
  int candidates = 0;
  int inliers = 0;                 ///< within the consensus thresholds of `b_from_a`
  double median_rotation_deg = 0;  ///< median rotation of the candidates from b_from_a
  double median_translation_mm = 0;
};

/// How far the candidates lie from `b_from_a` (e.g. the bundle adjustment's relative pose).
RelativePoseSpread SpreadAround(const Rigid3d& b_from_a, const std::vector<Rigid3d>& candidates,
                                const RelativePoseConsensusOptions& options = {});

}  // namespace mvcap
