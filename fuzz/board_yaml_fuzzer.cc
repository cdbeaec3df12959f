// libFuzzer target: board.yaml (ReadBoard) and the print-size check of `mvcap board`.
#include <cstdint>

#include "calibration/board.h"
#include "calibration/board_image.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = mvcap::fuzz::WriteInput(data, size, "board.yaml");
  mvcap::Board board;
  std::string error;
  if (mvcap::ReadBoard(path, &board, &error)) {
    mvcap::CheckPrintSize(board, 2400, 0.01, &error);
    board.SizeM();
  }
  return 0;
}
