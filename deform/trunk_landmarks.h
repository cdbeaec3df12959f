#pragma once
/// Landmarks of a standing body's trunk read from its surface samples (world: z up, metres):
/// the crotch (where the legs part) and each armpit's apex (where the arm parts from the
/// trunk). The hip and shoulder joint centres of a skeleton registered to a scan are placed
/// from them (deform/bvh_registration.h): a hip on the thigh's axis a fixed fraction of the
/// height above the crotch, a shoulder on the upper arm's axis straight above the armpit's apex.

#include <Eigen/Core>

namespace mvcap {

struct TrunkLandmarkOptions {
  /// Samples within this fraction of the height of the sagittal plane count as on it (the
  /// crotch is the lowest of them in the height range below).
  double midline_band = 0.01;
  double crotch_lo = 0.35, crotch_hi = 0.60;  ///< crotch search range, fractions of the height
  /// Armpit search range (fractions of the height): from below the armpit of a person with
  /// lowered arms up to the shoulders.
  double armpit_lo = 0.62, armpit_hi = 0.86;
  double slice = 0.006;       ///< horizontal slice thickness, fraction of the height
  double slice_step = 0.003;  ///< between slices, fraction of the height
  /// A gap between trunk and arm narrower than this (fraction of the height) is closed.
  double min_gap = 0.008;
  /// The arm's part of a slice starts this far from the sagittal plane at least (fraction of
  /// the height: beyond the trunk's midline half).
  double min_lateral = 0.05;
  /// Throws std::invalid_argument on non-positive or out-of-order values.
  void Check() const;
};

struct TrunkLandmarks {
  bool has_crotch = false;
  Eigen::Vector3d crotch = Eigen::Vector3d::Zero();  ///< world metres
  /// Per side (0: left, 1: right): whether an armpit was found, its apex (world metres: the
  /// middle of the two samples bounding the gap between trunk and arm in the highest slice
  /// where it is open, at that slice's height).
  bool has_armpit[2] = {false, false};
  Eigen::Vector3d armpit[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
};

/// The landmarks of the body sampled by `samples` (#S x 3, world metres, z up, the floor at
/// its lowest sample), `left` its unit left axis (horizontal) and `mid_left` the left
/// coordinate of its sagittal plane. The crotch: the lowest sample on the sagittal plane in the
/// crotch range, moved onto that plane (legs pressed together put the inner thighs lowest, so
/// a crotch in the lowest tenth of the range is refused). An armpit: going up the armpit
/// range, the last of the first run (two or more) of horizontal slices whose samples on that side,
/// sorted by distance from the sagittal plane, leave a gap of min_gap or more beyond min_lateral
/// (the arm apart from the trunk below the armpit); none when no slice has one (arms pressed to the
/// trunk).
TrunkLandmarks FindTrunkLandmarks(const Eigen::MatrixX3d& samples, const Eigen::Vector3d& left,
                                  double mid_left, const TrunkLandmarkOptions& options);

}  // namespace mvcap
