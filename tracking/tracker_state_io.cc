#include "tracking/tracker_state_io.h"

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"

namespace mvcap {
namespace {

nlohmann::json VectorToJson(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

bool JsonToVector(const nlohmann::json& a, Eigen::VectorXd* v) {
  if (!a.is_array()) return false;
  v->resize(static_cast<int>(a.size()));
  for (size_t i = 0; i < a.size(); ++i) {
    if (!a[i].is_number()) return false;
    (*v)[static_cast<int>(i)] = a[i].get<double>();
  }
  return true;
}

bool ParseState(const nlohmann::json& j, int* frame, TrackerState* state) {
  if (!j.is_object() || !j.contains("frame") || !j["frame"].is_number_integer() || !j.contains("params") ||
      !JsonToVector(j["params"], &state->params))
    return false;
  *frame = j["frame"].get<int>();
  state->has_previous = j.contains("previous_params") && !j["previous_params"].is_null();
  if (state->has_previous && !JsonToVector(j["previous_params"], &state->previous_params)) return false;
  state->iou_history.clear();
  if (!j.contains("iou_history") || !j["iou_history"].is_array()) return false;
  for (const nlohmann::json& h : j["iou_history"]) {
    Eigen::VectorXd v;
    if (!JsonToVector(h, &v)) return false;
    state->iou_history.emplace_back(v.data(), v.data() + v.size());
  }
  return true;
}

}  // namespace

bool WriteTrackerState(const std::string& path, int frame, const TrackerState& state, std::string* error) {
  nlohmann::json j = {{"frame", frame}, {"params", VectorToJson(state.params)}};
  j["previous_params"] = state.has_previous ? VectorToJson(state.previous_params) : nlohmann::json(nullptr);
  j["iou_history"] = nlohmann::json::array();
  for (const std::vector<double>& h : state.iou_history) j["iou_history"].push_back(h);
  std::string ignored;
  return WriteFileAtomic(path, j.dump(1) + "\n", error ? error : &ignored);
}

bool ReadTrackerState(const std::string& path, int* frame, TrackerState* state, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    if (error) *error = path + ": cannot read the tracker state";
    return false;
  }
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !ParseState(j, frame, state)) {
    if (error) *error = path + ": not a tracker state (frame, params, previous_params, iou_history)";
    return false;
  }
  return true;
}

}  // namespace mvcap
