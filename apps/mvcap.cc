// The mvcap command: one CLI11 subcommand per stage (see README.md).

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "apps/commands.h"
#include "apps/log.h"

namespace mvcap {
void RegisterRunCommand(CLI::App& app);    // apps/cmd_run.cc
void RegisterBatchCommand(CLI::App& app);  // apps/cmd_batch.cc
}  // namespace mvcap

int main(int argc, char** argv) {
  CLI::App app{"mvcap: multi-view capture to an animated laser-scanned avatar"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "mvcap 0.1.0");
  app.add_flag_callback("-v,--verbose", [] { mvcap::SetVerbose(true); }, "Debug log lines");
  mvcap::RegisterDemoCommand(app);
  mvcap::RegisterTrackCommand(app);
  mvcap::RegisterSilhouettesCommand(app);
  mvcap::RegisterFixturesCommand(app);
  mvcap::RegisterCaptureCommand(app);
  mvcap::RegisterCamerasCommand(app);
  mvcap::RegisterBoardCommand(app);
  mvcap::RegisterCalibrateCommand(app);
  mvcap::RegisterRigCommand(app);
  mvcap::RegisterAnimateCommand(app);
  mvcap::RegisterBlenderCommand(app);
  mvcap::RegisterTextureCommand(app);
  mvcap::RegisterRunCommand(app);
  mvcap::RegisterBatchCommand(app);
#ifdef MVCAP_WITH_CONSOLE
  mvcap::RegisterConsoleCommand(app);
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const mvcap::CommandError& e) {
    std::fprintf(stderr, "mvcap: error: %s\n", e.message.c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mvcap: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
