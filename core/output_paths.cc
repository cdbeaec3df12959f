#include "core/output_paths.h"

#include <filesystem>

namespace fs = std::filesystem;

namespace mvcap {
namespace {

// True when `inner` is `outer` or lies below it (both resolved).
bool IsWithin(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin(), o = outer.begin();
  for (; o != outer.end(); ++o, ++i) {
    if (o->empty()) continue;  // a trailing separator
    if (i == inner.end() || *i != *o) return false;
  }
  return true;
}

}  // namespace

std::string ResolvedPath(const std::string& path) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(path, ec), ec);
  if (ec) p = fs::absolute(path, ec).lexically_normal();
  std::string s = p.string();
  while (s.size() > 1 && s.back() == '/') s.pop_back();
  return s;
}

bool CheckOutputApartFromInputs(const NamedPath& output, const std::vector<NamedPath>& inputs,
                                std::string* error) {
  if (output.path.empty()) return true;
  const fs::path out = ResolvedPath(output.path);
  for (const NamedPath& in : inputs) {
    if (in.path.empty()) continue;
    const fs::path p = ResolvedPath(in.path);
    const char* relation = nullptr;
    if (out == p)
      relation = "is";
    else if (IsWithin(p, out))
      relation = "contains";
    else if (IsWithin(out, p))
      relation = "lies inside";
    if (!relation) continue;
    *error = output.option + " " + output.path + " " + relation + " the input " + in.option + " " +
             in.path + ": writing it would destroy that input; choose another output";
    return false;
  }
  return true;
}

}  // namespace mvcap
