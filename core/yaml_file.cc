#include "core/yaml_file.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string_view>
#include <system_error>

#include "core/atomic_file.h"

namespace mvcap {
namespace {

constexpr std::string_view kByteOrderMark = "\xEF\xBB\xBF";

/// One line of the text without its '\n' (and without a trailing '\r').
struct Line {
  std::string_view text;
  int number = 0;  // 1-based
};

/// The line's content after its leading spaces.
std::string_view Content(std::string_view line) {
  const size_t first = line.find_first_not_of(' ');
  return first == std::string_view::npos ? std::string_view() : line.substr(first);
}

/// A line OpenCV skips between tokens: only spaces, or a '#' comment.
bool IsBlank(std::string_view content) { return content.empty() || content.front() == '#'; }

/// A "---" line with nothing after it but spaces or a comment.
bool IsBareDocumentStart(std::string_view content) {
  if (content.substr(0, 3) != "---") return false;
  return IsBlank(Content(content.substr(3)));
}

bool StartsKeyOrItem(std::string_view line) {
  const unsigned char c = static_cast<unsigned char>(line.front());
  if (std::isalnum(c) || c == '_') return true;
  return c == '-' && (line.size() == 1 || line[1] == ' ');
}

/// "<name>:<line>: " with the line counted in the file's own text.
std::string At(const std::string& name, int line, int header_lines) {
  return name + ":" + std::to_string(std::max(1, line - header_lines)) + ": ";
}

/// Splits at '\n' as OpenCV's line reader does; a '\r' before the '\n' is dropped.
template <typename Visit>
bool ForEachLine(std::string_view text, Visit visit) {
  int number = 0;
  size_t begin = 0;
  while (begin < text.size()) {
    size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(begin, end - begin);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (!visit(Line{line, ++number})) return false;
    begin = end + 1;
  }
  return true;
}

/// Before the first collection: blank lines, comments, directives and at most one bare "---";
/// then the first collection's first line, which must start at column 0 with a key or "- ".
/// After it: no line may start a second document ("---") or end the first ("...").
class DocumentChecker {
 public:
  DocumentChecker(const std::string& name, int header_lines)
      : name_(name), header_lines_(header_lines) {}

  bool Visit(const Line& line, std::string* error) {
    const std::string_view content = Content(line.text);
    if (IsBlank(content)) return true;
    return in_collection_ ? CheckLaterLine(line, content, error)
                          : CheckLeadingLine(line, content, error);
  }

  bool Finish(int last_line, std::string* error) const {
    if (in_collection_) return true;
    *error = Where(last_line) + "no YAML collection in the file";
    return false;
  }

 private:
  std::string Where(int line) const { return At(name_, line, header_lines_); }

  bool CheckLeadingLine(const Line& line, std::string_view content, std::string* error) {
    if (content.front() == '%') return true;
    if (content.substr(0, 3) == "---") {
      if (!IsBareDocumentStart(content)) {
        *error = Where(line.number) + "content after \"---\" on the same line is not supported";
        return false;
      }
      if (seen_document_start_) {
        *error = Where(line.number) + "a second \"---\" before the first collection";
        return false;
      }
      seen_document_start_ = true;
      return true;
    }
    if (content.size() != line.text.size() || !StartsKeyOrItem(content)) {
      *error = Where(line.number) +
               "the top-level collection must start at column 0 with a key or a '- ' item "
               "(indented, flow, tagged or anchored top levels are not supported)";
      return false;
    }
    in_collection_ = true;
    return true;
  }

  bool CheckLaterLine(const Line& line, std::string_view content, std::string* error) const {
    if (content.substr(0, 3) == "---" || content.substr(0, 3) == "...") {
      *error = Where(line.number) + "a line starting with \"" + std::string(content.substr(0, 3)) +
               "\" (a second YAML document) is not supported";
      return false;
    }
    return true;
  }

