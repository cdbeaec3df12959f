#pragma once
/// Refusing dangerous output paths: an output that is, contains or lies inside an input would
/// overwrite or delete that input when the output is replaced.

#include <string>
#include <vector>

namespace mvcap {

/// A path given on the command line, with the option that named it ("--take").
struct NamedPath {
  std::string option;
  std::string path;
};

/// `path` made absolute with symlinks, "." and ".." resolved; the part that does not exist yet
/// is appended to its longest existing ancestor (std::filesystem::weakly_canonical).
std::string ResolvedPath(const std::string& path);

/// False with one line naming both when the output is one of `inputs`, contains one (the input
/// lies in the output folder) or lies inside one (an input folder). Empty paths are skipped.
bool CheckOutputApartFromInputs(const NamedPath& output, const std::vector<NamedPath>& inputs,
                                std::string* error);

}  // namespace mvcap
