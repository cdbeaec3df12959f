#pragma once
/// Running one part of a take's stage (stage_plan.h): the stage's mvcap subcommand as a child
/// process into a staging folder, or the merge of its chunks (in this process; texture's merge is
/// the subcommand `mvcap texture --fuse`); then the staging folder renamed to
/// the part's output folder and, last, the part's manifest (manifest.h). A part killed at any
/// point leaves no new manifest: its staging folder is never read, and the next run redoes it.

#include <string>
#include <vector>

#include "pipeline/pipeline_spec.h"
#include "pipeline/stage_plan.h"

namespace mvcap {

struct PartRunOptions {
  /// The mvcap program that runs the stage subcommands (default: this program).
  std::string mvcap_exe;
  /// Redo the part even when its manifest matches.
  bool force = false;
};

enum class PartOutcome { kUpToDate, kDone, kFailed };

/// What happened to one part.
struct PartResult {
  PartOutcome outcome = PartOutcome::kFailed;
  double seconds = 0;   ///< wall time of the work (0 when up to date)
  std::string message;  ///< failure: one line "take T: part: reason"; otherwise why it ran
  std::string BriefReport() const;
};

/// The stage subcommand's arguments for a part that is not a merge, or texture's merge (without
/// --out), e.g.
/// {"track", "--take", T, "--rig", R, "--first-frame", "0", "--max-frames", "8", ...}. False with
/// `error` when an input it needs is missing (animate without a scan).
bool StageArguments(const TakeSpec& take, const StagePlan& plan, int part,
                    std::vector<std::string>* args, std::string* error);

/// The key the part's manifest must hold to be up to date (manifest.h): command line, content
/// hashes of its inputs, upstream output digests, frame range, version. False with `error` when
/// an input cannot be hashed or an upstream stage or chunk has no manifest.
bool PartKey(const TakeSpec& take, const StagePlan& plan, int part, nlohmann::json* key,
             std::string* error);

/// True when the part's manifest matches its current key and its outputs are present; otherwise
/// false with `why` (no manifest, inputs changed, an output missing, an upstream not done).
bool PartUpToDate(const TakeSpec& take, const StagePlan& plan, int part, std::string* why);

/// Runs the part unless it is up to date (or `options.force`). Never throws on bad input: a
/// failed stage gives kFailed with the last line the subcommand printed.
PartResult RunPart(const TakeSpec& take, const StagePlan& plan, int part,
                   const PartRunOptions& options);

}  // namespace mvcap
