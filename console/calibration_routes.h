#pragma once
/// The calibration view's HTTP routes over a CalibrationMonitor.

#include <httplib.h>

#include "console/calibration_monitor.h"

namespace mvcap {

/// GET /api/calib/status (CalibrationMonitor::Status()); POST /api/calib/run (starts `mvcap
/// calibrate`; 400 with the reason when refused).
void AddCalibrationRoutes(httplib::Server& server, CalibrationMonitor* monitor);

}  // namespace mvcap
