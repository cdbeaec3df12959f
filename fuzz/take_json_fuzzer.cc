// libFuzzer target: take.json (ReadTakeJson).
#include <cstdint>

#include "capture/take.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = mvcap::fuzz::WriteInput(data, size, "take.json");
  mvcap::Take take;
  std::string error;
  mvcap::ReadTakeJson(path, &take, &error);
  return 0;
}
