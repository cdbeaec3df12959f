#pragma once
/// How cameras are told to expose.

#include <optional>
#include <string>

namespace mvcap {

enum class TriggerMode {
  kFree,      ///< free-running at the configured frame rate
  kSoftware,  ///< one frame per software trigger (SoftwareTrigger fires all cameras together)
  kHardware,  ///< one frame per edge on a trigger input line (TriggerSource = LineN)
};

/// "free", "software", "hardware".
const char* TriggerModeName(TriggerMode mode);
/// Parses a TriggerModeName(); std::nullopt for anything else.
std::optional<TriggerMode> ParseTriggerMode(const std::string& name);

}  // namespace mvcap
