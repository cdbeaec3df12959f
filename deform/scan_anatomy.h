#pragma once
/// A human scan's up, front and left axes and its length unit, found from its anatomy: the
/// body is mirror-symmetric about its sagittal plane (left-right axis), the feet end of the
/// height axis has two legs apart and flat soles, the toes point forward of the shins. Principal
/// axes only propose the front-back axis (the thinnest one). Used to register a scan that was
/// not modelled for the skeleton driving it (de Aguiar et al. 2007, Sect. 3.2: rough alignment).

#include <Eigen/Core>
#include <string>

#include "deform/mesh_io.h"

namespace mvcap {

struct ScanAnatomyOptions {
  int samples = 3000;  ///< area-weighted surface samples
  unsigned seed = 7;   ///< of the sampling
  /// Refuse below these confidences (each is a ratio of a wrong hypothesis' score to the
  /// chosen one's, or an asymmetry in [0, 1]; see ScanAnatomy).
  double min_symmetry_contrast = 1.3;
  double min_up_contrast = 1.5;
  double min_front_asymmetry = 0.15;
  /// A given axis further than this from the anatomical one (when that one is confident)
  /// contradicts the anatomy and is refused.
  double max_given_axis_error_deg = 30.0;
  /// Axes given by the user (scan coordinates; zero: find from the anatomy).
  Eigen::Vector3d given_up = Eigen::Vector3d::Zero();
  Eigen::Vector3d given_front = Eigen::Vector3d::Zero();
  /// Length unit of the scan: "" (from its height: the unit making it closest to 1.7 m), or
  /// one of m, dm, cm, mm, in.
  std::string units;
  /// Throws std::invalid_argument on samples < 100, non-positive thresholds or an unknown unit.
  void Check() const;
};

struct ScanAnatomy {
  Eigen::Vector3d up, front, left;  ///< unit vectors in scan coordinates, left = up x front
  Eigen::Vector3d floor_point;      ///< scan coordinates: the centroid dropped to the lowest level
  double height = 0.0;              ///< extent along up, scan units
  double metres_per_unit = 1.0;
  std::string units;         ///< "m", "dm", "cm", "mm" or "in"
  std::string units_reason;  ///< one phrase for the log
  /// Mirror cost about the front-back plane over the cost about the sagittal (left-right) plane.
  double symmetry_contrast = 0.0;
  /// Feet-end score ratio of the chosen up end over the other end (lateral spread x sole area).
  double up_contrast = 0.0;
  /// (toes ahead - heels behind) / (sum), relative to the shins: > 0 for the chosen front.
  double front_asymmetry = 0.0;
  bool up_given = false, front_given = false;
  std::string BriefReport() const;
};

/// "+x", "-y", "z" (= "+z"), case-insensitive, into a unit vector. False with a message else.
bool ParseAxis(const std::string& text, Eigen::Vector3d* axis, std::string* error);

/// Names a direction in scan coordinates for a log ("+y", "-z", or "(0.71, 0.00, 0.71)").
std::string AxisName(const Eigen::Vector3d& v);

/// Finds up, front and left of a standing human scan (T-pose, A-pose, arms down; any rotation,
/// any of the units above). With given axes, the anatomy checks them: a given axis that a
/// confident anatomy contradicts is refused; one the anatomy cannot decide is used. Returns
/// false with one line (suggesting --scan-up / --scan-front) when the anatomy is ambiguous and
/// no axis is given, or an axis is contradicted.
bool FindScanAnatomy(const TriMesh& scan, const ScanAnatomyOptions& options, ScanAnatomy* out,
                     std::string* error);

}  // namespace mvcap
