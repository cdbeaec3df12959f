// The include order matters (see below): clang-format must not sort it.
// clang-format off
#include "console/console_server.h"

// Eigen (review_session.h) before httplib.h: <resolv.h> defines a macro _res that breaks Eigen.
#include "console/review_session.h"
#include "console/marker_editor.h"

#include <httplib.h>

#include "calibration/board.h"
#include <spdlog/spdlog.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "console/access_token.h"
#include "console/calibration_monitor.h"
#include "console/calibration_routes.h"
#include "console/embedded_assets.h"
#include "console/http_util.h"
#include "console/live_routes.h"
#include "console/marker_routes.h"
#include "console/live_session.h"
#include "console/request_guard.h"
#include "console/review_routes.h"
#include "console/review_session.h"
#include "console/served_folders.h"
// clang-format on

namespace mvcap {
namespace fs = std::filesystem;

struct ConsoleServer::Impl {
  ConsoleOptions options;
  StageRunner run_stage;
  httplib::Server server;
  RequestGuard guard;
  ServedFolders folders;
  std::unique_ptr<LiveSession> live;
  std::unique_ptr<ReviewSession> review;
  std::unique_ptr<CalibrationMonitor> calibration;
  std::unique_ptr<MarkerEditor> markers;
  int port = 0;
};

namespace {

std::string TokenOf(const httplib::Request& req) {
  if (req.has_param("token")) return req.get_param_value("token");
  return req.get_header_value("X-Mvcap-Token");
}

const char* MimeTypeOf(const fs::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".json") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".csv" || ext == ".yaml" || ext == ".txt" || ext == ".bvh")
    return "text/plain; charset=utf-8";
  if (ext == ".glb") return "model/gltf-binary";
  return "application/octet-stream";
}

/// Refuses, before routing, every request without the token or from another origin, and sets
/// the headers that keep the page to itself (no framing, no referrer, no outside fetches).
void AddGuard(ConsoleServer::Impl* d) {
  d->server.set_pre_routing_handler([d](const httplib::Request& req, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_header("X-Content-Type-Options", "nosniff");
    res.set_header("Referrer-Policy", "no-referrer");
    res.set_header("X-Frame-Options", "DENY");
    res.set_header(
        "Content-Security-Policy",
        "default-src 'self'; img-src 'self' blob: data:; style-src 'self' 'unsafe-inline'; "
        "connect-src 'self'; frame-ancestors 'none'");
    const int status = d->guard.Check(req.get_header_value("Host"), req.get_header_value("Origin"),
                                      req.get_header_value("Sec-Fetch-Site"), TokenOf(req));
    if (status == 0) return httplib::Server::HandlerResponse::Unhandled;
    res.status = status;
    res.set_content(
        status == 401
            ? "401 Unauthorized: open the URL that mvcap console printed (with its token)\n"
            : "403 Forbidden: cross-origin request refused\n",
        "text/plain");
    return httplib::Server::HandlerResponse::Handled;
  });
}

void AddAssetRoutes(ConsoleServer::Impl* d) {
  d->server.Get(R"(/|/index\.html|/assets/.*)",
                [d](const httplib::Request& req, httplib::Response& res) {
                  const std::string path = req.path == "/" ? "/index.html" : req.path;
                  const EmbeddedAsset* asset = FindEmbeddedAsset(path);
                  if (!asset) return SendError(res, 404, path + ": not found");
                  std::string body(reinterpret_cast<const char*>(asset->data), asset->size);
                  if (path == "/index.html") {
                    // The page's own script and style URLs carry the token like every other
                    // request.
                    for (size_t at = body.find("__TOKEN__"); at != std::string::npos;
                         at = body.find("__TOKEN__", at))
                      body.replace(at, 9, d->options.token);
                  }
                  res.set_content(body, asset->mime_type);
                });
}

void AddFileRoutes(ConsoleServer::Impl* d) {
  d->server.Get(R"(/files/(\d+)/(.*))", [d](const httplib::Request& req, httplib::Response& res) {
    int index = -1;
    try {
      index = std::stoi(req.matches[1].str());
    } catch (const std::exception&) {
    }
    const auto path = d->folders.Resolve(index, req.matches[2].str());
    if (!path) return SendError(res, 404, "not found");
    std::ifstream in(*path, std::ios::binary);
    std::stringstream buffer;
    buffer << in.rdbuf();
    res.set_content(buffer.str(), MimeTypeOf(*path));
  });
  d->server.Get("/api/info", [d](const httplib::Request&, httplib::Response& res) {
    nlohmann::json folders = nlohmann::json::array();
    for (int i = 0; i < d->folders.size(); ++i)
      folders.push_back({{"index", i}, {"path", d->folders.Folder(i)}});
    SendJson(res, {{"version", 1},
                   {"cameras", d->live ? d->live->num_cameras() : 0},
                   {"folders", folders},
                   {"views",
                    {{"live", d->live != nullptr},
                     {"review", d->review != nullptr},
                     {"calibration", d->calibration != nullptr},
                     {"markers", d->markers != nullptr}}}});
  });
}

}  // namespace