  const std::string& name_;
  int header_lines_ = 0;
  bool seen_document_start_ = false;
  bool in_collection_ = false;
};

bool ReadWholeFile(const std::string& path, std::string* text, std::string* error) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    *error = path + ": does not exist";
    return false;
  }
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) {
    *error = path + ": cannot read: " + ec.message();
    return false;
  }
  if (size > kMaxYamlFileBytes) {
    *error = path + ": " + std::to_string(size) + " bytes is more than the " +
             std::to_string(kMaxYamlFileBytes) + " a YAML file may have";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot read: " + std::strerror(errno);
    return false;
  }
  text->assign(static_cast<size_t>(size), '\0');
  in.read(text->data(), static_cast<std::streamsize>(size));
  text->resize(static_cast<size_t>(in.gcount()));
  if (in.bad()) {
    *error = path + ": cannot read: " + std::strerror(errno);
    return false;
  }
  return true;
}

}  // namespace

bool CheckYamlText(const std::string& text, const std::string& name, std::string* error,
                   int header_lines) {
  if (text.size() > kMaxYamlFileBytes) {
    *error = name + ": " + std::to_string(text.size()) + " bytes is more than the " +
             std::to_string(kMaxYamlFileBytes) + " a YAML file may have";
    return false;
  }
  std::string_view body(text);
  if (body.substr(0, kByteOrderMark.size()) == kByteOrderMark)
    body.remove_prefix(kByteOrderMark.size());
  if (body.substr(0, 5) != "%YAML") {
    *error = At(name, 1, 0) + "not an OpenCV YAML file (it must start with %YAML:1.0)";
    return false;
  }
  const size_t nul = text.find('\0');
  if (nul != std::string::npos) {
    const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + nul, '\n'));
    *error = At(name, line, header_lines) + "a NUL byte (not a text file)";
    return false;
  }
  DocumentChecker checker(name, header_lines);
  int last_line = 1;
  const bool lines_ok = ForEachLine(body, [&](const Line& line) {
    last_line = line.number;
    return checker.Visit(line, error);
  });
  return lines_ok && checker.Finish(last_line, error);
}

bool OpenYamlText(const std::string& text, const std::string& name, cv::FileStorage* fs,
                  std::string* error, int header_lines) {
  if (!CheckYamlText(text, name, error, header_lines)) return false;
  try {
    if (!fs->open(text,
                  cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML)) {
      *error = name + ": not a valid OpenCV YAML file";
      return false;
    }
  } catch (const cv::Exception& e) {
    *error = name + ": not a valid OpenCV YAML file (" + e.err + ")";
    return false;
  } catch (const std::exception& e) {
    // OpenCV 4.6 lets std::length_error and std::bad_alloc out of its parser on some inputs.
    *error = name + ": not a valid OpenCV YAML file (" + e.what() + ")";
    return false;
  }
  return true;
}

bool OpenYamlFile(const std::string& path, cv::FileStorage* fs, std::string* error) {
  std::string text;
  if (!ReadWholeFile(path, &text, error)) return false;
  return OpenYamlText(text, path, fs, error);
}

std::string UnreadableYamlMessage(const std::string& path, const std::string& kind,
                                  const std::string& what) {
  return path + ": not a readable " + kind + " file (" + what.substr(0, what.find('\n')) + ")";
}

bool WriteYamlFile(const std::string& path, const std::string& kind,
                   const std::function<void(cv::FileStorage& fs)>& write, std::string* error) {
  const std::string tmp = TemporaryPathFor(path);
  try {
    cv::FileStorage fs(tmp, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) {
      *error = path + ": cannot write " + kind + " file";
      return false;
    }
    write(fs);
    fs.release();
  } catch (const cv::Exception& e) {
    DiscardTemporary(tmp);
    *error = path + ": cannot write " + kind + " file (" + e.msg + ")";
    return false;
  }
  return RenameIntoPlace(tmp, path, error);
}

}  // namespace mvcap
