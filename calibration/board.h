#pragma once
/// Calibration boards (ChArUco or chessboard) as described by `board.yaml` (issue 3).

#include <Eigen/Core>
#include <string>
#include <vector>

namespace mvcap {

/// A planar calibration target.
///
/// Board frame (exactly OpenCV 4.6 contrib aruco's `CharucoBoard::create` object points, metres):
/// origin at the outer top-left corner of the pattern as printed (as `RenderBoardImage` draws it),
/// x to the right along the squares_x direction (image columns of the printed pattern), y
/// downwards along squares_y (image rows), z = x cross y pointing into the board, away from the
/// printed side: a camera that sees the pattern sits on the board's -z side. The printed pattern
/// covers [0, SizeM().x()] x [0, SizeM().y()] at z = 0.
///
/// ChArUco layout (OpenCV 4.6): square (i, j) (column i, row j, from the top-left) is black when
/// (i + j) is even, so the top-left square is black; the others hold markers with ids 0, 1, ...
/// row-major from the top-left. With `legacy_pattern` and an even squares_y the colours swap (the
/// top-left square holds marker 0), as OpenCV's `setLegacyPattern(true)` (patterns made before
/// OpenCV 4.6); with an odd squares_y both layouts are the same. Marker m's corners are listed
/// clockwise in the printed image from its top-left corner, as OpenCV does. Chessboard corner id
/// k = j * (squares_x - 1) + i sits at ((i + 1) * square_size, (j + 1) * square_size, 0).
///
/// Chessboards: inner corner (i, j) sits at ((i + 1) * square_size, (j + 1) * square_size, 0)
/// with the printed pattern (inner_corners_x + 1) x (inner_corners_y + 1) squares, top-left
/// square black; corner id k = j * inner_corners_x + i (findChessboardCorners' row-major order,
/// which for a symmetric board is only defined up to a 180 degree turn).
struct Board {
  std::string type = "charuco";  ///< "charuco" or "chessboard"
  // ChArUco
  int squares_x = 5;          ///< squares along x
  int squares_y = 7;          ///< squares along y
  double square_size = 0.04;  ///< m (both types)
  double marker_size = 0.03;  ///< m
  std::string dictionary = "DICT_4X4_1000";  ///< OpenCV name (cv::aruco::PREDEFINED_DICTIONARY_NAME)
  bool legacy_pattern = false;
  bool inverted = false;  ///< white markers on black (the whole printed pattern inverted)
  // Chessboard
  int inner_corners_x = 9;
  int inner_corners_y = 6;

  /// Throws std::invalid_argument on inconsistent values (unknown type or dictionary, marker
  /// not smaller than the square, fewer than 2 squares, more markers than the dictionary holds).
  void Check() const;
  bool IsCharuco() const { return type == "charuco"; }
  /// Squares of the printed pattern along x and y (chessboard: inner corners + 1).
  Eigen::Vector2i Squares() const;
  /// Physical size of the printed pattern (x, y), metres, margin excluded.
  Eigen::Vector2d SizeM() const;
  /// Number of inner corners (ChArUco (squares_x-1)(squares_y-1); chessboard x*y).
  int NumCorners() const;
  /// Inner corners in the board frame (z = 0), #C x 3, row k = corner id k (see above).
  Eigen::MatrixX3d CornersInBoard() const;
  /// True when square (column i, row j) of a ChArUco board holds a marker.
  bool SquareHasMarker(int i, int j) const;
  /// Marker corners in the board frame: #M*4 x 3, rows 4m..4m+3 = marker id m's corners
  /// (clockwise from top-left in the printed image). Empty for chessboards.
  Eigen::MatrixX3d MarkerCornersInBoard() const;
  /// The OpenCV predefined dictionary id of `dictionary`, or -1 when unknown.
  static int DictionaryId(const std::string& name);
};

/// Reads board.yaml (OpenCV FileStorage YAML; keys `type`, `squares_x`, `squares_y`,
/// `square_size`, `marker_size`, `dictionary`, `legacy_pattern`, `inverted` for ChArUco;
/// `inner_corners_x`, `inner_corners_y`, `square_size` for chessboards). Returns false with one
/// line naming the file and the key on a missing key or an inconsistent board.
bool ReadBoard(const std::string& path, Board* board, std::string* error);

/// Writes board.yaml with the keys of its type, through a temporary file renamed into place.
/// Throws std::invalid_argument when the board fails Check(); returns false on I/O failure.
bool WriteBoard(const std::string& path, const Board& board, std::string* error);

}  // namespace mvcap
