#pragma once
/// TRC marker trajectory files (OpenSim / Vicon / Pose2Sim), read as a moving point-cloud
/// template (de Aguiar et al. 2007, Sect. 4.1: raw marker trajectories as input).

#include <Eigen/Core>
#include <string>
#include <vector>

namespace mvcap {

struct TrcData {
  std::vector<std::string> marker_names;
  double data_rate_hz = 0.0;
  int header_frames = 0;           ///< NumFrames from the header
  std::vector<int> frame_numbers;  ///< "Frame#" column of every row read
  std::vector<double> times_s;
  /// One K x 3 matrix per row read, metres (converted from the header's Units), file axes;
  /// a missing (empty) value is NaN.
  std::vector<Eigen::MatrixX3d> positions;
  bool truncated = false;  ///< fewer rows than the header says
  int num_frames() const { return static_cast<int>(positions.size()); }
};

struct TrcReadOptions {
  /// Accept a file with fewer rows than its header's NumFrames (the rows present are returned,
  /// `truncated` is set and `warning` says so). Otherwise such a file is an error.
  bool allow_truncated = false;
  void Check() const {}
};

/// Reads a TRC file (tab- or comma-separated; header lines PathFileType, the DataRate/.../Units
/// names and values, marker names, X1/Y1/Z1 labels; then "frame, time, x, y, z, ..." rows).
/// Units mm, cm or m are converted to metres. Returns false with one line naming the file and
/// the line on a malformed header or row, or on a truncated file unless allowed; then
/// `warning` (may be null) gets the one-line truncation notice.
bool ReadTrc(const std::string& path, const TrcReadOptions& options, TrcData* data,
             std::string* warning, std::string* error);

}  // namespace mvcap
