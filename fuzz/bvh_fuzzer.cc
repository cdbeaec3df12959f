// libFuzzer target: BVH (ReadBvh), then every frame's joint transforms.
#include <cstdint>

#include "deform/bvh.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = mvcap::fuzz::WriteInput(data, size, "motion.bvh");
  mvcap::BvhMotion motion;
  std::string error;
  if (mvcap::ReadBvh(path, &motion, &error))
    for (int f = 0; f < motion.num_frames(); ++f) motion.WorldFromJoint(f);
  return 0;
}
