#pragma once
/// Subcommands of the `mvcap` command. Each file cmd_<name>.cc defines one Register function that
/// adds its subcommand to the app; apps/mvcap.cc calls them all.

#include <string>

namespace CLI {
class App;
}

namespace mvcap {

/// Thrown by a subcommand to end the program with "mvcap: error: <message>" and exit status 1.
struct CommandError {
  std::string message;
};

void RegisterDemoCommand(CLI::App& app);
void RegisterFixturesCommand(CLI::App& app);
void RegisterCaptureCommand(CLI::App& app);
void RegisterCamerasCommand(CLI::App& app);
void RegisterBoardCommand(CLI::App& app);
void RegisterCalibrateCommand(CLI::App& app);
void RegisterRigCommand(CLI::App& app);
void RegisterAnimateCommand(CLI::App& app);
void RegisterTrackCommand(CLI::App& app);
void RegisterSilhouettesCommand(CLI::App& app);
void RegisterBlenderCommand(CLI::App& app);
void RegisterTextureCommand(CLI::App& app);
void RegisterConsoleCommand(CLI::App& app);  // when built with MVCAP_WITH_CONSOLE

}  // namespace mvcap
