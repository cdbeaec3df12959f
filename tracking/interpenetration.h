#pragma once
/// A prior that keeps the arms out of the torso.
///
/// Silhouettes cannot see an arm that lies in front of or behind the torso in most views: the
/// inside term is satisfied wherever the arm projects into the body's silhouette, so an arm
/// swinging close to the body can sink into the torso and stay there (the fit then folds the
/// forearm across the chest). A real arm cannot be inside the chest. The prior models the torso
/// as a tube of radius `torso_radius_m` around the polyline pelvis - spine - chest - neck and
/// each arm as probe points (mid upper arm, elbow, mid forearm, wrist, hand) of radius
/// `arm_radius_m`; a probe closer to the torso axis than the sum of the radii costs
/// weight * (overlap in metres)^2.

#include <Eigen/Core>
#include <vector>

#include "deform/skinned_mesh.h"

namespace mvcap {

/// Jacobian of one point with respect to the active pose parameters: 3 x A.
using PointJacobian = Eigen::Matrix<double, 3, Eigen::Dynamic>;

struct InterpenetrationModel {
  double torso_half_width_m = 0;  ///< left-right inner half-width of the torso
  double torso_half_depth_m = 0;  ///< front-back inner half-depth of the torso
  double arm_radius_m = 0;        ///< inner radius of the forearm around its axis
  /// Probes: each a weighted sum of standard joints (joint index, coefficient).
  std::vector<std::vector<std::pair<int, double>>> probes;
  std::vector<int> torso_axis;  ///< standard joints along the torso's axis, bottom to top
  int left_shoulder = -1, right_shoulder = -1;  ///< give the torso's left-right axis

  /// Sizes from the template's rest surface: the `percentile` (0..1) of the left-right offsets
  /// from the torso axis of the vertices labelled spine or chest that lie within 25 degrees of
  /// the left-right axis (the half-width), of the front-back offsets of those within 25 degrees
  /// of the front-back axis (the half-depth), and of the distances of the vertices labelled
  /// left or right elbow (the forearms) to the elbow-wrist segment; a low percentile is the
  /// tube that fits inside the body. Throws std::invalid_argument when `body` is not a standard
  /// skeleton or has no such vertices.
  static InterpenetrationModel FromTemplate(const SkinnedMesh& body, double percentile = 0.1);

  /// Cost of `joints` (posed standard joints, world #J x 3, metres):
  /// weight * sum over probes of overlap^2, overlap = (1 - the probe's elliptic radius in the
  /// grown tube) * grown half-depth when positive. With `djoints` (one 3 x A Jacobian per joint),
  /// adds the Gauss-Newton normal equations of the term to `H` (A x A, lower and upper) and `g`
  /// (A; gradient / 2); the tube's left-right axis is held fixed in the derivative (it follows
  /// the shoulders, which the probes' own Jacobians move little).
  /// Per probe (in `probes` order): its overlap in metres (0 when outside the grown tube) and,
  /// when `djoints` is given (one 3 x A Jacobian per joint), d overlap / d theta (1 x A; zero
  /// where there is no overlap); `rows` is left empty without `djoints`. The tube's left-right
  /// axis is held fixed in the derivative, as in Evaluate().
  void ProbeOverlaps(const Eigen::MatrixX3d& joints, const std::vector<PointJacobian>* djoints,
                     std::vector<double>* overlaps, std::vector<Eigen::RowVectorXd>* rows) const;

  double Evaluate(const Eigen::MatrixX3d& joints, const std::vector<PointJacobian>* djoints,
                  double weight, Eigen::MatrixXd* H, Eigen::VectorXd* g) const;
};

}  // namespace mvcap
