#include "console/calibration_routes.h"

#include "console/http_util.h"

namespace mvcap {

void AddCalibrationRoutes(httplib::Server& server, CalibrationMonitor* monitor) {
  server.Get("/api/calib/status", [monitor](const httplib::Request&, httplib::Response& res) {
    SendJson(res, monitor->Status());
  });
  server.Post("/api/calib/run", [monitor](const httplib::Request&, httplib::Response& res) {
    std::string error;
    if (!monitor->RunCalibration(&error)) return SendError(res, 400, error);
    SendJson(res, {{"state", "running"}});
  });
}

}  // namespace mvcap
