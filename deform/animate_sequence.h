#pragma once
/// The per-frame loop of `mvcap animate`: a precomputed GuidedDeformation driven through a
/// moving template's frames, its outputs and the figures of report.json.

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "deform/animation_io.h"
#include "deform/guided_deformation.h"
#include "deform/template_rotations.h"

namespace mvcap {

struct AnimateSequenceInput {
  /// The template per frame, each #T x 3 in the scan's frame (the Precompute reference's frame).
  const std::vector<Eigen::MatrixX3d>* frames = nullptr;
  /// Per frame its source frame number (for messages and the report), as many as frames.
  const std::vector<int>* source_frames = nullptr;
  /// Per marker (K, the order of Precompute) its template vertex or point index.
  const std::vector<int>* template_vertices = nullptr;
  /// Marker rotations from the template surface (precomputed on the same template vertices),
  /// or null for rotations fitted to the marker tree (GuidedDeformation's own step 1).
  const TemplateMarkerRotations* surface_rotations = nullptr;
  std::string description;  ///< the motion's name in messages ("walk.bvh")
};

/// Solves every frame in order (Reset first, so the quaternion signs and re-referencing follow
/// this sequence): V per frame into *outputs (#V x 3 each), and into *report the per-frame
/// volume change, edge distortion and flips, their totals and maxima, the re-referenced frames,
/// the median solve time, the frame count and the source frames (the other fields untouched).
/// on_frame (may be empty) is called after each frame with its index and summary. Returns false
/// with one line naming the motion and the source frame when a marker's template point is not
/// finite there (a TRC marker missing) or the solve fails; *outputs then holds the frames before.
/// Throws std::invalid_argument on null inputs or mismatched sizes.
bool AnimateSequence(
    const AnimateSequenceInput& input, GuidedDeformation* deformation,
    std::vector<Eigen::MatrixX3d>* outputs, AnimationReport* report,
    const std::function<void(size_t, const GuidedDeformation::FrameSummary&)>& on_frame,
    std::string* error);

}  // namespace mvcap
