#include "console/http_util.h"

namespace mvcap {

void SendJson(httplib::Response& res, const nlohmann::json& body, int status) {
  res.status = status;
  res.set_content(body.dump(), "application/json");
}

void SendError(httplib::Response& res, int status, const std::string& message) {
  SendJson(res, {{"error", message}}, status);
}

int IntParam(const httplib::Request& req, const char* name, int fallback) {
  if (!req.has_param(name)) return fallback;
  try {
    return std::stoi(req.get_param_value(name));
  } catch (const std::exception&) {
    return fallback;
  }
}

double DoubleParam(const httplib::Request& req, const char* name, double fallback) {
  if (!req.has_param(name)) return fallback;
  try {
    return std::stod(req.get_param_value(name));
  } catch (const std::exception&) {
    return fallback;
  }
}

bool ParseBody(const httplib::Request& req, httplib::Response& res, nlohmann::json* body) {
  if (req.body.empty()) {
    *body = nlohmann::json::object();
    return true;
  }
  try {
    *body = nlohmann::json::parse(req.body);
    return true;
  } catch (const nlohmann::json::exception& e) {
    SendError(res, 400, std::string("request body is not JSON: ") + e.what());
    return false;
  }
}

}  // namespace mvcap
