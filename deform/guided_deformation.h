#pragma once
/// Guided deformation interpolation (de Aguiar et al. 2007, Sect. 3.3): the motion of K template
/// markers drives a scan through its K partner vertices. Precompute once (cotangent Laplacian,
/// differential coordinates, harmonic rotation basis, Cholesky factors), then Solve per frame.
///
/// Per frame t:
///  1. each marker's rotation from the reference to t: least-squares fit (Kabsch) of its outgoing
///     edges in the markers' minimal spanning tree (Kruskal on the reference pose), as a
///     quaternion whose sign follows the previous frame (on the first frame, and when a marker
///     turned more than 120 degrees since the previous one, the hemisphere of the markers' mean
///     rotation);
///  2. the quaternion components interpolated over the scan as harmonic fields (Lq = 0 with the
///     markers as Dirichlet values; a precomputed #V x K basis H makes this Q = H * Q_markers),
///     normalized, and applied to the differential coordinates d = L v_ref (q d q̄);
///  3. positions from (LᵀL + AᵀA) v = Lᵀ(q d q̄) + AᵀA p, with p_k the template marker at t plus
///     the scan-minus-template marker offset of the reference rotated by the marker's rotation.
/// Candy-wrapper collapse: when a marker's rotation passes `rereference_angle_deg` (the
/// quaternions' inner product small or negative, signs following the previous frame), the
/// reference becomes the previous frame (template markers and solved scan) and the rotations are
/// recomputed (Sect. 3.3 of the paper). The rotation is measured between markers (the largest
/// rotation of one marker relative to another): the interpolation is invariant under a common
/// rotation of all markers, so a turn of the whole body (a performer turning around) never
/// forces a re-reference, which would carry the previous frame's deformation error into every
/// later frame.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <string>
#include <vector>

#include "deform/sparse_cholesky.h"

