#pragma once
/// Interactive marker placement (de Aguiar et al. 2007, Sect. 3.2): the template (aligned into
/// the scan's frame, as `mvcap animate` does) and the scan side by side, the automatic markers
/// as pairs; each edit (add, move, delete) re-runs deform/'s GuidedDeformation on the edited
/// marker set and solves the current frame of the tracked template sequence. A new pair proposes
/// the scan vertex closest to the clicked template vertex (deform/markers.h). Saves markers.json
/// for `mvcap animate --markers`.
///
/// Cost of an edit: the marker set enters the constraint matrix and the harmonic basis. An edit
/// is a low-rank update against the factors of the last full precompute
/// (GuidedDeformation::EditMarkers: a few column solves and a small dense system, then one
/// frame solve); after more than Options::max_edited_vertices changed vertices the next edit
/// precomputes again and becomes the new base. State()'s "last_edit" says which it was and how
/// long each part took.

#include <Eigen/Core>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "deform/guided_deformation.h"
#include "deform/markers.h"

namespace mvcap {

struct MarkerEditorInputs {
  std::string scan;           ///< scan mesh (PLY/OBJ), world metres
  std::string template_skin;  ///< skinned template sidecar (.json next to its .ply)
  std::string template_seq;   ///< tracked template_mesh/ folder (NNNNNN.ply)
  std::string markers;        ///< markers.json to start from ("": the default set)
  std::string save_path;      ///< where Save() writes markers.json
};

class MarkerEditor {
 public:
  /// Loads the inputs, aligns the template to the scan (PCA, deform/alignment.h), proposes the
  /// default markers unless `inputs.markers` is given, and solves frame 0. Returns nullptr with
  /// one line naming the file on failure.
  static std::unique_ptr<MarkerEditor> Open(const MarkerEditorInputs& inputs, std::string* error);

  /// {"markers": [{template, scan, weight}], "frames": [source frames], "frame": position,
  /// "last_edit": {mode ("low-rank" or "precompute"), changed_vertices, edit_s, precompute_s,
  /// laplacian_s, factor_s, harmonic_s, solve_ms, total_ms, vertices, markers}, "error",
  /// "saved": path or ""}.
  nlohmann::json State() const;

  /// Edits, each followed by a marker edit of the deformation (see above) and a solve of the
  /// current frame. Return false
  /// with a message (state unchanged) for an index out of range, a duplicate vertex, or a marker
  /// set the deformation refuses (fewer than 4, collinear). `scan_vertex` -1: proposed.
  bool Add(int template_vertex, int scan_vertex, std::string* error);
  bool Move(int marker, int template_vertex, int scan_vertex, std::string* error);
  bool Delete(int marker, std::string* error);
  /// Solves frame position `index` with the current markers.
  bool SetFrame(int index, std::string* error);
  /// Whether edits are low-rank (the default) or each precomputes in full (for comparison in
  /// bench/console_bench).
  void set_low_rank_edits(bool on) { low_rank_edits_ = on; }
  /// Writes the markers to inputs.save_path (temporary name, renamed).
  bool Save(std::string* path, std::string* error);

  /// Meshes for the page: 0 template at rest (aligned), 1 scan at rest, 2 deformed scan at the
  /// current frame, 3 template at the current frame (aligned).
  void Mesh(int which, Eigen::MatrixX3d* V, Eigen::MatrixX3i* F) const;

 private:
  MarkerEditor() = default;
  bool Rebuild(const std::vector<MarkerPair>& markers, std::string* error);
  /// Back to `previous` after a failed solve: the inverse edit, or the previous deformation.
  void RestoreMarkers(const std::vector<MarkerPair>& previous, bool edited,
                      GuidedDeformation previous_deformation);
  bool SolveCurrent(std::string* error);

  MarkerEditorInputs inputs_;
  Eigen::MatrixX3d scan_V_, template_rest_, deformed_;
  Eigen::MatrixX3i scan_F_, template_F_;
  std::vector<Eigen::MatrixX3d> template_frames_;
  std::vector<int> source_frames_;
  std::vector<MarkerPair> markers_;
  int frame_ = 0;
  bool low_rank_edits_ = true;
  GuidedDeformation deformation_;
  nlohmann::json last_edit_ = nlohmann::json::object();
  std::string saved_;
  mutable std::mutex mutex_;
};

}  // namespace mvcap
