// libFuzzer target: TRC marker files (ReadTrc), truncated files allowed and not.
#include <cstdint>

#include "deform/trc.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = mvcap::fuzz::WriteInput(data, size, "markers.trc");
  for (bool allow : {false, true}) {
    mvcap::TrcReadOptions options;
    options.allow_truncated = allow;
    mvcap::TrcData trc;
    std::string warning, error;
    mvcap::ReadTrc(path, options, &trc, &warning, &error);
  }
  return 0;
}
