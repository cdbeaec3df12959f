#include "calibration/board_image.h"

#include <cmath>
#include <opencv2/aruco.hpp>
#include <opencv2/core.hpp>
#include <stdexcept>

namespace mvcap {

cv::Mat RenderBoardImage(const Board& board, int pixels_per_square, int side) {
  board.Check();
  if (side < 0 || side >= board.NumSides())
    throw std::invalid_argument("RenderBoardImage: side must be 0, or 1 on a double-sided board");
  if (pixels_per_square < 2)
    throw std::invalid_argument("RenderBoardImage: pixels_per_square must be at least 2");
  const Eigen::Vector2i squares = board.Squares();
  const int pps = pixels_per_square;
  cv::Mat img(squares.y() * pps, squares.x() * pps, CV_8UC1, cv::Scalar(255));
  cv::Ptr<cv::aruco::Dictionary> dict;
  if (board.IsCharuco()) dict = cv::aruco::getPredefinedDictionary(Board::DictionaryId(board.dictionary));
  const double marker_px = board.marker_size / board.square_size * pps;
  const double offset_px = (pps - marker_px) / 2;
  int marker_id = board.FirstMarkerId(side);
  for (int j = 0; j < squares.y(); ++j) {
    for (int i = 0; i < squares.x(); ++i) {
      const cv::Rect square(i * pps, j * pps, pps, pps);
      bool black;
      if (board.IsCharuco()) {
        black = !board.SquareHasMarker(i, j);
      } else {
        black = (i + j) % 2 == 0;
      }
      if (black) {
        img(square).setTo(0);
        continue;
      }
      if (!board.IsCharuco()) continue;
      // Marker bits with a one-cell black border, one pixel per cell.
      cv::Mat bits;
      cv::aruco::drawMarker(dict, marker_id, dict->markerSize + 2, bits, 1);
      const int cells = dict->markerSize + 2;
      for (int r = 0; r < pps; ++r) {
        const double v = (r + 0.5 - offset_px) / marker_px;  // 0..1 inside the marker
        if (v < 0 || v >= 1) continue;
        for (int c = 0; c < pps; ++c) {
          const double u = (c + 0.5 - offset_px) / marker_px;
          if (u < 0 || u >= 1) continue;
          const int bc = std::min(cells - 1, static_cast<int>(u * cells));
          const int br = std::min(cells - 1, static_cast<int>(v * cells));
          img.at<uint8_t>(j * pps + r, i * pps + c) = bits.at<uint8_t>(br, bc);
        }
      }
      ++marker_id;
    }
  }
  if (board.inverted) img = 255 - img;
  return img;
}

cv::Mat RenderBoardForPrint(const Board& board, int dpi, double margin_m, int side) {
  board.Check();
  if (dpi < 10) throw std::invalid_argument("RenderBoardForPrint: dpi must be at least 10");
  if (margin_m < 0) throw std::invalid_argument("RenderBoardForPrint: margin must be >= 0");
  const int pps = std::max(2, static_cast<int>(std::lround(board.square_size / 0.0254 * dpi)));
  const cv::Mat pattern = RenderBoardImage(board, pps, side);
  const int margin = static_cast<int>(std::lround(margin_m / 0.0254 * dpi));
  cv::Mat page(pattern.rows + 2 * margin, pattern.cols + 2 * margin, CV_8UC1,
               cv::Scalar(board.inverted ? 0 : 255));
  pattern.copyTo(page(cv::Rect(margin, margin, pattern.cols, pattern.rows)));
  return page;
}

}  // namespace mvcap
