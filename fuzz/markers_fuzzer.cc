// libFuzzer target: markers.json (ReadMarkers), then the check against a 100-vertex template
// and a 200-vertex scan.
#include <cstdint>

#include "deform/markers.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = mvcap::fuzz::WriteInput(data, size, "markers.json");
  std::vector<mvcap::MarkerPair> markers;
  std::string error;
  if (mvcap::ReadMarkers(path, &markers, &error)) mvcap::ValidateMarkers(markers, 100, 200, &error);
  return 0;
}
