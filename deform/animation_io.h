#pragma once
/// Writers for deformed-scan animations: PC2 point caches (Blender's Mesh Cache modifier),
/// glTF 2.0 binary (.glb) with the animation as morph targets, and report.json.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace mvcap {

/// PC2 (Blender/3ds Max point cache): header "POINTCACHE2\0", version 1, #points, start frame,
/// sample rate, #samples; then float32 x y z per point per sample, little-endian. frames[i] is
/// #V x 3 (world m, z up, as stored in Blender without axis conversion). Temp file + rename.
/// Throws std::invalid_argument on empty input or differing vertex counts.
bool WritePc2(const std::string& path, const std::vector<Eigen::MatrixX3d>& frames,
              double start_frame, double sample_rate, std::string* error);

/// Reads back a PC2 file (for tests and tools); frames #V x 3.
bool ReadPc2(const std::string& path, std::vector<Eigen::MatrixX3d>* frames, double* start_frame,
             double* sample_rate, std::string* error);

/// A .glb with one mesh: the rest mesh (V_rest #V x 3, F #F x 3) as the base, one morph target
/// per frame (frames[i] - V_rest), and one animation whose weights select target i at time
/// times_s[i] (linear between frames, so the blend is the linear interpolation of positions;
/// source frame k belongs at k / fps, docs/conventions.md "Timeline"). Positions go through
/// GltfFromWorld (deform/gltf_axes.h), which Blender's importer undoes. Target names are
/// "frame_NNNNNN" with names[i] (the source frame); `asset.extras.mvcap_timeline` holds fps,
/// first_frame (names[0]) and frames. Temp file + rename. Throws std::invalid_argument on size
/// mismatches or fps <= 0.
bool WriteGlbMorphAnimation(const std::string& path, const Eigen::MatrixX3d& V_rest,
                            const Eigen::MatrixX3i& F, const std::vector<Eigen::MatrixX3d>& frames,
                            const std::vector<double>& times_s, const std::vector<int>& names,
                            double fps, std::string* error);

/// Reads a .glb written by WriteGlbMorphAnimation back into z-up positions: the base mesh and
/// base + target i for each target (for tests).
bool ReadGlbMorphFrames(const std::string& path, Eigen::MatrixX3d* V_rest, Eigen::MatrixX3i* F,
                        std::vector<Eigen::MatrixX3d>* frames, std::string* error);

/// Figures of an animation run, written as report.json.
struct AnimationReport {
  int frames = 0;
  double fps = 0.0;  ///< of the timeline (source frame k at k / fps)
  double precompute_s = 0.0;
  double per_frame_ms = 0.0;       ///< median
  double volume_change_max = 0.0;  ///< max over frames of |volume / rest - 1|
  double volume_change_max_before_correction = 0.0;
  int flipped_triangles = 0;   ///< fold-overs in the output, total over frames
  int repaired_triangles = 0;  ///< fold-overs found before the repair, total over frames
  int rereferenced_frames = 0;
  std::vector<int> source_frames;
  std::vector<double> edge_distortion;  ///< per frame, mean |l / l_rest - 1|
  std::vector<double> volume_change;    ///< per frame
  std::vector<int> flipped_per_frame;   ///< per frame, after the repair
  std::string scan, motion;             ///< input descriptions
  int num_markers = 0;
  bool preserve_volume = false;
};

/// Writes report.json (keys as in AnimationReport, "per_frame" holding the per-frame arrays,
/// "timeline": {"fps", "first_frame", "frames"}).
bool WriteAnimationReport(const std::string& path, const AnimationReport& report,
                          std::string* error);

/// Median of values (0 for none).
double Median(std::vector<double> values);

}  // namespace mvcap
