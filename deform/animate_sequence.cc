#include "deform/animate_sequence.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mvcap {
namespace {

// The template markers of one frame (K x 3); false with the first missing one in *missing.
bool FrameMarkers(const Eigen::MatrixX3d& frame, const std::vector<int>& template_vertices,
                  Eigen::MatrixX3d* T, int* missing) {
  const int K = static_cast<int>(template_vertices.size());
  T->resize(K, 3);
  for (int k = 0; k < K; ++k) {
    T->row(k) = frame.row(template_vertices[k]);
    if (!T->row(k).allFinite()) {
      *missing = k;
      return false;
    }
  }
  return true;
}

void AddFrameFigures(const GuidedDeformation::FrameSummary& fs, AnimationReport* report) {
  report->volume_change.push_back(fs.volume_change);
  report->edge_distortion.push_back(fs.edge_distortion);
  report->flipped_per_frame.push_back(fs.flipped_triangles);
  report->volume_change_max = std::max(report->volume_change_max, std::abs(fs.volume_change));
  report->volume_change_max_before_correction = std::max(
      report->volume_change_max_before_correction, std::abs(fs.volume_change_before_correction));
  report->flipped_triangles += fs.flipped_triangles;
  report->repaired_triangles += fs.repaired_triangles;
  report->rereferenced_frames += fs.rereferenced;
}

}  // namespace

bool AnimateSequence(
    const AnimateSequenceInput& input, GuidedDeformation* deformation,
    std::vector<Eigen::MatrixX3d>* outputs, AnimationReport* report,
    const std::function<void(size_t, const GuidedDeformation::FrameSummary&)>& on_frame,
    std::string* error) {
  if (!input.frames || !input.source_frames || !input.template_vertices || !deformation ||
      !outputs || !report)
    throw std::invalid_argument("AnimateSequence: null input");
  if (input.source_frames->size() != input.frames->size())
    throw std::invalid_argument("AnimateSequence: one source frame number per frame");
  if (static_cast<int>(input.template_vertices->size()) != deformation->num_markers())
    throw std::invalid_argument("AnimateSequence: one template vertex per marker");
  deformation->Reset();
  outputs->clear();
  std::vector<double> times_ms;
  for (size_t i = 0; i < input.frames->size(); ++i) {
    const Eigen::MatrixX3d& frame = (*input.frames)[i];
    const std::string where =
        input.description + ": frame " + std::to_string((*input.source_frames)[i]) + ": ";
    Eigen::MatrixX3d T;
    int missing = -1;
    if (!FrameMarkers(frame, *input.template_vertices, &T, &missing)) {
      *error = where + "marker " + std::to_string(missing) + " (template point " +
               std::to_string((*input.template_vertices)[missing]) + ") is missing";
      return false;
    }
    Eigen::MatrixX3d V;
    GuidedDeformation::FrameSummary fs;
    std::string solve_error;
    const bool solved =
        input.surface_rotations
            ? deformation->Solve(T, input.surface_rotations->Compute(frame), &V, &fs, &solve_error)
            : deformation->Solve(T, &V, &fs, &solve_error);
    if (!solved) {
      *error = where + solve_error;
      return false;
    }
    outputs->push_back(std::move(V));
    times_ms.push_back(fs.solve_ms);
    AddFrameFigures(fs, report);
    if (on_frame) on_frame(i, fs);
  }
  report->frames = static_cast<int>(outputs->size());
  report->per_frame_ms = Median(times_ms);
  report->source_frames = *input.source_frames;
  return true;
}

}  // namespace mvcap
