#include "calibration/board_image.h"

#include <cmath>
#include <cstdio>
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
  if (board.IsCharuco())
    dict = cv::aruco::getPredefinedDictionary(Board::DictionaryId(board.dictionary));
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
  std::string error;
  if (!CheckPrintSize(board, dpi, margin_m, &error)) throw std::invalid_argument(error);
  const int pps = std::max(2, static_cast<int>(std::lround(board.square_size / 0.0254 * dpi)));
  const cv::Mat pattern = RenderBoardImage(board, pps, side);
  const int margin = static_cast<int>(std::lround(margin_m / 0.0254 * dpi));
  cv::Mat page(pattern.rows + 2 * margin, pattern.cols + 2 * margin, CV_8UC1,
               cv::Scalar(board.inverted ? 0 : 255));
  pattern.copyTo(page(cv::Rect(margin, margin, pattern.cols, pattern.rows)));
  return page;
}

bool CheckPrintSize(const Board& board, int dpi, double margin_m, std::string* error) {
  const Eigen::Vector2d size_m = board.SizeM();
  const auto page_px = [&](double dots_per_inch) {
    const double pps = std::max(2.0, std::round(board.square_size / 0.0254 * dots_per_inch));
    const double margin = std::round(margin_m / 0.0254 * dots_per_inch);
    const Eigen::Vector2d squares = size_m / board.square_size;
    return Eigen::Vector2d(squares.x() * pps + 2 * margin, squares.y() * pps + 2 * margin);
  };
  const auto fits = [&](const Eigen::Vector2d& px) {
    return px.maxCoeff() <= kMaxPrintSidePx && px.x() * px.y() <= kMaxPrintPixels;
  };
  const Eigen::Vector2d px = page_px(dpi);
  if (fits(px)) return true;
  int best = 0;
  for (int d = dpi - 1; d >= 10 && best == 0; d = d > 100 ? d * 9 / 10 : d - 1)
    if (fits(page_px(d))) best = d;
  char buf[320];
  std::snprintf(
      buf, sizeof(buf),
      "board: a %.0f x %.0f mm board (+%.0f mm margin) at %d dpi is a %.0f x %.0f px page, "
      "more than the %.0f megapixels (%.0f px a side) an image can hold; %s",
      1000 * size_m.x(), 1000 * size_m.y(), 1000 * margin_m, dpi, px.x(), px.y(),
      kMaxPrintPixels / 1e6, kMaxPrintSidePx,
      best > 0 ? ("use --dpi " + std::to_string(best) + " or less").c_str()
               : "the board is too large to print");
  *error = buf;
  return false;
}

}  // namespace mvcap
