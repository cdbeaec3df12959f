#pragma once
/// The folders the console was started with, and the only files it serves: a request names a
/// folder by its index and a path relative to it; anything that leaves the folder (a `..`
/// component, an absolute path, a symbolic link pointing out) is not found.

#include <optional>
#include <string>
#include <vector>

namespace mvcap {

class ServedFolders {
 public:
  /// Adds a folder (made absolute and canonical). Returns its index, or -1 with a message when
  /// it is not an existing directory.
  int Add(const std::string& dir, std::string* error);

  /// The canonical absolute path of folder `index` ("" when out of range).
  std::string Folder(int index) const;
  int size() const { return static_cast<int>(folders_.size()); }

  /// The regular file at `relative` inside folder `index`, canonical, or nullopt when the index
  /// is out of range, `relative` is empty or absolute, has a `..` component, or resolves (through
  /// symbolic links) to a path outside the folder or to something that is not a regular file.
  std::optional<std::string> Resolve(int index, const std::string& relative) const;

 private:
  std::vector<std::string> folders_;
};

}  // namespace mvcap
