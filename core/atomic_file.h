#pragma once
/// Writing one output file safely: write to a temporary name beside the target, check every
/// write (including fsync and close), then rename it into place, so a failure never leaves a
/// half-written file or replaces a good one. Whole command outputs use core/staged_output.h.

#include <string>
#include <string_view>

namespace mvcap {

/// "<path>.tmp-<pid>": a temporary name in the same folder (so rename is atomic).
std::string TemporaryPathFor(const std::string& path);

/// "<path>.tmp-<pid><ext>" (ext = the extension of `path`, with its dot; none when it has none):
/// for writers that choose the format by the file name's extension (OpenCV, OpenMesh, FFmpeg,
/// Blender's exporters).
std::string TemporaryPathKeepingExtension(const std::string& path);

/// Removes the temporary file `tmp` after a failed write, ignoring any error of its own: the
/// write's error is the one the caller reports, and a cleanup that throws (the name taken by a
/// folder that is not empty, a permission) must not replace it.
void DiscardTemporary(const std::string& tmp);

/// Flushes `path` to the disk (fsync). False with "<path>: cannot write: <reason>" in `error`
/// when the file cannot be opened or the file system reports a write error (ENOSPC, EIO).
bool SyncFile(const std::string& path, std::string* error);

/// Syncs `tmp` (SyncFile) and renames it to `path` (replacing it atomically), then syncs the
/// folder. On failure removes `tmp`, sets `error` to "<path>: <reason>" and returns false.
bool RenameIntoPlace(const std::string& tmp, const std::string& path, std::string* error);

/// Writes `bytes` to `path` through a temporary name: every write(2), fsync and close checked;
/// an existing `path` is replaced only when all of it is on disk.
bool WriteFileAtomic(const std::string& path, std::string_view bytes, std::string* error);

/// Fails with "<dir>: the file system is full (N bytes free): ..." when the file system holding
/// `dir` has fewer than `min_free_bytes` left for this user. Libraries that write through
/// buffered streams or encoders (OpenCV, OpenMesh, FFmpeg) can lose the tail of a file on a full
/// disk without reporting it; an output is refused when the disk it was written to filled up.
bool CheckNotFull(const std::string& dir, std::string* error, long long min_free_bytes = 64 * 1024);

}  // namespace mvcap