namespace mvcap {

class GuidedDeformation {
 public:
  struct Options {
    /// Positional weight of a marker relative to the Laplacian: A_jj = constraint_weight *
    /// marker weight * mean(diag L). Larger follows the markers more tightly.
    double constraint_weight = 1.0;
    /// Re-reference from the previous frame when two markers' rotations from the reference
    /// differ by more than this (the paper's candy-wrapper fix); degrees in (0, 360). The
    /// quaternion signs follow the previous frame, so two markers 240 degrees apart are 120
    /// degrees apart on the unit sphere and their harmonic blend keeps at least half its norm;
    /// the collapse comes at 360. The paper re-references at about 180 because it fixes w >= 0,
    /// which makes the sign jump there. Every re-reference carries the previous frame's
    /// deformation error (and any crease it has) into the frames after it, so fewer are better.
    bool rereference = true;
    double rereference_angle_deg = 240.0;
    /// Volume correction (beyond the paper): after the solve, move vertices along the volume
    /// gradient (area-weighted normals) until |volume / rest volume - 1| <= volume_tolerance.
    /// Meaningful for closed scans; the rest volume is the reference scan's.
    bool preserve_volume = false;
    double volume_tolerance = 1e-3;
    int max_volume_iterations = 8;
    /// Local rigidity rounds (beyond the paper): after the solve of step 3, each round takes
    /// every vertex's rotation from its solved one-ring (the rotation that best maps its rest
    /// edges onto the solved ones, cotangent-weighted), rotates each rest edge by the mean of
    /// its two vertices' rotations, and solves step 3 again with those differential
    /// coordinates (the as-rigid-as-possible local/global iteration on the same factor, towards
    /// the rest scan's own shape). Rotated differential coordinates do not hold the surface's
    /// area where the interpolated rotations vary: at frame 0 of CMU 94_01 (knees bent 80
    /// degrees from the rest) the knees lose a quarter of their area. Each round costs a
    /// rotation fit per vertex and one more solve (deform bench: 1.4-1.5 times the rest of a
    /// frame). Not with mixed_precision.
    int local_rigidity_rounds = 0;
    /// Untangle fold-overs after the solve (beyond the paper): when a triangle's normal points
    /// away (more than 90 degrees) from the area-weighted normal of the triangles sharing a
    /// vertex with it (a deep crease at a bent knee or elbow; folds already in the reference scan
    /// do not count), the vertices of the flipped triangles and r rings around them
    /// (r = 1 .. max_flip_repair_rounds) are relaxed towards their neighbours' mean, markers
    /// fixed, until none is flipped. Touches only frames and patches with flips.
    bool repair_flips = true;
    int max_flip_repair_rounds = 10;
    /// Fill FrameSummary's volume change, flipped triangles and edge distortion (costs about as
    /// much as the rotation step; turn off in benchmarks of the bare method).
    bool compute_metrics = true;
    /// Keep the per-frame copy of the harmonic basis in single precision (half the memory
    /// traffic of step 2; the interpolated quaternion is normalized in double). Rigid motions
    /// stay exact to about 1e-7 relative.
    bool float_basis = true;
    /// Mixed-precision position solve (step 3; needs the supernodal LL' solver): the 3-column
    /// solve reads a float copy of the factor (half the memory traffic of the double solve,
    /// which is what bounds the per-frame cost of large scans) and corrects a predictor in
    /// double instead of solving for the positions. The predictor is the previous Solve's
    /// positions (the reference scan on the first Solve after Precompute or Reset) moved by the
    /// least-squares rigid transform of their marker vertices onto this frame's targets p. The
    /// residual R = rhs - (LᵀL + AᵀA) X_pred is formed in double and X = X_pred + Δ with Δ the
    /// float solve of R. Only Δ carries the float factor's error, so a rigid motion of all
    /// markers and the reference frame stay exact to double rounding. Measured against the
    /// double solve on the studio performance (25 frames/s): at most 0.1 um at 15k vertices
    /// and 0.5 um at 100k; the float error reaches about 3e-5 |Δ| at 100k vertices on frames
    /// far from the predictor, which refine_above_m bounds. Any frame order is correct; only
    /// this accuracy depends on the predictor. Costs a copy of (LᵀL + AᵀA) (12 bytes per
    /// non-zero), the float factor (4 bytes per factor non-zero) and 9 doubles per vertex.
    /// Off (the default): the double factor solves for X. Off by default because the speed-up
    /// is small and not yet robust: on the shared 2-core test machine the float solve of a
    /// 13.7M-non-zero factor took 25 ms against 36 ms in double, the residual's product 4 ms
    /// more, and frames 240 ms apart (the benchmark's body) need the extra round of
    /// refine_above_m in most frames; per-frame medians were within the machine's noise
    /// (30%) at 25 frames/s and slower with the large steps.
    bool mixed_precision = false;
    /// Mixed precision: also add the harmonic blend (the basis of step 2, in the same pass) of
    /// what the rigid predictor leaves at the markers: about 3x smaller corrections on the
    /// studio performance, but measured to cost 1 ms (15k vertices) to 3-5 ms (100k) in step 2.
    bool harmonic_predictor = false;
    /// Extra rounds of residual (in double) and float solve after the first correction; each
    /// shrinks the float part's error by about the same factor as the first. 0 = one solve.
    int refinement_steps = 0;
    /// One round more than refinement_steps when the last correction moved a vertex by more
    /// than this, m (a predictor far off: fast limbs, a jump in the take, frames out of
    /// order), which keeps the float part's error below about 3e-5 * this (6 um). The studio
    /// performance at 25 frames/s needs up to 0.26 m (the first frame from the reference) with
    /// the rigid predictor, 0.08 m with the harmonic one.
    double refine_above_m = 0.2;
    /// Factorizations: supernodal LL' with METIS by default, whose 3-column per-frame solve
    /// runs in mvcap's own loop over the dense supernode blocks (one read of the factor per
    /// triangular pass); kSimplicial uses CHOLMOD's LDL' solve.
    SparseCholesky::Options solver = SupernodalMetis();
    /// Keep what EditMarkers needs (the harmonic system's factor and the base basis, about
    /// the harmonic factor's size plus 8 bytes per vertex and marker). Not with mixed_precision.
    bool editable = false;
    /// EditMarkers refuses (status, not a throw) edits that change the marker role of more than
    /// this many vertices since Precompute (each costs a column solve per edit); precompute again.
    int max_edited_vertices = 32;
    /// A harmonic basis computed before (#V x K, harmonic_basis() of a Precompute on the same
    /// scan and marker vertices, e.g. read from a stored precompute): Precompute uses it instead
    /// of factoring and solving the harmonic system. Read during Precompute only (not kept);
    /// not with editable. A size mismatch throws std::invalid_argument.
    const Eigen::MatrixXd* given_harmonic_basis = nullptr;
    /// Rotation regions (beyond the paper; #V entries, or null for none): a vertex with entry
    /// k >= 0 takes marker k's rotation exactly, as a further Dirichlet value of the harmonic
    /// fields of step 2 (its row of H is the unit vector of k); -1 leaves it free. With a
    /// skeleton's bones as the template (deform/bone_rotation_regions.h), the middle of each
    /// limb turns rigidly with its bone and the blend of rotations stays near the joints, as in
    /// linear-blend skinning, instead of spanning the whole way between rings half-way along
    /// neighbouring bones. Marker vertices keep their own marker. Read during Precompute only;
    /// not with editable. A size mismatch or an entry out of range throws
    /// std::invalid_argument.
    const std::vector<int>* rotation_regions = nullptr;
    static SparseCholesky::Options SupernodalMetis() {
      SparseCholesky::Options o;
      o.kind = SparseCholesky::Kind::kSupernodal;
      o.ordering = SparseCholesky::Ordering::kMetis;
      return o;
    }
    /// Throws std::invalid_argument on an out-of-range value.
    void Check() const;
  };

