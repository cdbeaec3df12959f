#pragma once
/// Pictures of calibration boards: the exact texture (for the synthetic studio) and a printable
/// page.

#include <opencv2/core/mat.hpp>

#include "calibration/board.h"

namespace mvcap {

/// Renders the board's pattern exactly covering Board::SizeM(), margin-free: an 8-bit grey image
/// of Squares().x() * pixels_per_square columns and Squares().y() * pixels_per_square rows.
/// Texture pixel (c, r) (centre at (c, r), top-left pixel centre (0, 0)) covers the board-frame
/// square [c, c+1] x [r, r+1] * square_size / pixels_per_square at z = 0 (board.h's frame: x to
/// the right, y down), so the squares are aligned to the pixel grid and inner corner (i, j) of the
/// board lies on the pixel boundary at column/row (i+1) * pixels_per_square - 0.5 in the image
/// convention. Marker bits are sampled at pixel centres (exact when the marker side in pixels is a
/// multiple of the marker's bit count). Black is 0, white 255; `inverted` boards come out inverted.
/// `side` 1 renders the back of a double-sided board in its own frame (same layout, marker ids
/// from back_first_marker_id; see Board::BoardFromSide for where it lies on the board).
/// Throws std::invalid_argument when the board fails Check(), pixels_per_square < 2, or `side` is
/// not 0 (or 1 on a double-sided board).
cv::Mat RenderBoardImage(const Board& board, int pixels_per_square, int side = 0);

/// A printable page: the pattern at `dpi` dots per inch (square_size converted to pixels and
/// rounded) with a white margin of `margin_m` metres on every side (black for inverted boards, so
/// the outer squares keep their contrast). `side` as RenderBoardImage: print side 1 on the back
/// of side 0, turned about the vertical axis (the back's top-left corner behind the front's
/// top-right corner).
/// Throws std::invalid_argument when the board fails Check(), dpi < 10, margin_m < 0, or the
/// page fails CheckPrintSize.
cv::Mat RenderBoardForPrint(const Board& board, int dpi, double margin_m = 0.01, int side = 0);

/// Whether RenderBoardForPrint's page fits in memory and in a PNG: at most kMaxPrintSidePx
/// pixels a side and kMaxPrintPixels in all. Returns false with a one-line message giving the
/// board's size in mm, the page in pixels and the largest dpi that fits.
bool CheckPrintSize(const Board& board, int dpi, double margin_m, std::string* error);

constexpr double kMaxPrintSidePx = 1e6;  ///< libpng's default limit of a side
constexpr double kMaxPrintPixels = 1e9;  ///< 1 GB of 8-bit grey

}  // namespace mvcap
