#pragma once
/// Per-camera colour correction (gain and offset per channel) by least squares from the same
/// surface points seen by several cameras.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "texture/camera_view.h"

namespace mvcap {

/// One surface point seen by several cameras: (camera, BGR colour, weight) per sighting.
struct Correspondence {
  std::vector<int> camera;
  std::vector<Eigen::Vector3f> bgr;
  std::vector<float> weight;
};

struct ColourCorrectionOptions {
  int iterations = 8;  ///< alternations between point colours and camera corrections
  /// Ridge pulling every gain towards 1 and offset towards 0 (per sighting-weight unit): keeps
  /// cameras with few shared points where they are.
  double prior_weight = 1e-3;
  /// Sightings farther than this (grey levels) from the point's consensus lose weight as
  /// 1 / (1 + (r / robust_scale)^2) (occlusion errors, specularities).
  double robust_scale = 15.0;
  void Check() const;
};

struct ColourCorrectionSummary {
  int points = 0;         ///< correspondences used (seen by >= 2 cameras)
  double rms_before = 0;  ///< weighted RMS deviation from the consensus, grey levels
  double rms_after = 0;
  std::string BriefReport() const;
};

/// Estimates a gain and offset per channel for each of `num_cameras` cameras minimising
/// sum_w |gain_c * x + offset_c - m_p|^2 over sightings, m_p the point's (unknown) true colour.
/// The gauge is fixed by the mean gain 1 and mean offset 0 over the cameras. Cameras with no
/// shared point keep the identity. Throws std::invalid_argument on a camera index out of range.
std::vector<ColourCorrection> EstimateColourCorrection(const std::vector<Correspondence>& points,
                                                       int num_cameras,
                                                       const ColourCorrectionOptions& options,
                                                       ColourCorrectionSummary* summary);

}  // namespace mvcap
