// `mvcap fixtures --out DIR`: regenerates the embedded fixtures (testdata/) bit-for-bit.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "studio/fixtures.h"

namespace mvcap {

void RegisterFixturesCommand(CLI::App& app) {
  auto out = std::make_shared<std::string>();
  auto threads = std::make_shared<int>(2);
  CLI::App* cmd = app.add_subcommand(
      "fixtures", "Regenerate the synthetic studio's fixtures (rig, takes, bodies, ground truth)");
  cmd->add_option("--out", *out, "Output folder (replaced only when generation succeeds)")
      ->required();
  cmd->add_option("--threads", *threads, "Rendering threads (the output does not depend on it)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  cmd->callback([out, threads] {
    FixtureOptions options;
    options.threads = *threads;
    FixtureReport report;
    WriteOutputFolder(*out, [&](const std::string& dir) {
      std::string error;
      if (!GenerateFixtures(dir, options, &report, &error)) throw CommandError{error};
    });
    spdlog::info("{}", report.BriefReport());
  });
}

}  // namespace mvcap