  /// How Precompute ended.
  enum class PrecomputeTermination {
    kNotRun,               ///< Precompute was not called
    kReady,                ///< factored; Solve can run
    kInvalidInput,         ///< too few or duplicate markers, a bad mesh, NaN (message says)
    kFactorizationFailed,  ///< the position or harmonic system could not be factored
    kCollinearMarkers,     ///< the template markers give no rotations
  };
  /// How a frame's Solve ended.
  enum class SolveTermination {
    kNotRun,        ///< no Solve yet
    kSolved,        ///< positions computed
    kInvalidInput,  ///< non-finite template markers or non-unit marker rotations
    kNonFinite,     ///< the position solve returned non-finite values
  };
  /// "ready", "invalid input", ... (for logs and reports).
  static const char* TerminationName(PrecomputeTermination t);
  static const char* TerminationName(SolveTermination t);

  struct PrecomputeSummary {
    bool success = false;  ///< termination == kReady
    PrecomputeTermination termination = PrecomputeTermination::kNotRun;
    /// The detail of a failure (names what is wrong), "ok" on success.
    std::string message = "GuidedDeformation::Precompute was not called.";
    int num_vertices = 0, num_triangles = 0, num_markers = 0, num_components = 0;
    int num_clamped_edges = 0, num_clamped_angles = 0, num_degenerate_triangles = 0;
    long factor_nonzeros = 0, harmonic_factor_nonzeros = 0;
    long memory_bytes = 0;         ///< factors + basis + per-frame buffers, approximate
    bool mixed_precision = false;  ///< the position solve runs in mixed precision
    std::string ordering;          ///< fill-reducing ordering CHOLMOD used
    double rest_volume_m3 = 0.0;   ///< EnclosedVolume of the reference scan
    bool closed = false;           ///< the scan is a closed surface (volume is meaningful)
    double laplacian_s = 0.0, factor_s = 0.0, harmonic_s = 0.0, total_s = 0.0;
    std::string BriefReport() const;
  };

  /// What EditMarkers did and what it cost.
  struct MarkerEditSummary {
    bool success = false;
    std::string message;
    int num_markers = 0;
    int changed_vertices = 0;  ///< vertices whose marker role or weight differs from Precompute's
    double harmonic_s = 0.0, positions_s = 0.0, total_s = 0.0;
    std::string BriefReport() const;
  };

  struct FrameSummary {
    bool success = false;  ///< termination == kSolved
    SolveTermination termination = SolveTermination::kNotRun;
    bool rereferenced = false;      ///< this frame changed the reference (candy wrapper)
    double min_w = 1.0;             ///< smallest w of the marker quaternions, signs following
                                    ///< the previous frame (< 0: past 180 degrees)
    double max_rotation_deg = 0.0;  ///< largest marker rotation from the reference
    /// Largest rotation between two markers (what the candy-wrapper test looks at: a turn of
    /// the whole body does not count).
    double max_relative_rotation_deg = 0.0;
    double volume_change = 0.0;  ///< volume / rest volume - 1 (compute_metrics)
    double volume_change_before_correction = 0.0;
    int volume_iterations = 0;
    int flipped_triangles = 0;      ///< normal against its neighbours' (see repair_flips),
                                    ///< in the output (compute_metrics)
    int repaired_triangles = 0;     ///< flipped after the solve, before the repair
    double repair_ms = 0.0;         ///< the flip check and repair (repair_flips)
    double edge_distortion = 0.0;   ///< mean |l / l_rest - 1| over edges (compute_metrics)
    double marker_rms_m = 0.0;      ///< RMS distance of scan markers to their targets p_k
    double solve_ms = 0.0;          ///< whole Solve
    double rotations_ms = 0.0;      ///< step 1 (marker rotations, re-referencing)
    double interpolation_ms = 0.0;  ///< step 2 (basis product, rotating d)
    double positions_ms = 0.0;      ///< step 3 (right-hand side and the Cholesky solve)
    /// mixed_precision: largest vertex move of the first float-solved correction Δ (how far
    /// off the predictor was), m; the float error is a small fraction of this. 0 otherwise.
    double correction_max_m = 0.0;
    int float_solves = 0;  ///< mixed_precision: residual + float solve rounds this frame
    std::string BriefReport() const;
  };

