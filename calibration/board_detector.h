#pragma once
/// Finding a calibration board's inner corners in images and over a whole take.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calibration/board.h"
#include "capture/take.h"

namespace mvcap {

/// The inner corners of one board found in one image.
struct BoardDetection {
  /// Corner ids (rows of Board::CornersInBoard()), ascending, one per entry of corners_px.
  std::vector<int> ids;
  /// Corner positions, pixels (top-left pixel centre at (0, 0)).
  std::vector<Eigen::Vector2d> corners_px;
  /// "" when accepted; otherwise why the detection was rejected ("board not found",
  /// "too few corners (3 < 6)", "too few corners (all on one line of the board)", "blurred (...)",
  /// "inconsistent geometry (...)"). A rejected detection keeps the corners it found, for
  /// diagnosis.
  std::string rejected;
  int num_markers = 0;   ///< ArUco markers found (ChArUco boards)
  double sharpness = 0;  ///< median 1 / edge width at the corners, 1/px (1 = a one-pixel edge)

  bool ok() const { return rejected.empty() && !ids.empty(); }
};

struct BoardDetectorOptions {
  /// Detections with fewer corners are rejected ("too few corners").
  int min_corners = 6;
  /// Median corner sharpness (1 / edge width, 1/px) below which a detection is "blurred"; 0.25 is
  /// a Gaussian blur of sigma ~3.2 px (sharpness ~ 0.8 / sigma). 0: off.
  double min_sharpness = 0.25;
  /// Half window of the cornerSubPix refinement, pixels; 0 picks it per corner as large as the
  /// board allows: the local marker gap less half a pixel (ChArUco; a chessboard's corners use
  /// 5), clamped to [2, 8], so the window sees the two crossing edges and never a marker. On the
  /// rendered fixture this measured a median corner error of 0.070 px, against 0.075 px with the
  /// earlier cap of 0.1 square.
  int subpix_half_window_px = 0;
  /// ChArUco: a corner is dropped when, in the image, the gap between it and the adjacent
  /// markers' borders ((square - marker) / 2 along the shorter projected square side) is below
  /// this, pixels: cornerSubPix then sees the marker edges and is pulled off by up to the gap
  /// (measured on the rendered fixture: corners of squares under 20 px with markers of 0.75 of the
  /// square, a 2.5 px gap, had 0.45-0.7 px RMS error and 2-4 px outliers; above, 0.09 px). 0: off.
  double min_marker_gap_px = 2.5;
  /// A corner whose refinement moves it farther than this from the marker-based prediction
  /// (in squares) is dropped.
  double max_subpix_shift_squares = 0.25;
  /// Corners farther than this from a board-plane homography fitted with RANSAC are
  /// outliers (pixels, at least; scaled up with 5% of the square size for large boards). More
  /// than 20% outliers rejects the detection as "inconsistent geometry".
  double max_homography_error_px = 3.0;
  /// Chessboards: "sb" (findChessboardCornersSB, accurate) or "classic" (findChessboardCorners
  /// then cornerSubPix with an 11 x 11 window, exactly as OpenCV's calibration sample).
  std::string chessboard_method = "sb";

  /// Throws std::invalid_argument on out-of-range values.
  void Check() const;
};

/// Detects `board` in an 8-bit grey or BGR image. Never throws on image content: a board that is
/// not there gives a detection with `rejected` set. ChArUco: ArUco markers (inverted boards are
/// detected on the inverted image), each inner corner predicted from the homography of its
/// adjacent markers, then refined with cornerSubPix; on a double-sided board the side with more
/// markers found gives the corners (back corner ids offset by NumCornersPerSide()). Chessboards:
/// findChessboardCornersSB.
/// Throws std::invalid_argument on an empty image or a board that fails Check().
BoardDetection DetectBoard(const Board& board, const cv::Mat& image,
                           const BoardDetectorOptions& options = {});

/// True when the detected corners do not all lie on (or near) one line of the board, so they fix
/// a homography: the smaller spread of their board positions exceeds 0.2 of a square.
bool CornersSpanPlane(const Board& board, const BoardDetection& detection);

/// The detections of every camera at every frame of a take.
struct TakeDetections {
  std::vector<std::string> camera_names;
  std::vector<int> image_widths, image_heights;  ///< pixels, per camera
  int64_t num_frames = 0;
  /// per_camera[c][f]: camera c at frame f (frames that were skipped are rejected "not processed").
  std::vector<std::vector<BoardDetection>> per_camera;
  /// timestamps_ns[c][f]: capture time of camera c's frame f (the take's clock, ns); empty when
  /// unknown (the rig calibrator then cannot estimate time offsets).
  std::vector<std::vector<int64_t>> timestamps_ns;

  /// Number of accepted detections of camera c.
  int NumAccepted(int camera) const;
};

struct TakeDetectionOptions {
  BoardDetectorOptions detector;
  int frame_step = 1;   ///< process every frame_step-th frame
  int num_threads = 2;  ///< cameras of one frameset are detected in parallel
  void Check() const;
};

/// Decodes every frameset of a take (TakeReader) and detects the board in each camera's image,
/// cameras in parallel. Fails (false, one line naming the camera and frame) on a decode error or
/// an image whose size differs from take.json.
bool DetectBoardInTake(const Take& take, const Board& board, const TakeDetectionOptions& options,
                       TakeDetections* detections, std::string* error);

/// The take's capture timestamps in TakeDetections::timestamps_ns layout: per camera, its first
/// take.frame_count timestamps (fewer when the camera has fewer).
std::vector<std::vector<int64_t>> TakeTimestampsNs(const Take& take);

/// Caches detections as JSON, together with the board they were made with (temporary file renamed
/// into place).
bool WriteDetections(const std::string& path, const Board& board, const TakeDetections& detections,
                     std::string* error);
/// Reads a cache written by WriteDetections. Returns false (with a message naming the file, the
/// camera and the frame) when the file is missing or malformed, was made with another board, or
/// holds a corner id the board does not have, a non-finite corner, an image size outside
/// 1..65536 or a frame count outside 0..1e8.
bool ReadDetections(const std::string& path, const Board& board, TakeDetections* detections,
                    std::string* error);

}  // namespace mvcap
