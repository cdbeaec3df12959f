#pragma once
/// The bytes of one fuzz input as a file, for readers that take a path: written to a fixed name
/// with the reader's extension in a per-process folder under $TMPDIR (or /tmp), replaced by
/// every input.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace mvcap::fuzz {

/// A per-process scratch folder, created on first use.
inline const std::filesystem::path& ScratchDir() {
  static const std::filesystem::path dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::filesystem::path d = std::filesystem::path(tmp && *tmp ? tmp : "/tmp") /
                              ("mvcap-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

/// Writes `size` bytes to ScratchDir()/name and returns its path.
inline std::string WriteInput(const uint8_t* data, size_t size, const std::string& name) {
  const std::string path = (ScratchDir() / name).string();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

/// Splits an input at the first "\n---8<---\n" line into two files' contents (the second is
/// empty when there is none), for readers of a pair of files.
inline std::pair<std::string, std::string> SplitInput(const uint8_t* data, size_t size) {
  const std::string s(reinterpret_cast<const char*>(data), size);
  const std::string sep = "\n---8<---\n";
  const size_t at = s.find(sep);
  if (at == std::string::npos) return {s, std::string()};
  return {s.substr(0, at), s.substr(at + sep.size())};
}

}  // namespace mvcap::fuzz
