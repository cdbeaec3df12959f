#pragma once
/// The tracking stage over a take folder: background models, silhouettes, per-frame pose fit,
/// and the outputs (joints.csv, motion.bvh, template_mesh/NNNNNN.ply, report.json, overlays).

#include <optional>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/take.h"
#include "deform/skinned_mesh.h"
#include "tracking/hull_consistency.h"
#include "tracking/pose_tracker.h"
#include "tracking/shape_adaptation.h"
#include "tracking/silhouette.h"
#include "tracking/stable_background.h"
#include "tracking/surface_refinement.h"
#include "tracking/track_io.h"

namespace mvcap {

/// Silhouette options for decoded video (chroma-subsampled): the defaults, whose boundary
/// refinement weighs luminance above the smeared chroma (no final erosion).
SilhouetteOptions VideoSilhouetteOptions();

struct TakeTrackOptions {
  SilhouetteOptions silhouettes = VideoSilhouetteOptions();
  TrackerOptions tracker;
  /// Cameras used for fitting, by name; empty = every rig camera the take has. Cameras of the
  /// take left out are still measured (held-out IoU) when `measure_held_out`.
  std::vector<std::string> cameras;
  bool measure_held_out = true;
  /// Frames sampled over the take for the temporal-median background of a camera without a
  /// clean plate.
  int median_frames = 25;
  /// Background of a camera without a clean plate: the temporal median (median_frames), or the
  /// most stable run of samples (tracking/stable_background.h), which a performer standing still
  /// does not stay in.
  enum class Background { kMedian, kStable };
  Background background = Background::kMedian;
  StableBackgroundOptions stable;
  /// Cut the fitted cameras' silhouettes to the hull of the other views before the fit
  /// (tracking/hull_consistency.h); the box from the first frame whose views agree (hull_box).
  bool hull_cut = false;
  HullConsistencyOptions hull;  ///< hull.keep is replaced by `silhouettes`
  HullBoxOptions hull_box;
  /// hull_cut with this box (world, m) from the first frame on instead of FindHullBox's: the box
  /// an earlier part of the same take found (a chained track chunk continuing its predecessor),
  /// so the parts cut as one run would. With hull_cut the box used and the frame that found it
  /// are written to OUT/hull_box.json ({"found": false} when no frame's views agreed).
  std::optional<Eigen::AlignedBox3d> given_hull_box;
  int given_hull_box_frame =
      -1;  ///< the frame that found given_hull_box (carried on to hull_box.json)
  int first_frame = 0;
  int max_frames = -1;         ///< -1 = to the end of the take
  bool write_meshes = true;    ///< template_mesh/NNNNNN.ply
  bool write_overlays = true;  ///< overlay/<camera>.avi (model outline over the input)
  bool write_masks = false;    ///< silhouettes/<camera>.avi
  /// Backward pass after the forward track: every span of suspect frames (re-initialized or
  /// recovered, or whose weakest fitted camera's IoU lies `suspect_iou_drop` below the take's
  /// median of that figure) that a good frame follows is tracked again backwards from that
  /// frame's pose; each frame keeps the fit with the higher mean IoU. The silhouettes of the
  /// take stay in memory (PNG) until the outputs are written.
  bool backward_pass = true;
  double suspect_iou_drop = 0.05;
  /// Also suspect: up to this many frames before a frame whose arm the tracker refitted
  /// (TrackerOptions::hidden_arm_share), back to the previous refit.
  int arm_refit_lookback = 15;
  /// Also suspect: the take's first frames (the initialization has no earlier frame to be judged
  /// against); re-tracked backwards from the frame after them, each kept where it fits better.
  int initial_backward_frames = 10;
  /// Adapt the template's per-segment shape to the performer before tracking: the first
  /// `shape_frames` frames, `shape_frame_step` apart from first_frame, are tracked with the
  /// template, AdaptShape fits the shape (and re-fits those poses), the adapted body is written
  /// as template_adapted.ply / template_adapted.json and the whole take is then tracked with it.
  bool adapt_shape = true;
  int shape_frames = 6;
  int shape_frame_step = 2;
  ShapeAdaptOptions shape;
  /// With adapt_shape: after the segment shape, the surface itself is fitted on the same frames
  /// (RefineSurface: vertex offsets along the normals from the silhouettes' outlines).
  bool refine_surface = true;
  SurfaceRefineOptions surface;
  /// Continue a track instead of starting one: the tracker starts in this state (the state another
  /// run had after frame first_frame - 1, tracking/tracker_state_io.h) instead of initializing,
  /// and the first frames are not re-tracked as an initialization (initial_backward_frames is
  /// not applied). Needs adapt_shape off (the body is the one that state was tracked with).
  std::optional<TrackerState> initial_state;
  /// With initial_state: the forward-pass confidences of the frames the earlier runs tracked
  /// (TrackContinuation::confidences), joined to this run's own when the backward pass takes the
  /// median confidence, so each run of a chained take judges its frames against the take so far.
  std::vector<double> earlier_confidences;
  /// When >= first_frame: the forward pass's state after this frame is written to
  /// tracker_state.json (tracking/tracker_state_io.h), for a run that continues from there,
  /// with earlier_confidences and this run's forward-pass confidences up to that frame.
  int save_state_after_frame = -1;