  GuidedDeformation();
  ~GuidedDeformation();
  GuidedDeformation(GuidedDeformation&&) noexcept;
  GuidedDeformation& operator=(GuidedDeformation&&) noexcept;

  /// scan_V: #V x 3 reference pose (world, m); scan_F: #F x 3; scan_markers: K distinct scan
  /// vertex indices; marker_weights: K positive weights (empty = all 1); template_reference:
  /// K x 3 template marker positions in the reference pose, in the scan's frame (after any
  /// alignment). Expected failures (K < 4, duplicates, non-manifold scan, a component without
  /// markers, collinear markers, NaN) return false with a one-line message; wrong sizes and
  /// indices out of range throw std::invalid_argument.
  bool Precompute(const Eigen::MatrixX3d& scan_V, const Eigen::MatrixX3i& scan_F,
                  const std::vector<int>& scan_markers, const Eigen::VectorXd& marker_weights,
                  const Eigen::MatrixX3d& template_reference, const Options& options,
                  PrecomputeSummary* summary, std::string* error);

  /// A new marker set (same arguments as Precompute, same scan) at the cost of what it changes:
  /// the factors of the last Precompute stay; the r vertices whose marker role or weight
  /// differs from that precompute's enter as a low-rank correction (deform/low_rank_marker_edit.h),
  /// exact up to rounding. Needs options.editable. Then as after Precompute (Reset; the marker
  /// tree rebuilt). Expected failures (the checks of Precompute, more than
  /// max_edited_vertices changed, a singular system) return false with one line and leave the
  /// deformation as it was; wrong sizes, indices out of range, or a deformation not editable
  /// throw std::invalid_argument.
  bool EditMarkers(const std::vector<int>& scan_markers, const Eigen::VectorXd& marker_weights,
                   const Eigen::MatrixX3d& template_reference, MarkerEditSummary* summary,
                   std::string* error);

  /// One frame: template_markers is K x 3 (same frame as template_reference); V receives the
  /// scan, #V x 3. Frames should come in temporal order (quaternion signs and re-referencing
  /// follow the previous frame); call Reset() before a new sequence. Returns false with a
  /// message on NaN input or a failed solve; throws if not precomputed or on a size mismatch.
  bool Solve(const Eigen::MatrixX3d& template_markers, Eigen::MatrixX3d* V, FrameSummary* summary,
             std::string* error);

  /// One frame with the markers' rotations given instead of fitted to the marker tree (step 1):
  /// marker_rotations is K x 4 unit quaternions (w, x, y, z), each marker's rotation from the
  /// reference pose of Precompute to this frame (a template whose local frames are known, such
  /// as a skeleton's bones). Re-referencing works as in Solve (the rotations then count from the
  /// previous frame's). Use one form of Solve per sequence (Reset between). Returns false on
  /// non-finite or non-unit rotations; throws on a size mismatch.
  bool Solve(const Eigen::MatrixX3d& template_markers, const Eigen::MatrixX4d& marker_rotations,
             Eigen::MatrixX3d* V, FrameSummary* summary, std::string* error);

  /// Back to the original reference pose and no previous frame.
  void Reset();

  int num_vertices() const;
  int num_markers() const;
  /// The harmonic basis, #V x K: column k is the harmonic field that is 1 at marker k and 0 at
  /// the others; rows sum to 1.
  const Eigen::MatrixXd& harmonic_basis() const;
  /// Minimal spanning tree of the markers on the reference pose, (K-1) x 2 marker indices.
  const Eigen::MatrixX2i& marker_tree() const;
  /// Marker rotations of the last Solve relative to the current reference, K x 4 (w, x, y, z).
  const Eigen::MatrixX4d& marker_quaternions() const;
  /// The cotangent Laplacian of the scan, #V x #V.
  const Eigen::SparseMatrix<double>& laplacian() const;

 private:
  bool SolveFrame(const Eigen::MatrixX3d& template_markers, const Eigen::MatrixX4d* given,
                  Eigen::MatrixX3d* V, FrameSummary* summary, std::string* error);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mvcap
