// Eigen before httplib.h (<resolv.h> defines a macro _res that breaks Eigen): clang-format
// must not sort these.
// clang-format off
#include "console/review_routes.h"

#include "console/mesh_wire.h"
#include "console/http_util.h"
// clang-format on

namespace mvcap {

void AddReviewRoutes(httplib::Server& server, ReviewSession* review) {
  server.Get("/api/review/info", [review](const httplib::Request&, httplib::Response& res) {
    SendJson(res, review->Info());
  });
  server.Get("/api/review/frame", [review](const httplib::Request& req, httplib::Response& res) {
    std::vector<unsigned char> jpeg;
    if (!review->FrameJpeg(IntParam(req, "cam", -1), IntParam(req, "i", -1),
                           IntParam(req, "w", 320), &jpeg))
      return SendError(res, 404, "no such camera or frame");
    res.set_content(reinterpret_cast<const char*>(jpeg.data()), jpeg.size(), "image/jpeg");
  });
  server.Get("/api/review/mesh", [review](const httplib::Request& req, httplib::Response& res) {
    Eigen::MatrixX3d V;
    Eigen::MatrixX3i F;
    const bool scan = req.get_param_value("kind") == "scan";
    if (!review->Mesh(scan, IntParam(req, "i", -1), &V, &F))
      return SendError(res, 404, "no such mesh");
    res.set_content(MeshToWire(V, F), "application/octet-stream");
  });
}

}  // namespace mvcap
