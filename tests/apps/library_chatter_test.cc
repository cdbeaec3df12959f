// Library chatter is kept off the terminal, but a crash while it is captured still shows the
// libraries' last lines (a sanitizer report, an assertion, an abort message) and names the crash.
// Each case runs in a gtest death-test child, whose stderr gtest collects and matches.

#include "apps/library_chatter.h"

#include <gtest/gtest.h>
#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <thread>

namespace mvcap {
namespace {

// POSIX regexes without REG_NEWLINE: '.' also matches a newline, so ".*" spans lines.
TEST(LibraryChatterDeathTest, AbortShowsTheCapturedCauseAndNamesTheSignal) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        BeginLibraryChatterCapture();
        std::fputs("libfoo: free(): invalid pointer\n", stderr);
        std::abort();
      },
      testing::KilledBySignal(SIGABRT),
      "libfoo: free\\(\\): invalid pointer.*mvcap: error: internal error: aborted \\(SIGABRT\\)");
}

TEST(LibraryChatterDeathTest, UncaughtExceptionInAThreadShowsItsText) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        BeginLibraryChatterCapture();
        std::fputs("libbar: a warning before it\n", stderr);
        std::thread([] { throw std::runtime_error("frame 7: no pixels"); }).join();
      },
      testing::KilledBySignal(SIGABRT),
      "libbar: a warning before it.*internal error: uncaught exception: frame 7: no pixels");
}

TEST(LibraryChatter, CapturedLinesStayOffTheTerminalAndTheLastIsKept) {
  testing::internal::CaptureStderr();
  BeginLibraryChatterCapture();
  std::fputs("libbaz: first\nlibbaz: the last @ 0x55d0beef line\n", stderr);
  std::fflush(stderr);
  EndLibraryChatterCapture();
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  EXPECT_EQ(LastLibraryMessage(), "libbaz: the last line");
}

}  // namespace
}  // namespace mvcap
