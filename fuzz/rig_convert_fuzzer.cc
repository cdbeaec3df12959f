// libFuzzer targets: every format `mvcap rig convert` reads other than rig.yaml, one binary per
// format (MVCAP_FUZZ_RIG_FORMAT: 1 = EasyMocap intri.yml + extri.yml split at a "---8<---"
// line, 2 = anipose / caliscope TOML, 3 = Qualisys .qca.txt). What is read is written back as
// rig.yaml.
#include <cstdint>

#include "calibration/rig_convert.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvcap;
  std::string path;
  RigFormat format;
#if MVCAP_FUZZ_RIG_FORMAT == 1
  const auto [intri, extri] = fuzz::SplitInput(data, size);
  fuzz::WriteInput(reinterpret_cast<const uint8_t*>(intri.data()), intri.size(), "intri.yml");
  fuzz::WriteInput(reinterpret_cast<const uint8_t*>(extri.data()), extri.size(), "extri.yml");
  path = (fuzz::ScratchDir() / "intri.yml").string();
  format = RigFormat::kEasyMocap;
#elif MVCAP_FUZZ_RIG_FORMAT == 2
  path = fuzz::WriteInput(data, size, "camera_array.toml");
  format = RigFormat::kCameraArrayToml;
#else
  path = fuzz::WriteInput(data, size, "Calib.qca.txt");
  format = RigFormat::kQualisysQca;
#endif
  RigConvertOptions options;
  options.image_width = 640;
  options.image_height = 480;
  Rig rig;
  std::string error;
  if (ReadRigAs(path, format, options, &rig, &error))
    WriteRigAs((fuzz::ScratchDir() / "out.yaml").string(), RigFormat::kMvcapYaml, rig, &error);
  return 0;
}
