#pragma once
/// Keeps library chatter (FFmpeg, OpenCV, libpng, OpenMesh, Ceres and anything else that writes
/// to file descriptor 2) off the terminal, so a failed run prints exactly one line on stderr,
/// `mvcap: error: ...`. While captured, descriptor 2 is a pipe drained by a thread that keeps the
/// last lines; the error line can carry the last one as its cause. With -v nothing is captured.

#include <cstdio>
#include <string>

namespace mvcap {

/// Starts capturing descriptor 2 (call once, before any library runs). Also turns OpenCV's own
/// logging down to errors and OpenMesh's omerr/omlog/omout off, so they are not even formatted.
void BeginLibraryChatterCapture();

/// Restores descriptor 2 and stops the thread; the captured lines stay readable. Idempotent.
void EndLibraryChatterCapture();

/// The terminal's stderr while chatter is captured (stderr otherwise): for mvcap's own output.
std::FILE* TerminalStderr();

/// The last non-empty line the libraries printed, with pointer addresses ("@ 0x55d0...")
/// removed and cut to 200 characters; empty when nothing was captured.
std::string LastLibraryMessage();

}  // namespace mvcap
