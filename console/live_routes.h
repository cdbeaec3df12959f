#pragma once
/// The live view's HTTP routes over a LiveSession.

#include <httplib.h>

#include "console/live_session.h"

namespace mvcap {

/// GET /api/live/status (LiveSession::Status()); GET /api/live/frame?cam=C&w=W&q=Q (newest frame
/// of camera C as JPEG, W px wide, quality Q; 404 before its first frame); POST
/// /api/live/record {"name", "seconds"} (400 with the reason when refused); POST /api/live/stop.
/// `session` must outlive the server.
void AddLiveRoutes(httplib::Server& server, LiveSession* session);

}  // namespace mvcap
