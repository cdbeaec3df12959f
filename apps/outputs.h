#pragma once
/// How the subcommands write their outputs (docs/conventions.md, "Outputs"): refuse an output
/// that would destroy an input, stage the whole output, swap it in at the end.

#include <memory>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "core/output_paths.h"
#include "core/staged_output.h"

namespace mvcap {

/// Bad usage (exit 2) when `output` is, contains or lies inside one of `inputs`.
void RefuseOutputOverInputs(const NamedPath& output, const std::vector<NamedPath>& inputs);

/// Starts staging the output folder `out` (core/staged_output.h). A target that is a file, or a
/// non-empty folder that is not an mvcap output, is bad usage (exit 2); other failures exit 1.
std::unique_ptr<StagedFolder> StageOutputFolder(const std::string& out);

/// Stages the output folder `out` (StageOutputFolder), runs `write(staging_folder)`, and commits:
/// errors thrown by `write` name the target instead of the staging folder; the target is
/// replaced only when `write` returned and every file is complete.
template <class WriteFn>
void WriteOutputFolder(const std::string& out, WriteFn&& write);

/// Commits a staged output; throws CommandError (exit 1) with the reason when it cannot.
void CommitOutput(StagedFolder& staged);
void CommitOutput(StagedFiles& staged);

template <class WriteFn>
void WriteOutputFolder(const std::string& out, WriteFn&& write) {
  const std::unique_ptr<StagedFolder> staged = StageOutputFolder(out);
  try {
    write(staged->path());
  } catch (CommandError& e) {
    e.message = staged->InTermsOfTarget(e.message);
    throw;
  }
  CommitOutput(*staged);
}

}  // namespace mvcap
