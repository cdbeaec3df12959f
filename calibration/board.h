#pragma once
/// Calibration boards (ChArUco or chessboard) as described by `board.yaml`.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "calibration/rigid3.h"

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
///
/// Double-sided ChArUco boards (`back_first_marker_id` >= 0): a second, identical pattern is
/// printed on the back with marker ids back_first_marker_id, back_first_marker_id + 1, ...
/// (disjoint from the front's), so the ids tell which side a camera sees. The back pattern, seen
/// from behind, has its own top-left origin at board point (SizeM().x(), 0, thickness): its x runs
/// along the board's -x, its y along the board's y (the pattern is turned about the board's y axis,
/// `BoardFromBack()`). Corner ids: 0..C-1 the front's, C..2C-1 the back's (C = corners per side;
/// back corner C + k is the back pattern's own corner k). A camera that sees the back sits on the
/// board's +z side.
/// Largest board square accepted (m): a printed board's squares are centimetres, a 2 m square
/// is a wall; more is a file in other units.
constexpr double kMaxBoardSquareM = 2.0;
/// Most squares a board side may have (a larger count is a corrupt file).
constexpr int kMaxBoardSquares = 200;

struct Board {
  std::string type = "charuco";  ///< "charuco" or "chessboard"
  // ChArUco
  int squares_x = 5;          ///< squares along x
  int squares_y = 7;          ///< squares along y
  double square_size = 0.04;  ///< m (both types)
  double marker_size = 0.03;  ///< m
  std::string dictionary =
      "DICT_4X4_1000";  ///< OpenCV name (cv::aruco::PREDEFINED_DICTIONARY_NAME)
  bool legacy_pattern = false;
  bool inverted = false;  ///< white markers on black (the whole printed pattern inverted)
  /// ChArUco: first marker id of the back pattern; -1 = single-sided (the default).
  int back_first_marker_id = -1;
  /// m: distance between the front and back printed faces of a double-sided board (>= 0).
  double thickness = 0.0;
  // Chessboard
  int inner_corners_x = 9;
  int inner_corners_y = 6;

  /// Throws std::invalid_argument on inconsistent values (unknown type or dictionary, marker
  /// not smaller than the square, fewer than 2 squares, more markers than the dictionary holds,
  /// a back id range overlapping the front's, a negative thickness), on non-finite sizes, a
  /// square larger than kMaxBoardSquareM or more than kMaxBoardSquares squares a side.
  void Check() const;
  bool IsCharuco() const { return type == "charuco"; }
  /// True for a ChArUco board with a back pattern.
  bool IsDoubleSided() const { return IsCharuco() && back_first_marker_id >= 0; }
  /// Number of sides with a pattern (1 or 2).
  int NumSides() const { return IsDoubleSided() ? 2 : 1; }
  /// ArUco markers of one side of a ChArUco board (0 for chessboards).
  int NumMarkersPerSide() const;
  /// Marker id of the first marker of side 0 (front) or 1 (back).
  int FirstMarkerId(int side) const { return side == 0 ? 0 : back_first_marker_id; }
  /// Inner corners of one side ((squares_x-1)(squares_y-1) ChArUco, x*y chessboard).
  int NumCornersPerSide() const;
  /// Side (0 front, 1 back) of corner id `id`.
  int SideOfCorner(int id) const { return id >= NumCornersPerSide() ? 1 : 0; }
  /// board_from_side: identity for the front; for the back, the turn about the board's y axis
  /// that maps the back pattern's own frame (same layout as the front's) into the board frame.
  Rigid3d BoardFromSide(int side) const;
  /// Squares of the printed pattern along x and y (chessboard: inner corners + 1).
  Eigen::Vector2i Squares() const;
  /// Physical size of the printed pattern (x, y), metres, margin excluded.
  Eigen::Vector2d SizeM() const;
  /// Number of corner ids, both sides (NumSides() * NumCornersPerSide()).
  int NumCorners() const;
  /// Inner corners in the board frame, #NumCorners() x 3, row k = corner id k (see above): the
  /// front's at z = 0, a back's at z = thickness.
  Eigen::MatrixX3d CornersInBoard() const;
  /// Inner corners of one side in that side's own frame (z = 0), #NumCornersPerSide() x 3: row k
  /// is corner k of the side (corner id k on the front, NumCornersPerSide() + k on the back).
  Eigen::MatrixX3d CornersInSide() const;
  /// True when square (column i, row j) of a ChArUco board holds a marker.
  bool SquareHasMarker(int i, int j) const;
  /// Marker corners of one side in that side's own frame (the front's = the board frame):
  /// #M*4 x 3, rows 4m..4m+3 = the side's m-th marker (id FirstMarkerId(side) + m), clockwise from
  /// top-left in the printed image. Empty for chessboards.
  Eigen::MatrixX3d MarkerCornersInBoard() const;
  /// The OpenCV predefined dictionary id of `dictionary`, or -1 when unknown.
  static int DictionaryId(const std::string& name);
};

/// Reads board.yaml (OpenCV FileStorage YAML; keys `type`, `squares_x`, `squares_y`,
/// `square_size`, `marker_size`, `dictionary`, `legacy_pattern`, `inverted` for ChArUco;
/// `inner_corners_x`, `inner_corners_y`, `square_size` for chessboards; optional for double-sided
/// ChArUco boards `back_first_marker_id` and `thickness`). Returns false with one
/// line naming the file and the key on a missing key or an inconsistent board.
bool ReadBoard(const std::string& path, Board* board, std::string* error);

/// Writes board.yaml with the keys of its type (the double-sided keys only for a double-sided
/// board), through a temporary file renamed into place.
/// Throws std::invalid_argument when the board fails Check(); returns false on I/O failure.
bool WriteBoard(const std::string& path, const Board& board, std::string* error);

}  // namespace mvcap
