#include "calibration/board.h"

#include <cmath>
#include <filesystem>
#include <opencv2/aruco/dictionary.hpp>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <utility>

#include "core/atomic_file.h"
#include "core/yaml_file.h"

namespace mvcap {
namespace {

struct DictName {
  const char* name;
  int id;
};

const DictName kDictionaries[] = {
    {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
    {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
    {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
    {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
    {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
    {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
    {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
    {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
    {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
    {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
    {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
    {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
    {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
    {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
    {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
    {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
    {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
    {"DICT_APRILTAG_16h5", cv::aruco::DICT_APRILTAG_16h5},
    {"DICT_APRILTAG_25h9", cv::aruco::DICT_APRILTAG_25h9},
    {"DICT_APRILTAG_36h10", cv::aruco::DICT_APRILTAG_36h10},
    {"DICT_APRILTAG_36h11", cv::aruco::DICT_APRILTAG_36h11},
};

}  // namespace

int Board::DictionaryId(const std::string& name) {
  for (const DictName& d : kDictionaries)
    if (name == d.name) return d.id;
  return -1;
}

void Board::Check() const {
  if (!(square_size > 0) || !std::isfinite(square_size))
    throw std::invalid_argument("board: square_size must be positive and finite");
  if (!(square_size <= kMaxBoardSquareM))
    throw std::invalid_argument("board: square_size " + std::to_string(square_size) +
                                " m is more than " + std::to_string(kMaxBoardSquareM) +
                                " m (is it in metres?)");
  if (type == "charuco") {
    if (squares_x < 2 || squares_y < 2)
      throw std::invalid_argument("board: a ChArUco board needs at least 2 x 2 squares");
    if (squares_x > kMaxBoardSquares || squares_y > kMaxBoardSquares)
      throw std::invalid_argument("board: " + std::to_string(squares_x) + " x " +
                                  std::to_string(squares_y) + " squares, more than " +
                                  std::to_string(kMaxBoardSquares) + " a side");
    if (!(marker_size > 0) || !(marker_size < square_size))
      throw std::invalid_argument(
          "board: marker_size must be positive and smaller than square_size");
    const int id = DictionaryId(dictionary);
    if (id < 0) throw std::invalid_argument("board: unknown dictionary '" + dictionary + "'");
    const int markers = NumMarkersPerSide();
    const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(id);
    if (markers > dict->bytesList.rows)
      throw std::invalid_argument("board: " + std::to_string(markers) +
                                  " markers do not fit in dictionary " + dictionary);
    if (back_first_marker_id < -1)
      throw std::invalid_argument("board: back_first_marker_id must be -1 (single-sided) or >= 0");
    if (back_first_marker_id >= 0 && back_first_marker_id < markers)
      throw std::invalid_argument(
          "board: back_first_marker_id " + std::to_string(back_first_marker_id) +
          " overlaps the front's marker ids 0.." + std::to_string(markers - 1));
    if (back_first_marker_id >= 0 && back_first_marker_id + markers > dict->bytesList.rows)
      throw std::invalid_argument("board: the back's marker ids " +
                                  std::to_string(back_first_marker_id) + ".." +
                                  std::to_string(back_first_marker_id + markers - 1) +
                                  " do not fit in dictionary " + dictionary);
    if (!(thickness >= 0) || !std::isfinite(thickness))
      throw std::invalid_argument("board: thickness must be >= 0 and finite");
  } else if (type == "chessboard") {
    if (inner_corners_x < 2 || inner_corners_y < 2)
      throw std::invalid_argument("board: a chessboard needs at least 2 x 2 inner corners");
    if (inner_corners_x >= kMaxBoardSquares || inner_corners_y >= kMaxBoardSquares)
      throw std::invalid_argument("board: " + std::to_string(inner_corners_x) + " x " +
                                  std::to_string(inner_corners_y) + " inner corners, more than " +
                                  std::to_string(kMaxBoardSquares - 1) + " a side");
  } else {
    throw std::invalid_argument("board: type must be 'charuco' or 'chessboard', not '" + type +
                                "'");
  }
}

Eigen::Vector2i Board::Squares() const {
  if (IsCharuco()) return {squares_x, squares_y};
  return {inner_corners_x + 1, inner_corners_y + 1};
}

Eigen::Vector2d Board::SizeM() const { return Squares().cast<double>() * square_size; }

int Board::NumMarkersPerSide() const {
  if (!IsCharuco()) return 0;
  int n = 0;
  for (int j = 0; j < squares_y; ++j)
    for (int i = 0; i < squares_x; ++i) n += SquareHasMarker(i, j);
  return n;
}

int Board::NumCornersPerSide() const {
  const Eigen::Vector2i s = Squares();
  return (s.x() - 1) * (s.y() - 1);
}

int Board::NumCorners() const { return NumSides() * NumCornersPerSide(); }

Rigid3d Board::BoardFromSide(int side) const {
  if (side == 0) return Rigid3d();
  if (side != 1 || !IsDoubleSided())
    throw std::invalid_argument(
        "Board::BoardFromSide: side must be 0, or 1 on a double-sided board");
  // Half a turn about y: x -> -x, z -> -z, then the back's origin to (width, 0, thickness).
  return Rigid3d(Eigen::Quaterniond(0, 0, 1, 0), Eigen::Vector3d(SizeM().x(), 0, thickness));
}

Eigen::MatrixX3d Board::CornersInBoard() const {
  const Eigen::MatrixX3d side = CornersInSide();
  if (!IsDoubleSided()) return side;
  const int n = static_cast<int>(side.rows());
  Eigen::MatrixX3d corners(2 * n, 3);
  corners.topRows(n) = side;
  const Rigid3d board_from_back = BoardFromSide(1);
  for (int k = 0; k < n; ++k)
    corners.row(n + k) = (board_from_back * Eigen::Vector3d(side.row(k).transpose())).transpose();
  return corners;
}

Eigen::MatrixX3d Board::CornersInSide() const {
  const Eigen::Vector2i s = Squares();
  const int nx = s.x() - 1, ny = s.y() - 1;
  Eigen::MatrixX3d corners(nx * ny, 3);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      corners.row(j * nx + i) << (i + 1) * square_size, (j + 1) * square_size, 0.0;
  return corners;
}

bool Board::SquareHasMarker(int i, int j) const {
  if (!IsCharuco()) return false;
  const bool swap = legacy_pattern && squares_y % 2 == 0;
  const bool black = ((i + j) % 2 == 0) != swap;
  return !black;
}

Eigen::MatrixX3d Board::MarkerCornersInBoard() const {
  if (!IsCharuco()) return Eigen::MatrixX3d(0, 3);
  std::vector<Eigen::Vector3d> rows;
  const double off = (square_size - marker_size) / 2;
  for (int j = 0; j < squares_y; ++j) {
    for (int i = 0; i < squares_x; ++i) {
      if (!SquareHasMarker(i, j)) continue;
      const double x0 = i * square_size + off, y0 = j * square_size + off;
      rows.emplace_back(x0, y0, 0);
      rows.emplace_back(x0 + marker_size, y0, 0);
      rows.emplace_back(x0 + marker_size, y0 + marker_size, 0);
      rows.emplace_back(x0, y0 + marker_size, 0);
    }
  }
  Eigen::MatrixX3d out(rows.size(), 3);
  for (size_t r = 0; r < rows.size(); ++r) out.row(r) = rows[r].transpose();
  return out;
}

namespace {

bool ReadBoardFile(const std::string& path, Board* board, std::string* error) {
  cv::FileStorage fs;
  if (!OpenYamlFile(path, &fs, error)) return false;
  Board b;
  std::string missing;
  auto get_int = [&](const char* key, int* v) {
    const cv::FileNode n = fs[key];
    if (n.empty() || !n.isInt()) {
      if (missing.empty()) missing = key;
      return;
    }
    *v = static_cast<int>(n);
  };
  auto get_real = [&](const char* key, double* v) {
    const cv::FileNode n = fs[key];
    if (n.empty() || !(n.isReal() || n.isInt())) {
      if (missing.empty()) missing = key;
      return;
    }
    *v = static_cast<double>(n);
  };
  auto get_string = [&](const char* key, std::string* v) {
    const cv::FileNode n = fs[key];
    if (n.empty() || !n.isString()) {
      if (missing.empty()) missing = key;
      return;
    }
    *v = static_cast<std::string>(n);
  };
  get_string("type", &b.type);
  if (!missing.empty()) {
    *error = path + ": missing key 'type' (charuco or chessboard)";
    return false;
  }
  get_real("square_size", &b.square_size);
  if (b.type == "charuco") {
    int legacy = 0, inverted = 0;
    get_int("squares_x", &b.squares_x);
    get_int("squares_y", &b.squares_y);
    get_real("marker_size", &b.marker_size);
    get_string("dictionary", &b.dictionary);
    // legacy_pattern and inverted default to 0 when absent.
    if (!fs["legacy_pattern"].empty()) get_int("legacy_pattern", &legacy);
    if (!fs["inverted"].empty()) get_int("inverted", &inverted);
    b.legacy_pattern = legacy != 0;
    b.inverted = inverted != 0;
    // Double-sided boards only: absent means single-sided.
    if (!fs["back_first_marker_id"].empty())
      get_int("back_first_marker_id", &b.back_first_marker_id);
    if (!fs["thickness"].empty()) get_real("thickness", &b.thickness);
  } else if (b.type == "chessboard") {
    get_int("inner_corners_x", &b.inner_corners_x);
    get_int("inner_corners_y", &b.inner_corners_y);
  }
  if (!missing.empty()) {
    *error = path + ": missing or malformed key '" + missing + "'";
    return false;
  }
  try {
    b.Check();
  } catch (const std::invalid_argument& e) {
    *error = path + ": " + e.what();
    return false;
  }
  *board = b;
  return true;
}

}  // namespace

bool ReadBoard(const std::string& path, Board* board, std::string* error) {
  return ReadYamlCatching(
      path, "board", [&] { return ReadBoardFile(path, board, error); }, error);
}

bool WriteBoard(const std::string& path, const Board& board, std::string* error) {
  board.Check();
  const auto write = [&](cv::FileStorage& fs) {
    fs << "type" << board.type;
    if (board.IsCharuco()) {
      fs << "squares_x" << board.squares_x << "squares_y" << board.squares_y << "square_size"
         << board.square_size << "marker_size" << board.marker_size << "dictionary"
         << board.dictionary << "legacy_pattern" << (board.legacy_pattern ? 1 : 0) << "inverted"
         << (board.inverted ? 1 : 0);
      if (board.IsDoubleSided())
        fs << "back_first_marker_id" << board.back_first_marker_id << "thickness"
           << board.thickness;
    } else {
      fs << "inner_corners_x" << board.inner_corners_x << "inner_corners_y" << board.inner_corners_y
         << "square_size" << board.square_size;
    }
  };
  return WriteYamlFile(path, "board", write, error);
}

}  // namespace mvcap