void ConsoleOptions::Check() const {
  if (listen.empty()) throw std::invalid_argument("ConsoleOptions: empty listen address");
  if (port < 0 || port > 65535) throw std::invalid_argument("ConsoleOptions: port out of range");
  if (threads < 2) throw std::invalid_argument("ConsoleOptions: threads < 2");
  recorder.Check();
}

ConsoleServer::ConsoleServer() : impl_(std::make_unique<Impl>()) {}

ConsoleServer::~ConsoleServer() {
  Stop();
  impl_->calibration.reset();
  impl_->live.reset();
  impl_->review.reset();
  impl_->markers.reset();
}

std::unique_ptr<ConsoleServer> ConsoleServer::Create(const ConsoleOptions& options,
                                                     StageRunner run_stage, std::string* error) {
  options.Check();
  std::unique_ptr<ConsoleServer> console(new ConsoleServer());
  Impl* d = console->impl_.get();
  d->options = options;
  d->run_stage = std::move(run_stage);
  if (d->options.token.empty()) d->options.token = NewAccessToken();
  for (const std::string& dir : options.folders)
    if (d->folders.Add(dir, error) < 0) return nullptr;
  if (!options.camera_specs.empty()) {
    LiveSessionOptions live;
    live.camera_specs = options.camera_specs;
    live.record_dir = options.record_dir;
    live.recorder = options.recorder;
    live.queue_budget_bytes = options.record_queue_bytes;
    d->live = LiveSession::Open(live, error);
    if (!d->live) return nullptr;
  }
  for (const std::string& dir : options.folders) {
    const fs::path p(dir);
    if (!fs::exists(p / "tracking" / "report.json") && !fs::exists(p / "joints.csv")) continue;
    d->review = ReviewSession::Open(dir, options.rig, error);
    if (!d->review) return nullptr;
    if (!options.scan.empty() && !options.template_skin.empty()) {
      MarkerEditorInputs inputs;
      inputs.scan = options.scan;
      inputs.template_skin = options.template_skin;
      inputs.template_seq =
          ((fs::exists(p / "tracking") ? p / "tracking" : p) / "template_mesh").string();
      inputs.markers = options.markers;
      inputs.save_path = (fs::path(options.record_dir) / "markers.json").string();
      d->markers = MarkerEditor::Open(inputs, error);
      if (!d->markers) return nullptr;
    }
    break;
  }
  if (d->live && !options.board.empty()) {
    Board board;
    if (!ReadBoard(options.board, &board, error)) return nullptr;
    std::string take;
    for (const std::string& spec : options.camera_specs)
      if (spec.rfind("take:", 0) == 0) take = spec.substr(5);
    for (const std::string& dir : options.folders)
      if (take.empty() && fs::exists(fs::path(dir) / "take.json")) take = dir;
    d->calibration = std::make_unique<CalibrationMonitor>(
        d->live.get(), board, options.board, take,
        (fs::path(options.record_dir) / "calibration").string(), d->run_stage);
  }
  const int threads = options.threads;
  d->server.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  AddGuard(d);
  AddAssetRoutes(d);
  AddFileRoutes(d);
  if (d->live) AddLiveRoutes(d->server, d->live.get());
  if (d->review) AddReviewRoutes(d->server, d->review.get());
  if (d->calibration) AddCalibrationRoutes(d->server, d->calibration.get());
  if (d->markers) AddMarkerRoutes(d->server, d->markers.get());
  d->port = options.port == 0
                ? d->server.bind_to_any_port(options.listen)
                : (d->server.bind_to_port(options.listen, options.port) ? options.port : -1);
  if (d->port <= 0) {
    if (error)
      *error = options.listen + ":" + std::to_string(options.port) +
               ": cannot listen (in use, or not an address of this machine)";
    return nullptr;
  }
  d->guard.token = d->options.token;
  d->guard.hosts = RequestGuard::HostsFor(options.listen, d->port);
  return console;
}

void ConsoleServer::Serve() { impl_->server.listen_after_bind(); }

void ConsoleServer::Stop() { impl_->server.stop(); }

int ConsoleServer::port() const { return impl_->port; }

const std::string& ConsoleServer::token() const { return impl_->options.token; }

std::string ConsoleServer::Url() const {
  return "http://" + impl_->options.listen + ":" + std::to_string(impl_->port) +
         "/?token=" + token();
}

}  // namespace mvcap
