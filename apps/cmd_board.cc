// `mvcap board --board board.yaml --out board.png [--dpi N] [--margin-mm M]`: renders a board for
// printing. A double-sided board also writes its back next to it (board_back.png for board.png).

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <filesystem>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "calibration/board.h"
#include "calibration/board_image.h"
#include "calibration/calibration_report.h"

namespace mvcap {

void RegisterBoardCommand(CLI::App& app) {
  auto board_path = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto dpi = std::make_shared<int>(300);
  auto margin_mm = std::make_shared<double>(10.0);
  CLI::App* cmd =
      app.add_subcommand("board", "Render a calibration board (board.yaml) for printing");
  cmd->add_option("--board", *board_path, "board.yaml (ChArUco or chessboard)")->required();
  cmd->add_option("--out", *out, "Output image (PNG)")->required();
  cmd->add_option("--dpi", *dpi, "Printer resolution, dots per inch")
      ->capture_default_str()
      ->check(CLI::Range(10, 2400));
  cmd->add_option("--margin-mm", *margin_mm, "White margin on every side, mm")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 500.0));
  cmd->callback([=] {
    RefuseOutputOverInputs({"--out", *out}, {{"--board", *board_path}});
    Board board;
    std::string error;
    if (!ReadBoard(*board_path, &board, &error)) throw CommandError{error};
    if (!CheckPrintSize(board, *dpi, *margin_mm / 1000.0, &error))
      UsageError(*board_path + ": " + error);
    StagedFiles staged;
    const cv::Mat page = RenderBoardForPrint(board, *dpi, *margin_mm / 1000.0);
    if (!WriteImageAtomic(staged.Stage(*out), page, &error)) throw CommandError{error};
    const std::filesystem::path front(*out);
    const std::string back =
        (front.parent_path() / (front.stem().string() + "_back" + front.extension().string()))
            .string();
    if (board.IsDoubleSided()) {
      const cv::Mat back_page = RenderBoardForPrint(board, *dpi, *margin_mm / 1000.0, 1);
      if (!WriteImageAtomic(staged.Stage(back), back_page, &error)) throw CommandError{error};
    }
    CommitOutput(staged);
    if (board.IsDoubleSided()) {
      spdlog::info(
          "{}: back side (marker ids from {}); glue it behind {} turned about the vertical "
          "axis, its top-left corner behind the front's top-right corner, {:.1f} mm apart",
          back, board.back_first_marker_id, *out, 1000 * board.thickness);
    }
    const Eigen::Vector2d size = board.SizeM();
    spdlog::info(
        "{}: {} board {:.1f} x {:.1f} mm (+{:.0f} mm margin), {} x {} px at {} dpi; print at 100% "
        "scale "
        "and measure a square: it must be {:.2f} mm",
        *out, board.type, 1000 * size.x(), 1000 * size.y(), *margin_mm, page.cols, page.rows, *dpi,
        1000 * board.square_size);
  });
}

}  // namespace mvcap
