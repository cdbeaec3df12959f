#pragma once
/// Writing outputs safely: write to a temporary name beside the target, then rename it into
/// place, so a failure never leaves a half-written file or replaces a good one.
/// (deform/ depends on no other module, so it keeps its own copy of capture/atomic_file.h.)

#include <string>

namespace mvcap {
namespace deform_io {
/// "<path>.tmp-<pid>": a temporary name in the same folder (so rename is atomic).
std::string TemporaryPathFor(const std::string& path);

/// Renames `tmp` to `path` (replacing it atomically). On failure removes `tmp`, sets
/// `error` to "<path>: cannot rename into place: <reason>" and returns false.
bool RenameIntoPlace(const std::string& tmp, const std::string& path, std::string* error);
}  // namespace deform_io
}  // namespace mvcap
