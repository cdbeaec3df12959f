#pragma once
/// The marker placement view's HTTP routes over a MarkerEditor.

// Eigen before httplib.h (<resolv.h> defines a macro _res that breaks Eigen): clang-format
// must not sort these.
// clang-format off
#include "console/marker_editor.h"

#include <httplib.h>
// clang-format on

namespace mvcap {

/// GET /api/markers/state; GET /api/markers/mesh?which=0..3 (console/mesh_wire.h blob, see
/// MarkerEditor::Mesh); POST /api/markers/edit {"op": "add" | "move" | "delete", "marker",
/// "template", "scan"}, /api/markers/frame {"index"}, /api/markers/save: each answers with the
/// new state, or 400 with the reason (state unchanged).
void AddMarkerRoutes(httplib::Server& server, MarkerEditor* editor);

}  // namespace mvcap
