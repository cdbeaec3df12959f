#pragma once
/// The calibration view's HTTP routes over a CalibrationMonitor.

// Eigen before httplib.h (<resolv.h> defines a macro _res that breaks Eigen): clang-format
// must not sort these.
// clang-format off
#include "console/calibration_monitor.h"

#include <httplib.h>
// clang-format on

namespace mvcap {

/// GET /api/calib/status (CalibrationMonitor::Status()); POST /api/calib/run (starts `mvcap
/// calibrate`; 400 with the reason when refused).
void AddCalibrationRoutes(httplib::Server& server, CalibrationMonitor* monitor);

}  // namespace mvcap
