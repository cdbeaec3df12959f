#pragma once
/// Writing outputs safely: write to a temporary name beside the target, then rename it into
/// place, so a failure never leaves a half-written file or replaces a good one.

#include <string>

namespace mvcap {

/// "<path>.tmp-<pid>": a temporary name in the same folder (so rename is atomic).
std::string TemporaryPathFor(const std::string& path);

/// Renames `tmp` to `path` (replacing it atomically). On failure removes `tmp`, sets
/// `error` to "<path>: cannot rename into place: <reason>" and returns false.
bool RenameIntoPlace(const std::string& tmp, const std::string& path, std::string* error);

}  // namespace mvcap
