#include "console/live_routes.h"

#include "console/http_util.h"

namespace mvcap {

void AddLiveRoutes(httplib::Server& server, LiveSession* session) {
  server.Get("/api/live/status", [session](const httplib::Request&, httplib::Response& res) {
    SendJson(res, session->Status());
  });
  server.Get("/api/live/frame", [session](const httplib::Request& req, httplib::Response& res) {
    const int camera = IntParam(req, "cam", -1);
    std::vector<unsigned char> jpeg;
    if (!session->LatestJpeg(camera, IntParam(req, "w", 320), IntParam(req, "q", 70), &jpeg))
      return SendError(res, 404, "camera " + std::to_string(camera) + ": no frame yet");
    res.set_content(reinterpret_cast<const char*>(jpeg.data()), jpeg.size(), "image/jpeg");
  });
  server.Post("/api/live/record", [session](const httplib::Request& req, httplib::Response& res) {
    nlohmann::json body;
    if (!ParseBody(req, res, &body)) return;
    std::string error;
    if (!session->StartRecording(body.value("name", std::string()), body.value("seconds", 0.0),
                                 &error))
      return SendError(res, 400, error);
    SendJson(res, {{"recording", body.value("name", std::string())}});
  });
  server.Post("/api/live/stop", [session](const httplib::Request&, httplib::Response& res) {
    session->StopRecording();
    SendJson(res, {{"stopped", true}});
  });
}

}  // namespace mvcap
