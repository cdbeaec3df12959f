#pragma once
/// Registration of TRC marker trajectories (deform/trc.h) and a scan that was not made for
/// them: both are turned into one world (z up, metres, the body's front +y). The scan's axes
/// come from its anatomy (deform/scan_anatomy.h); the markers' from their anatomical names: the
/// pelvis' left and right anterior and posterior iliac spines (ASIS/PSIS, Vicon's LASI/RASI/
/// LPSI/RPSI) give left and front, the thorax markers (C7, T1, sternum, clavicle) above them
/// check up. The markers' placement on the scan is then a rigid closest-point fit of the pelvis
/// and thorax markers to the scan's surface (de Aguiar et al. 2007, Sect. 3.2: rough alignment,
/// then closest points). Scale is not fitted: the TRC's units are metres after reading and the
/// scan's come from its height; without markers on the feet the TRC cannot confirm the body's
/// height, and the summary says so.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "deform/alignment.h"
#include "deform/mesh_io.h"
#include "deform/scan_anatomy.h"
#include "deform/trc.h"

namespace mvcap {

struct TrcRegistrationOptions {
  int icp_iterations = 40;  ///< closest-point iterations of the rigid fit
  /// A marker farther than this from the scan's surface after the fit (metres) is not on the
  /// body as scanned (a prop's marker, or a limb posed differently) and gets no scan partner.
  double max_surface_distance_m = 0.06;
  /// Throws std::invalid_argument on icp_iterations < 1 or a non-positive distance.
  void Check() const;
};

/// Roles of TRC markers read from their names (case-insensitive; a side as a leading L/R or a
/// trailing l/r, "_l"/"_r"): the four pelvis markers, the thorax markers and the foot markers.
struct TrcMarkerRoles {
  int asis[2] = {-1, -1}, psis[2] = {-1, -1};  ///< [0] left, [1] right; -1 when absent
  std::vector<int> thorax;                     ///< C7, T1-T12, sternum/xiphoid, clavicle markers
  std::vector<int> feet;                       ///< heel, toe, ankle (malleolus), metatarsal markers
};

/// The roles of `names` (a TRC's marker names).
TrcMarkerRoles FindTrcMarkerRoles(const std::vector<std::string>& names);

struct TrcRegistrationSummary {
  int pelvis_markers = 0, thorax_markers = 0, feet_markers = 0;
  int fitted_markers = 0;      ///< markers used by the rigid fit (pelvis and thorax, present)
  double fit_rms_m = 0.0;      ///< their RMS distance to the scan's surface after the fit
  double initial_rms_m = 0.0;  ///< the same before the closest-point iterations
  int iterations = 0;
  /// Markers farther than max_surface_distance_m from the scan in the reference frame (names).
  std::vector<std::string> off_surface;
  std::string BriefReport() const;
};

struct RegisteredTrc {
  Similarity3d world_from_trc;   ///< TRC metres (file axes) -> world metres
  Similarity3d world_from_scan;  ///< scan coordinates -> world metres
  std::vector<char> on_surface;  ///< per marker: within max_surface_distance_m at the reference
};

/// Registers the markers of `data`'s frame `reference_frame` with `scan` (its anatomy from
/// FindScanAnatomy). Returns false with one line when the reference frame is out of range, the
/// names give no left and right pelvis markers (both ASIS, or both PSIS, or one of each per
/// side), there are no thorax markers, or the thorax lies below the pelvis (mirrored names).
bool RegisterTrcToScan(const TrcData& data, int reference_frame, const TriMesh& scan,
                       const ScanAnatomy& anatomy, const TrcRegistrationOptions& options,
                       RegisteredTrc* out, TrcRegistrationSummary* summary, std::string* error);

}  // namespace mvcap
