// Eigen before httplib.h (<resolv.h> defines a macro _res that breaks Eigen): clang-format
// must not sort these.
// clang-format off
#include "console/marker_routes.h"

#include "console/mesh_wire.h"
#include "console/http_util.h"
// clang-format on

namespace mvcap {

void AddMarkerRoutes(httplib::Server& server, MarkerEditor* editor) {
  server.Get("/api/markers/state", [editor](const httplib::Request&, httplib::Response& res) {
    SendJson(res, editor->State());
  });
  server.Get("/api/markers/mesh", [editor](const httplib::Request& req, httplib::Response& res) {
    Eigen::MatrixX3d V;
    Eigen::MatrixX3i F;
    editor->Mesh(std::clamp(IntParam(req, "which", 0), 0, 3), &V, &F);
    res.set_content(MeshToWire(V, req.get_param_value("faces") == "0" ? Eigen::MatrixX3i() : F),
                    "application/octet-stream");
  });
  server.Post("/api/markers/edit", [editor](const httplib::Request& req, httplib::Response& res) {
    nlohmann::json body;
    if (!ParseBody(req, res, &body)) return;
    const std::string op = body.value("op", std::string());
    std::string error;
    bool ok = false;
    if (op == "add") {
      ok = editor->Add(body.value("template", -1), body.value("scan", -1), &error);
    } else if (op == "move") {
      ok = editor->Move(body.value("marker", -1), body.value("template", -1),
                        body.value("scan", -1), &error);
    } else if (op == "delete") {
      ok = editor->Delete(body.value("marker", -1), &error);
    } else {
      error = "op must be add, move or delete";
    }
    if (!ok) return SendError(res, 400, error);
    SendJson(res, editor->State());
  });
  server.Post("/api/markers/frame", [editor](const httplib::Request& req, httplib::Response& res) {
    nlohmann::json body;
    if (!ParseBody(req, res, &body)) return;
    std::string error;
    if (!editor->SetFrame(body.value("index", -1), &error)) return SendError(res, 400, error);
    SendJson(res, editor->State());
  });
  server.Post("/api/markers/save", [editor](const httplib::Request&, httplib::Response& res) {
    std::string path, error;
    if (!editor->Save(&path, &error)) return SendError(res, 400, error);
    SendJson(res, editor->State());
  });
}

}  // namespace mvcap
