#include "apps/cli_util.h"

#include <sstream>

#include "apps/commands.h"

namespace mvcap {

std::vector<std::string> SplitCommaList(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

Take ReadTakeOrFail(const std::string& dir, bool verify_frames) {
  ReadTakeOptions options;
  options.verify_frames = verify_frames;
  Take take;
  std::string error;
  if (!ReadTake(dir, options, &take, &error)) throw CommandError{error};
  return take;
}

Rig ReadRigOrFail(const std::string& path) {
  Rig rig;
  std::string error;
  if (!ReadRig(path, &rig, &error)) throw CommandError{error};
  return rig;
}

}  // namespace mvcap
