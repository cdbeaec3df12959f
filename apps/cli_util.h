#pragma once
/// Small pieces the subcommands share: comma-separated lists, and reading a take or a rig with
/// the failure as a CommandError (exit 1, the reader's one-line message naming the file).

#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/take.h"

namespace mvcap {

/// The non-empty items of a comma-separated list ("cam00,,cam02" -> {"cam00", "cam02"}; "" -> {}).
std::vector<std::string> SplitCommaList(const std::string& list);

/// Reads the take folder `dir` (capture/take.h); `verify_frames` false skips decoding every
/// frame's header (the stage decodes them anyway). Throws CommandError when it cannot be read.
Take ReadTakeOrFail(const std::string& dir, bool verify_frames);

/// Reads the rig file `path` (calibration/rig.h). Throws CommandError when it cannot be read.
Rig ReadRigOrFail(const std::string& path);

}  // namespace mvcap
