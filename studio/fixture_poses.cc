#include "studio/fixture_poses.h"

#include <fstream>
#include <nlohmann/json.hpp>

namespace mvcap {
namespace {

// One frame object of poses.json; throws nlohmann::json::exception or std::invalid_argument.
FixturePose ParsePose(const nlohmann::json& pj) {
  FixturePose out;
  out.frame = pj.at("frame").get<int>();
  const nlohmann::json& t = pj.at("root_translation");
  if (t.size() != 3) throw std::invalid_argument("root_translation needs 3 numbers");
  out.pose.root_translation =
      Eigen::Vector3d(t[0].get<double>(), t[1].get<double>(), t[2].get<double>());
  for (const nlohmann::json& q : pj.at("local_rotations_wxyz")) {
    if (q.size() != 4) throw std::invalid_argument("a rotation needs 4 numbers (w, x, y, z)");
    out.pose.local_rotations.push_back(Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(),
                                                          q[2].get<double>(), q[3].get<double>()));
  }
  return out;
}

}  // namespace

bool ReadFixturePoses(const std::string& path, std::vector<FixturePose>* poses,
                      std::string* error) {
  poses->clear();
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot open the fixture poses";
    return false;
  }
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    for (const nlohmann::json& pj : j.at("frames")) poses->push_back(ParsePose(pj));
  } catch (const std::exception& e) {
    poses->clear();
    *error = path + ": malformed fixture poses (" + e.what() + ")";
    return false;
  }
  return true;
}

}  // namespace mvcap
