#pragma once
/// Opening a YAML file with OpenCV's FileStorage safely. Every reader of a user's YAML file
/// (rig.yaml, board.yaml, EasyMocap intri.yml / extri.yml, pipeline files) opens it here, never
/// with cv::FileStorage::open(path) directly.
///
/// OpenCV 4.6's YAML parser loops forever when a file's first block collection ends before the
/// end of the file and the rest starts with a '-' that is not "---": the loop between YAML
/// documents skips three characters and then neither advances nor fails. A first collection ends
/// early when it is indented (" a: 1" then a line at column 0), when a "..." line closes it,
/// when it is a flow collection ("{...}", "[...]") or when a tag or "--- " puts its first key
/// after column 0. CheckYamlText refuses all of these before OpenCV sees the text, so the only
/// way out of the first collection is the end of the file. The text is then handed to
/// FileStorage from memory, so what was checked is what is parsed.

#include <cstddef>
#include <exception>
#include <functional>
#include <opencv2/core.hpp>
#include <string>

namespace mvcap {

/// Largest YAML file a reader accepts, in bytes (mvcap's YAML files are a few KB to a few MB).
inline constexpr std::size_t kMaxYamlFileBytes = std::size_t{16} << 20;

/// Checks the whole text of a YAML file (`name` is the file named in the message) for what
/// OpenCV 4.6's FileStorage cannot parse safely. Refused, with "<name>:<line>: <reason>" in
/// `error` (line 1-based): more than kMaxYamlFileBytes; a NUL byte; a text that does not start
/// with "%YAML" (after a UTF-8 byte-order mark; OpenCV would parse it as JSON or XML, or not at
/// all); a first collection that does not start at column 0 of its own line with a key
/// (letter, digit, '_') or a "- " sequence item (flow collections, tags, anchors, content after
/// "---" on the same line); more than one "---" before it; any later line starting with "---"
/// or "..." (a second YAML document). Blank lines, '#' comments and '%' directives before the
/// first collection are skipped. Returns true when the text is safe to parse. `header_lines`
/// lines that the caller put in front of the file's own text (a "%YAML:1.0" header) are not
/// counted in the line numbers of messages.
bool CheckYamlText(const std::string& text, const std::string& name, std::string* error,
                   int header_lines = 0);

/// Checks `text` (CheckYamlText) and opens it in `fs` (READ from memory, YAML). False with one
/// line naming `name` in `error`: the check's reason, or "<name>: not a valid OpenCV YAML file
/// (<OpenCV's reason>)" when OpenCV's parser refuses it. Never throws for bad input.
bool OpenYamlText(const std::string& text, const std::string& name, cv::FileStorage* fs,
                  std::string* error, int header_lines = 0);

/// Reads the file at `path` (at most kMaxYamlFileBytes) and opens it with OpenYamlText. False
/// with "<path>: does not exist", "<path>: cannot read: <reason>", "<path>: N bytes is more than
/// the M a YAML file may have" or OpenYamlText's message.
bool OpenYamlFile(const std::string& path, cv::FileStorage* fs, std::string* error);

/// Writes a YAML file with OpenCV's FileStorage so that `path` is either as before or
/// complete: `write(fs)` fills a FileStorage (WRITE, YAML) opened on a temporary file beside
/// `path`, which then replaces `path` (RenameIntoPlace). False with "<path>: cannot write <kind>
/// file" (and OpenCV's reason when it threw) or RenameIntoPlace's message in `error`; the
/// temporary file is removed.
bool WriteYamlFile(const std::string& path, const std::string& kind,
                   const std::function<void(cv::FileStorage& fs)>& write, std::string* error);

/// "<path>: not a readable <kind> file (<the first line of `what`>)": the message for an
/// exception OpenCV's parser threw while reading `path`.
std::string UnreadableYamlMessage(const std::string& path, const std::string& kind,
                                  const std::string& what);

/// Calls `read()` (a reader of the YAML file at `path` returning false with `error` set) and
/// turns any std::exception it throws into false with UnreadableYamlMessage in `error`. OpenCV's
/// parser throws more than cv::Exception on malformed files (std::length_error from a corrupt
/// string length, found by fuzz/rig_yaml), so every reader of a user's YAML file runs in here.
template <typename Read>
bool ReadYamlCatching(const std::string& path, const std::string& kind, const Read& read,
                      std::string* error) {
  try {
    return read();
  } catch (const std::exception& e) {
    *error = UnreadableYamlMessage(path, kind, e.what());
    return false;
  }
}

}  // namespace mvcap
