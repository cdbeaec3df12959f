// libFuzzer target: rig.yaml (ReadRig), and writing back what was read.
#include <cstdint>

#include "calibration/rig.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = mvcap::fuzz::WriteInput(data, size, "rig.yaml");
  mvcap::Rig rig;
  std::string error;
  if (mvcap::ReadRig(path, &rig, &error))
    mvcap::WriteRig((mvcap::fuzz::ScratchDir() / "out.yaml").string(), rig, &error);
  return 0;
}
