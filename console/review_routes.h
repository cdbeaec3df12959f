#pragma once
/// The review view's HTTP routes over a ReviewSession.

// Eigen before httplib.h: <resolv.h> (through httplib) defines a macro _res that breaks Eigen.
// The include order matters (see below): clang-format must not sort it.
// clang-format off
#include "console/review_session.h"

#include <httplib.h>
// clang-format on

namespace mvcap {

/// GET /api/review/info (ReviewSession::Info()); GET /api/review/frame?cam=C&i=I&w=W (JPEG of
/// camera C at frame position I with outline and skeleton; 404 when absent); GET
/// /api/review/mesh?kind=template|scan&i=I (console/mesh_wire.h blob; 404 when absent).
void AddReviewRoutes(httplib::Server& server, ReviewSession* review);

}  // namespace mvcap
