#pragma once
/// Subcommands of the `mvcap` command. Each file cmd_<name>.cc defines one Register function that
/// adds its subcommand to the app; apps/mvcap.cc calls them all.

#include <string>

namespace CLI {
class App;
}

namespace mvcap {

/// Thrown by a subcommand to end the program with "mvcap: error: <message>" and exit status
/// `exit_code` (1: the run failed; 2: bad usage, found before any work).
struct CommandError {
  std::string message;
  int exit_code = 1;
};

/// Ends the program with "mvcap: error: <message>" and exit status 2 (bad usage).
[[noreturn]] inline void UsageError(const std::string& message) { throw CommandError{message, 2}; }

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
