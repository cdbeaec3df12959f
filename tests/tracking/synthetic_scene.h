#pragma once
// A seeded synthetic performance for the tracking tests: the studio's template body, the ring
// rig, a motion inside the tracker's pose space, and exact silhouettes from the rasterizer.

#include <Eigen/Core>
#include <cmath>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "calibration/rig.h"
#include "deform/skinned_mesh.h"
#include "render/rasterizer.h"
#include "studio/body_generator.h"
#include "studio/ring_rig.h"
#include "tracking/pose_space.h"

namespace mvcap::testing {

inline const SkinnedMesh& TemplateBody() {
  static const SkinnedMesh body = GenerateBody(BodyParams::Template());
  return body;
}

inline Rig TestRig() { return MakeRingRig(RingRigOptions()); }

/// Ground-truth parameters at frame f (25 fps): walking on the spot while drifting and turning,
/// arms swinging, elbows and knees bending.
inline Eigen::VectorXd MotionParams(const PoseSpace& space, int f, double heading0 = 0.3) {
  Eigen::VectorXd p = space.Zero();
  const double t = f / 25.0;
  const double ph = 2 * M_PI * 1.0 * t;  // 1 Hz gait
  auto set = [&](const char* name, double v) {
    const int i = space.Find(name);
    if (i >= 0) p[i] = v;
  };
  set("root_tx", 0.3 * t - 0.1);
  set("root_ty", 0.15 * t);
  set("root_tz", -0.02 + 0.015 * std::cos(2 * ph));
  set("root_rz", heading0 + 0.5 * t);
  set("spine_flex", 0.08 + 0.05 * std::sin(ph));
  set("chest_twist", 0.1 * std::sin(ph));
  set("neck_flex", 0.1 * std::sin(0.5 * ph));
  set("left_shoulder_flex", 0.5 * std::sin(ph));
  set("right_shoulder_flex", -0.5 * std::sin(ph));
  set("left_shoulder_swing", 0.15 * std::sin(0.7 * ph));
  set("left_elbow_flex", 0.6 + 0.4 * std::sin(ph + 0.5));
  set("right_elbow_flex", 0.6 - 0.4 * std::sin(ph + 0.5));
  set("left_hip_flex", -0.45 * std::sin(ph));
  set("right_hip_flex", 0.45 * std::sin(ph));
  set("left_knee_flex", 0.35 + 0.35 * std::sin(ph + 1.2));
  set("right_knee_flex", 0.35 - 0.35 * std::sin(ph + 1.2));
  set("left_ankle_flex", 0.15 * std::sin(ph));
  set("right_ankle_flex", -0.15 * std::sin(ph));
  return space.Clamp(p);
}

/// Exact silhouettes (CV_8U 0/255) of the body in a pose in every camera of the rig.
inline std::vector<cv::Mat> RenderSilhouettes(const Rig& rig, const SkinnedMesh& body,
                                              const Pose& pose) {
  const Eigen::MatrixX3d V = SkinVertices(body, pose);
  std::vector<cv::Mat> masks(rig.cameras.size());
  for (size_t c = 0; c < rig.cameras.size(); ++c)
    RasterizeSilhouette(rig.cameras[c], V, body.mesh.F, RasterOptions(), &masks[c]);
  return masks;
}

}  // namespace mvcap::testing
