// libFuzzer target: timestamps/<camera>.csv and caliscope's timestamps.csv (both layouts).
#include <cstdint>
#include <sstream>

#include "capture/timestamps_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::string error;
  {
    std::istringstream in(text);
    std::vector<int64_t> times;
    mvcap::ReadTimestampsCsv(in, "timestamps/cam00.csv", "cam00", &times, &error);
  }
  // Four caliscope cameras whose videos have 0..4 frames (chosen by the input's size).
  std::vector<mvcap::TakeCamera> cameras(4);
  for (int c = 0; c < 4; ++c) {
    cameras[c].name = "cam_" + std::to_string(c);
    cameras[c].frames = static_cast<int64_t>((size + c) % 5);
  }
  std::istringstream in(text);
  bool found = false;
  std::string layout;
  mvcap::ReadCaliscopeTimestamps(in, "timestamps.csv", &cameras, &found, &layout, &error);
  return 0;
}
