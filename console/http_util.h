#pragma once
/// Small helpers shared by the console's route files (cpp-httplib requests and responses).

#include <httplib.h>

#include <nlohmann/json.hpp>
#include <string>

namespace mvcap {

/// Sends `body` as application/json with `status`.
void SendJson(httplib::Response& res, const nlohmann::json& body, int status = 200);
/// Sends {"error": message} with `status`.
void SendError(httplib::Response& res, int status, const std::string& message);
/// Query parameter `name` as an int, `fallback` when absent or not a number.
int IntParam(const httplib::Request& req, const char* name, int fallback);
/// Query parameter `name` as a double, `fallback` when absent or not a number.
double DoubleParam(const httplib::Request& req, const char* name, double fallback);
/// The request body parsed as JSON (an empty object when empty); nullopt-like: returns false and
/// sends 400 when it is not JSON.
bool ParseBody(const httplib::Request& req, httplib::Response& res, nlohmann::json* body);

}  // namespace mvcap
