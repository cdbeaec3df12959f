#pragma once
/// The synthetic studio's camera rig: N cameras on a ring around the capture volume.

#include <cstdint>

#include "calibration/rig.h"

namespace mvcap {

struct RingRigOptions {
  int num_cameras = 8;
  int image_width = 640;      ///< pixels
  int image_height = 480;     ///< pixels
  double radius_m = 4.0;      ///< horizontal distance of the camera centres from the z axis
  double min_height_m = 0.9;  ///< camera heights alternate between min and max
  double max_height_m = 2.4;
  double look_at_height_m = 0.95;  ///< every camera looks at (0, 0, look_at_height_m)
  /// Nominal focal length in pixels; each camera gets it times a seeded factor in
  /// [1 - focal_spread, 1 + focal_spread].
  double focal_px = 560.0;
  double focal_spread = 0.06;
  double principal_offset_px = 10.0;  ///< max |cx - w/2|, |cy - h/2|
  double max_k1 = 0.22;  ///< k1 in [-max_k1, -0.3 max_k1] (barrel), k2, p1, p2, k3 small
  uint64_t seed = 1;

  void Check() const;
};

/// A deterministic ring rig: camera i at azimuth 2 pi i / N (cam00 on +y, looking towards the
/// performer's front), named cam00, cam01, ..., with 5 distortion coefficients each and a small
/// seeded roll. Cameras face each other across the ring.
Rig MakeRingRig(const RingRigOptions& options);

/// cam_from_world for a camera at `center_in_world` looking at `target_in_world` with the
/// image's up direction as close to world +z as possible, then rolled by `roll_rad` about the
/// optical axis.
Rigid3d LookAt(const Eigen::Vector3d& center_in_world, const Eigen::Vector3d& target_in_world,
               double roll_rad = 0.0);

}  // namespace mvcap
