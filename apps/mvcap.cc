// The mvcap command: one CLI11 subcommand per stage (see README.md).

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "apps/commands.h"
#include "apps/library_chatter.h"
#include "apps/log.h"
#include "core/memory_reuse.h"

namespace mvcap {
void RegisterRunCommand(CLI::App& app);    // apps/cmd_run.cc
void RegisterBatchCommand(CLI::App& app);  // apps/cmd_batch.cc
}  // namespace mvcap
namespace {

bool VerboseRequested(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "-v") == 0 || std::strcmp(argv[i], "--verbose") == 0) return true;
  return false;
}

// The one error line; a run failure (not bad usage) carries the libraries' last message when
// the error does not already say it.
int ReportError(const std::string& message, int exit_code) {
  mvcap::EndLibraryChatterCapture();
  std::string line = message;
  const std::string cause = exit_code == 2 ? "" : mvcap::LastLibraryMessage();
  if (!cause.empty() && line.find(cause) == std::string::npos)
    line += " (last library message: " + cause + ")";
  std::fprintf(stderr, "mvcap: error: %s\n", line.c_str());
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  mvcap::KeepFreedMemoryForReuse();  // per-frame buffers are reused, not faulted in again
  CLI::App app{"mvcap: multi-view capture to an animated laser-scanned avatar"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "mvcap 0.1.0");
  app.add_flag_callback(
      "-v,--verbose", [] { mvcap::SetVerbose(true); }, "Debug log lines");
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
  // Library chatter stays off the terminal unless -v (apps/library_chatter.h).
  if (!VerboseRequested(argc, argv)) mvcap::BeginLibraryChatterCapture();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    mvcap::EndLibraryChatterCapture();
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    return ReportError(e.what(), 2);
  } catch (const mvcap::CommandError& e) {
    return ReportError(e.message, e.exit_code);
  } catch (const std::exception& e) {
    return ReportError(e.what(), 1);
  }
  mvcap::EndLibraryChatterCapture();
  return 0;
}
