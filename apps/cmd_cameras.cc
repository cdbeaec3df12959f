// mvcap cameras: list V4L2 and Aravis (GigE Vision / USB3 Vision) devices with their modes.

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "capture/source_spec.h"

namespace mvcap {

void RegisterCamerasCommand(CLI::App& app) {
  auto no_modes = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand("cameras", "List V4L2 and Aravis cameras with their modes");
  cmd->add_flag("--no-modes", *no_modes, "Only list devices (do not open them)");
  cmd->callback([no_modes] {
    const auto cameras = ListCameras(!*no_modes);
    if (cameras.empty())
      std::printf(
          "no cameras found (V4L2: /dev/video*; Aravis: GigE Vision discovery, USB3 Vision)\n");
    for (const CameraInfo& c : cameras) {
      std::printf("%s:%s  %s  serial %s  [%s]\n", c.kind.c_str(), c.id.c_str(), c.model.c_str(),
                  c.serial.empty() ? "-" : c.serial.c_str(), c.protocol.c_str());
      for (const std::string& m : c.modes) std::printf("    %s\n", m.c_str());
    }
  });
}

}  // namespace mvcap