  void Check() const;
};

/// Builds one background model per camera of the take: its clean plate, or the temporal median
/// of `median_frames` frames spread over the take. False + one line naming the camera on a
/// decode failure.
bool BuildBackgrounds(const Take& take, int median_frames, std::vector<BackgroundModel>* models,
                      std::string* error);

/// Tracks a take: `rig` must hold every camera named in options.cameras (and the take must have
/// it); `body` is the template. Writes into `out_dir` (created): joints.csv, motion.bvh
/// (frame time 1 / the take's fps), template_mesh/NNNNNN.ply, report.json, overlay videos.
/// With options.adapt_shape also template_adapted.ply/.json, the body every output then uses
/// (the first report note carries the shape). `report` (optional) receives what report.json
/// holds (per frame also `confidence`, the weakest fitted camera's IoU, and `state`: tracked,
/// initialized, reinitialized, recovered, backward). Every frame is fitted before any per-frame
/// output is written. Returns false with one line naming the camera, frame or file on failure;
/// outputs written before the failure stay.
bool TrackTake(const Take& take, const Rig& rig, const SkinnedMesh& template_body,
               const TakeTrackOptions& options, const std::string& out_dir, TrackReport* report,
               std::string* error);

/// Per camera: the silhouette statistics summed over a take.
struct SilhouetteTakeStats {
  std::string camera;
  std::string background;  ///< "plate" or "median"
  int frames = 0, empty_frames = 0;
  double mean_noise_sigma = 0, mean_threshold = 0, mean_silhouette_px = 0;
  double mean_components = 0;
};

/// The `mvcap silhouettes` stage: writes silhouettes/<camera>.avi (lossless mask videos,
/// 255 inside) and silhouettes/stats.json into `out_dir`. False + one line on failure.
bool ExtractTakeSilhouettes(const Take& take, const SilhouetteOptions& options, int median_frames,
                            const std::string& out_dir, std::vector<SilhouetteTakeStats>* stats,
                            std::string* error);

/// Same, with the take's calibration: every take camera's rig camera (by name, same image size)
/// takes part in the multi-view floor test (SilhouetteOptions::floor_shadow); `rig` null = every
/// camera on its own. False + "<camera>: ..." when a camera is not in the rig.
bool ExtractTakeSilhouettes(const Take& take, const Rig* rig, const SilhouetteOptions& options,
                            int median_frames, const std::string& out_dir,
                            std::vector<SilhouetteTakeStats>* stats, std::string* error);

/// The rig camera of every take camera, in the take's order. False + "<camera>: ..." when one
/// is not in the rig or its image size differs from the video's.
bool TakeCamerasInRig(const Take& take, const Rig& rig, std::vector<Camera>* cameras,
                      std::string* error);

}  // namespace mvcap
