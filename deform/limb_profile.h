#pragma once
/// Cross-sections of a limb along a polyline through it (its bones as first placed): the
/// section centre and mean radius of the limb's surface per slice, and the joint centres read
/// from them (an elbow or knee where the limb narrows between two bulges, a wrist or ankle
/// where it narrows before the hand or foot widens). Used to give each bone of a skeleton the
/// scan's own length (deform/bvh_registration.h).

#include <Eigen/Core>
#include <vector>

namespace mvcap {

struct LimbProfileOptions {
  double slice_m = 0.012;    ///< slice thickness along the limb, metres
  int min_samples = 6;       ///< a slice with fewer surface samples has no section
  int smoothing_slices = 1;  ///< radius smoothed over this many slices to each side
  /// Throws std::invalid_argument on a non-positive slice, min_samples < 3 or negative smoothing.
  void Check() const;
};

/// The limb's sections: slice k spans arc length [k, k+1) * slice_m from the polyline's start.
struct LimbProfile {
  double slice_m = 0.0;
  double length_m = 0.0;                ///< the polyline's arc length
  std::vector<int> count;               ///< samples per slice
  std::vector<Eigen::Vector3d> centre;  ///< centroid of the slice's samples (world)
  std::vector<double> radius_m;         ///< mean sample distance from the centroid, smoothed
  /// Arc length of slice k's middle.
  double ArcLength(int k) const { return (k + 0.5) * slice_m; }
  /// Slice at arc length s, clamped to the profile.
  int SliceAt(double s_m) const;
};

/// Sections of the surface samples `points` (#P x 3, world metres: only the limb's own, e.g.
/// those closest to its bones) along `polyline` (>= 2 points, world metres): each sample falls
/// into the slice of its closest point's arc length; samples beyond the ends are left out.
LimbProfile ComputeLimbProfile(const Eigen::MatrixX3d& points,
                               const std::vector<Eigen::Vector3d>& polyline,
                               const LimbProfileOptions& options);

/// The slice of least radius with its middle in [lo_m, hi_m] of arc length, among slices with
/// a section (count >= min_samples); -1 when there is none. With `local_minimum`, only slices
/// whose radius is no larger than both neighbours' count (a narrowing between two wider parts),
/// falling back to the least radius when the range has no such slice.
int NarrowestSlice(const LimbProfile& profile, double lo_m, double hi_m, int min_samples,
                   bool local_minimum);

/// Where the upper part's taper ends: the first slice in [lo_m, hi_m] (from the root's side)
/// whose radius is within `tolerance` (a fraction) of the least radius there; -1 when the
/// range has no section.
int TaperEndSlice(const LimbProfile& profile, double lo_m, double hi_m, int min_samples,
                  double tolerance);

/// The first slice after `from` (towards the limb's end) whose radius exceeds the radius at
/// `from` by `widening` (a ratio > 1: where the hand or the foot begins), or -1.
int WideningSlice(const LimbProfile& profile, int from, double widening, int min_samples);

/// A line through section centres: a point on it and its unit direction (towards the limb's end).
struct AxisLine {
  Eigen::Vector3d point = Eigen::Vector3d::Zero(), direction = Eigen::Vector3d::UnitX();
  /// The point of the line closest to p.
  Eigen::Vector3d Closest(const Eigen::Vector3d& p) const {
    return point + (p - point).dot(direction) * direction;
  }
};

/// Count-weighted least-squares line through the section centres of slices [a, b] (clamped to
/// the profile), directed from a towards b; the weighted squared residual in *cost. False with
/// fewer than two sections.
bool FitAxisLine(const LimbProfile& profile, int a, int b, int min_samples, AxisLine* line,
                 double* cost);

/// The limb's centreline between slices [first, last] as two straight lines (the upper and the
/// lower bone) split at the slice in [split_lo, split_hi] that fits best (least count-weighted
/// squared distance of the section centres to their line): the bend of an elbow or knee.
/// False when there are too few sections. *bend_deg is the angle between the lines.
bool FitBentAxis(const LimbProfile& profile, int first, int last, int split_lo, int split_hi,
                 int min_samples, AxisLine* upper, AxisLine* lower, int* split, double* bend_deg);

/// The midpoint of the shortest segment between two lines (their intersection when they meet).
Eigen::Vector3d NearestPointOfLines(const AxisLine& a, const AxisLine& b);

}  // namespace mvcap
