#pragma once
/// Rough PCA alignment of a scan onto a template in the reference pose (de Aguiar et al. 2007,
/// Sect. 3.2), with a check against axis flips.

#include <Eigen/Core>
#include <string>

namespace mvcap {

/// x_in_target = scale * R * x_in_source + t.
struct Similarity3d {
  double scale = 1.0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  /// Applies to every row of P (#P x 3).
  Eigen::MatrixX3d Apply(const Eigen::MatrixX3d& P) const;
  Similarity3d Inverse() const;
};

struct PcaAlignmentOptions {
  bool estimate_scale = true;  ///< else scale = 1 (scan and template both in metres)
  /// Points used per mesh for the flip check (evenly strided subsample).
  int check_points = 800;
  /// Throws std::invalid_argument if check_points < 10.
  void Check() const;
};

struct PcaAlignmentSummary {
  double scale = 1.0;
  double rms_before_m = 0.0;       ///< symmetric nearest-neighbour RMS of the centred clouds
  double rms_after_m = 0.0;        ///< same after alignment (of the chosen candidate)
  double rms_second_best_m = 0.0;  ///< the best rejected axis-sign candidate
  int candidate = -1;              ///< which of the 4 proper axis-sign combinations won
  std::string BriefReport() const;
};

/// template_from_scan: maps scan points onto the template (both #V x 3). Principal axes of both
/// vertex clouds (area-unweighted), matched by decreasing variance; the scale is the ratio of
/// RMS radii. A principal axis has no sign, so the 4 proper rotations (det +1) that match axes
/// up to sign are scored by a symmetric nearest-neighbour RMS between the aligned subsampled
/// clouds; a human's head/feet and front/back asymmetry makes the right one win. Returns false
/// with a message when a cloud is degenerate (fewer than 4 points, or flat: a zero principal
/// variance).
bool PcaAlign(const Eigen::MatrixX3d& scan_V, const Eigen::MatrixX3d& template_V,
              const PcaAlignmentOptions& options, Similarity3d* template_from_scan,
              PcaAlignmentSummary* summary, std::string* error);

}  // namespace mvcap
