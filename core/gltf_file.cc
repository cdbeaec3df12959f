#include "core/gltf_file.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <system_error>
#include <vector>

namespace mvcap {
namespace {

namespace fs = std::filesystem;

// tinygltf's ReadWholeFile with the checks of kMaxGltfFileBytes: a regular file, not too large.
bool CheckedReadWholeFile(std::vector<unsigned char>* out, std::string* err,
                          const std::string& path, void*) {
  std::error_code ec;
  const auto report = [&](const std::string& why) {
    if (err) *err += path + ": " + why + "\n";
    return false;
  };
  if (!fs::is_regular_file(path, ec)) return report("not a regular file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) return report("cannot read its size: " + ec.message());
  if (size == 0) return report("empty");
  if (size > kMaxGltfFileBytes) return report("larger than 4 GiB");
  std::ifstream in(path, std::ios::binary);
  out->resize(static_cast<size_t>(size));
  if (!in.read(reinterpret_cast<char*>(out->data()), static_cast<std::streamsize>(size)))
    return report("cannot read it");
  return true;
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

bool LoadGltfFile(const std::string& path, tinygltf::Model* model, std::string* error) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    *error = path + ": no such file";
    return false;
  }
  tinygltf::TinyGLTF loader;
  loader.SetFsCallbacks({&tinygltf::FileExists, &tinygltf::ExpandFilePath, &CheckedReadWholeFile,
                         &tinygltf::WriteWholeFile, nullptr});
  std::string err, warn;
  bool ok = false;
  try {  // tinygltf throws on some malformed files (its JSON parser, allocations)
    ok = Lower(fs::path(path).extension().string()) == ".gltf"
             ? loader.LoadASCIIFromFile(model, &err, &warn, path)
             : loader.LoadBinaryFromFile(model, &err, &warn, path);
  } catch (const std::exception& e) {
    err = e.what();
    ok = false;
  }
  if (!ok) {
    const std::string first = err.substr(0, err.find('\n'));
    *error = path + ": not a readable glTF 2.0 file" + (first.empty() ? "" : ": " + first);
  }
  return ok;
}

}  // namespace mvcap
