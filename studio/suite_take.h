#pragma once
/// Takes of the tracking development suite rendered by the synthetic studio: a generated body
/// of chosen proportions driven by a CMU BVH (studio/bvh_retarget.h), 8 cameras, a textured
/// floor with the body's cast shadow, clean plates and exact masks. The layout is the one
/// bench/tracking_suite reads (../shared/data/README.md, video/blender_dev):
///   rig.yaml, camNN.avi + take.json + timestamps/, background/camNN.png,
///   masks/camNN/NNNNNN.png (0/255, exactly the pixels whose centre the body covers),
///   gt/joints.csv (frame,joint,x,y,z: standard joint names, world metres),
///   gt/joint_map.csv (every standard name onto itself), gt/frames.csv (frame,time_s,bvh_frame),
///   gt/setup.json (motion, window, body parameters, lighting, retarget figures),
///   contact_sheet.png (every camera at the middle frame with the mask's outline in green).

#include <cstdint>
#include <string>

#include "render/scene.h"
#include "studio/body_generator.h"
#include "studio/bvh_retarget.h"
#include "studio/makehuman_body.h"
#include "studio/ring_rig.h"

namespace mvcap {

struct SuiteTakeSpec {
  std::string bvh_path;
  int first_bvh_frame = -1;  ///< first BVH frame of the take; -1 = the fastest window
  int frames = 50;           ///< frames of the take, 2..10000
  int bvh_step = 4;          ///< take every step-th BVH frame (120 Hz / 4 = 30 fps)
  BodyParams body;
  /// When set, the body is the MakeHuman body read from this folder (studio/makehuman_body.h)
  /// instead of one generated from `body`.
  std::string makehuman_dir;
  RingRigOptions rig;  ///< 8 cameras, 640x480 by default
  SceneRenderer::Options scene = ShadowedScene(7);
  BvhRetargetOptions retarget;
  uint64_t seed = 1;  ///< sensor noise
  int threads = 2;    ///< rendering threads (the output does not depend on it)

  /// Throws std::invalid_argument naming the first invalid field.
  void Check() const;
  /// The studio's scene with a long cast shadow: the shadow lamp 2.6 m off the stage's axis at
  /// 3.9 m (a head's shadow falls about 2 m from the feet), 72% of the floor's light removed in
  /// its core (a sun's shadow lit by the sky; at 55% the tracker's silhouettes lost under 1.2%
  /// to it, where Blender's sun shadows cost them 12-17%), a 2 cm penumbra; the main
  /// directional light from the lamp's side; the floor's planks seeded by `floor_seed`.
  static SceneRenderer::Options ShadowedScene(uint64_t floor_seed);
};

struct SuiteTakeReport {
  int frames = 0;
  double fps = 0;
  int first_bvh_frame = 0;
  BvhRetargetSummary retarget;
  double median_lowest_vertex_m = 0;  ///< per frame lowest body point above the floor, median
  double seconds = 0;                 ///< wall clock
  std::string BriefReport() const;
};

/// Renders one suite take into `out_dir` (layout above): written in a sibling temporary folder
/// and renamed into place at the end, so out_dir exists only complete. Refuses an existing
/// out_dir. The body is placed so that its lowest point over the take touches the floor.
/// Returns false with a one-line message naming the file on failure (unreadable BVH, a BVH
/// without the standard joints, I/O).
bool WriteSuiteTake(const SuiteTakeSpec& spec, const std::string& out_dir, SuiteTakeReport* report,
                    std::string* error);

}  // namespace mvcap
