#include "tracking/tracker_state_io.h"

#include <cmath>
#include <fstream>
#include <limits>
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

// Confidences with NaN as null (JSON has no NaN).
nlohmann::json ConfidencesToJson(const std::vector<double>& confidences) {
  nlohmann::json a = nlohmann::json::array();
  for (double c : confidences)
    a.push_back(std::isfinite(c) ? nlohmann::json(c) : nlohmann::json(nullptr));
  return a;
}

bool JsonToConfidences(const nlohmann::json& a, std::vector<double>* confidences) {
  confidences->clear();
  if (!a.is_array()) return false;
  for (const nlohmann::json& c : a) {
    if (!c.is_null() && !c.is_number()) return false;
    confidences->push_back(c.is_null() ? std::numeric_limits<double>::quiet_NaN()
                                       : c.get<double>());
  }
  return true;
}

bool ParseState(const nlohmann::json& j, int* frame, TrackerState* state) {
  if (!j.is_object() || !j.contains("frame") || !j["frame"].is_number_integer() ||
      !j.contains("params") || !JsonToVector(j["params"], &state->params))
    return false;
  *frame = j["frame"].get<int>();
  state->has_previous = j.contains("previous_params") && !j["previous_params"].is_null();
  if (state->has_previous && !JsonToVector(j["previous_params"], &state->previous_params))
    return false;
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

bool WriteTrackerState(const std::string& path, const TrackContinuation& continuation,
                       std::string* error) {
  const TrackerState& state = continuation.state;
  nlohmann::json j = {{"frame", continuation.frame}, {"params", VectorToJson(state.params)}};
  j["previous_params"] =
      state.has_previous ? VectorToJson(state.previous_params) : nlohmann::json(nullptr);
  j["iou_history"] = nlohmann::json::array();
  for (const std::vector<double>& h : state.iou_history) j["iou_history"].push_back(h);
  j["confidences"] = ConfidencesToJson(continuation.confidences);
  std::string ignored;
  return WriteFileAtomic(path, j.dump(1) + "\n", error ? error : &ignored);
}

bool ReadTrackerState(const std::string& path, TrackContinuation* continuation,
                      std::string* error) {
  std::ifstream in(path);
  if (!in) {
    if (error) *error = path + ": cannot read the tracker state";
    return false;
  }
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  continuation->confidences.clear();
  if (j.is_discarded() || !ParseState(j, &continuation->frame, &continuation->state) ||
      (j.contains("confidences") &&
       !JsonToConfidences(j["confidences"], &continuation->confidences))) {
    if (error)
      *error =
          path + ": not a tracker state (frame, params, previous_params, iou_history, confidences)";
    return false;
  }
  return true;
}

}  // namespace mvcap
