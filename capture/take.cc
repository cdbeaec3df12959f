#include "capture/take.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "core/atomic_file.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

const char* const kVideoExtensions[] = {".mp4", ".avi", ".mkv", ".mov", ".nut", ".webm"};

bool IsVideo(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return std::find(std::begin(kVideoExtensions), std::end(kVideoExtensions), ext) !=
         std::end(kVideoExtensions);
}

bool ReadTimestamps(const fs::path& path, const std::string& camera,
                    std::vector<int64_t>* out, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path.string() + ": camera '" + camera + "': missing timestamps file";
    return false;
  }
  std::string line;
  std::getline(in, line);
  if (line.rfind("frame", 0) != 0) {
    *error = path.string() + ": expected header 'frame,timestamp_ns'";
    return false;
  }
  int64_t expected = 0;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    long long frame = 0, t = 0;
    char comma = 0;
    std::istringstream ss(line);
    if (!(ss >> frame >> comma >> t) || comma != ',') {
      *error = path.string() + ":" + std::to_string(line_no) + ": malformed row '" + line + "'";
      return false;
    }
    if (frame != expected) {
      *error = path.string() + ":" + std::to_string(line_no) + ": frame " +
               std::to_string(frame) + " where " + std::to_string(expected) + " was expected";
      return false;
    }
    out->push_back(t);
    ++expected;
  }
  return true;
}

// caliscope's recordings keep the capture times of all cameras in one timestamps.csv next to the
// videos, in one of two layouts told apart by the header: "sync_index,cam_id,frame_index,frame_time"
// or the older "sync_index,cam_id,frame_time" (times in seconds; columns found by name, so their
// order does not matter). Video frame k of cam_<id> is that camera's k-th row in sync_index order.
// Fills timestamps_ns of the cameras named cam_<id> and *layout with the header read. Returns true
// without change (found = false) when there is no such file or it has another header; false on a
// malformed file or one with fewer rows than a camera's video has frames.
bool ReadCaliscopeTimestamps(const fs::path& path, std::vector<TakeCamera>* cameras, bool* found,
                             std::string* layout, std::string* error) {
  *found = false;
  std::ifstream in(path);
  if (!in) return true;
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line.rfind("sync_index,cam_id", 0) != 0) return true;  // some other timestamps.csv
  std::vector<std::string> columns;
  {
    std::istringstream hs(line);
    for (std::string col; std::getline(hs, col, ',');) columns.push_back(col);
  }
  const auto column = [&](const std::string& name) {
    const auto it = std::find(columns.begin(), columns.end(), name);
    return it == columns.end() ? -1 : static_cast<int>(it - columns.begin());
  };
  const int sync_col = column("sync_index"), cam_col = column("cam_id"), time_col = column("frame_time");
  if (time_col < 0) {
    *error = path.string() + ": caliscope header '" + line + "' has no frame_time column";
    return false;
  }
  std::map<int, std::vector<std::pair<long long, double>>> rows;  // cam_id -> (sync, time)
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::istringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    long long sync = 0;
    int cam = 0;
    double t = 0;
    bool ok = cells.size() == columns.size();
    try {
      size_t used = 0;
      if (ok) sync = std::stoll(cells[sync_col], &used), ok = used == cells[sync_col].size();
      if (ok) cam = std::stoi(cells[cam_col], &used), ok = used == cells[cam_col].size();
      if (ok) t = std::stod(cells[time_col], &used), ok = used == cells[time_col].size();
    } catch (const std::exception&) {
      ok = false;
    }
    if (!ok) {
      *error = path.string() + ":" + std::to_string(line_no) + ": malformed row '" + line + "'";
      return false;
    }
    rows[cam].emplace_back(sync, t);
  }
  for (auto& [cam, r] : rows) {
    std::sort(r.begin(), r.end());
    for (TakeCamera& tc : *cameras) {
      if (tc.name != "cam_" + std::to_string(cam)) continue;
      if (static_cast<int64_t>(r.size()) < tc.frames) {
        *error = path.string() + ": camera '" + tc.name + "': " + std::to_string(r.size()) +
                 " timestamps for " + std::to_string(tc.frames) + " frames";
        return false;
      }
      tc.timestamps_ns.clear();
      *found = true;
      for (int64_t f = 0; f < tc.frames; ++f)
        tc.timestamps_ns.push_back(static_cast<int64_t>(std::llround(r[f].second * 1e9)));
    }
  }
  if (*found) *layout = "caliscope " + columns.front();
  if (*found)
    for (size_t k = 1; k < columns.size(); ++k) *layout += "," + columns[k];
  return true;
}

/// Opens a video and returns its size and a frame count (decoded when `decode_all`).
bool ProbeVideo(const std::string& path, const std::string& camera, bool decode_all,
                int* width, int* height, double* fps, int64_t* frames, std::string* error) {
  if (!fs::exists(path)) {
    *error = path + ": camera '" + camera + "': video file is missing";
    return false;
  }
  cv::VideoCapture cap(path, cv::CAP_FFMPEG);
  if (!cap.isOpened()) {
    *error = path + ": camera '" + camera + "': cannot open video (corrupt or unsupported)";
    return false;
  }
  *width = static_cast<int>(cap.get(cv::CAP_PROP_FRAME_WIDTH));
  *height = static_cast<int>(cap.get(cv::CAP_PROP_FRAME_HEIGHT));
  *fps = cap.get(cv::CAP_PROP_FPS);
  if (!decode_all) {
    *frames = static_cast<int64_t>(cap.get(cv::CAP_PROP_FRAME_COUNT));
    return true;
  }
  int64_t n = 0;
  while (cap.grab()) ++n;
  *frames = n;
  return true;
}

}  // namespace

int Take::Find(const std::string& name) const {
  for (size_t i = 0; i < cameras.size(); ++i)
    if (cameras[i].name == name) return static_cast<int>(i);
  return -1;
}

std::string Take::VideoPath(int camera) const {
  return (fs::path(dir) / cameras.at(camera).video).string();
}

std::string Take::BackgroundPath(int camera) const {
  const std::string& bg = cameras.at(camera).background;
  return bg.empty() ? std::string() : (fs::path(dir) / bg).string();
}

std::string NowIso8601Utc() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

bool ReadTakeJson(const std::string& json_path, Take* take, std::string* error) {
  *take = Take();
  take->dir = fs::path(json_path).parent_path().string();
  try {
    std::ifstream in(json_path);
    if (!in) {
      *error = json_path + ": missing take.json";
      return false;
    }
    const nlohmann::json j = nlohmann::json::parse(in);
    take->source = j.value("source", "unknown");
    take->created = j.value("created", "");
    take->clock = j.value("clock", "unknown");
    take->frame_count = j.value("frame_count", int64_t{-1});
    for (const auto& c : j.at("cameras")) {
      TakeCamera cam;
      cam.name = c.at("name").get<std::string>();
      cam.width = c.at("width").get<int>();
      cam.height = c.at("height").get<int>();
      cam.fps = c.at("fps").get<double>();
      cam.pixel_format = c.value("pixel_format", "bgr8");
      cam.video = c.at("video").get<std::string>();
      cam.frames = c.value("frames", std::max<int64_t>(take->frame_count, 0));
      cam.dropped = c.value("dropped", int64_t{0});
      cam.stopped = c.value("stopped", false);
      take->cameras.push_back(cam);
    }
  } catch (const nlohmann::json::exception& e) {
    *error = json_path + ": broken take.json (" + e.what() + ")";
    return false;
  }
  return true;
}

bool ReadTake(const std::string& dir, const ReadTakeOptions& options, Take* take,
              std::string* error) {
  *take = Take();
  take->dir = dir;
  if (!fs::is_directory(dir)) {
    *error = dir + ": take folder does not exist";
    return false;
  }
  const fs::path json_path = fs::path(dir) / "take.json";
  const bool has_json = fs::exists(json_path);
  if (has_json) {
    if (!ReadTakeJson(json_path.string(), take, error)) return false;
    take->dir = dir;
    if (take->frame_count < 0) {
      *error = json_path.string() + ": broken take.json (no frame_count)";
      return false;
    }
    if (take->cameras.empty()) {
      *error = json_path.string() + ": no cameras listed";
      return false;
    }
    for (size_t i = 0; i < take->cameras.size(); ++i)
      for (size_t k = 0; k < i; ++k)
        if (take->cameras[i].name == take->cameras[k].name) {
          *error = json_path.string() + ": camera '" + take->cameras[i].name + "' listed twice";
          return false;
        }
  } else {
    // A bare folder: one video per camera, names from the file stems, sorted.
    std::vector<fs::path> videos;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file() && IsVideo(e.path())) videos.push_back(e.path());
    std::sort(videos.begin(), videos.end());
    if (videos.empty()) {
      *error = dir + ": no take.json and no video files";
      return false;
    }
    take->source = "import";
    take->clock = "frame-index";
    for (const fs::path& v : videos) {
      TakeCamera cam;
      cam.name = v.stem().string();
      cam.video = v.filename().string();
      take->cameras.push_back(cam);
    }
  }

  int64_t common_frames = -1;
  for (TakeCamera& cam : take->cameras) {
    const std::string video = (fs::path(dir) / cam.video).string();
    int w = 0, h = 0;
    double fps = 0;
    int64_t frames = 0;
    if (!ProbeVideo(video, cam.name, options.verify_frames || !has_json, &w, &h, &fps, &frames,
                    error))
      return false;
    if (has_json) {
      if (w != cam.width || h != cam.height) {
        *error = video + ": camera '" + cam.name + "': video is " + std::to_string(w) + "x" +
                 std::to_string(h) + " but take.json says " + std::to_string(cam.width) + "x" +
                 std::to_string(cam.height);
        return false;
      }
      // A recording cut by kill -9 may hold up to a second more frames than its last take.json
      // snapshot; those are read as absent (the take ends at `frames`). Fewer is a truncation.
      if (options.verify_frames && frames < cam.frames) {
        *error = video + ": camera '" + cam.name + "': video has " + std::to_string(frames) +
                 " frames but take.json says " + std::to_string(cam.frames) +
                 (frames < cam.frames ? " (truncated video?)" : "");
        return false;
      }
      const fs::path ts = fs::path(dir) / "timestamps" / (cam.name + ".csv");
      if (!ReadTimestamps(ts, cam.name, &cam.timestamps_ns, error)) return false;
      if (static_cast<int64_t>(cam.timestamps_ns.size()) > cam.frames)
        cam.timestamps_ns.resize(static_cast<size_t>(cam.frames));
      if (static_cast<int64_t>(cam.timestamps_ns.size()) != cam.frames) {
        *error = ts.string() + ": camera '" + cam.name + "': " +
                 std::to_string(cam.timestamps_ns.size()) + " timestamps for " +
                 std::to_string(cam.frames) + " frames";
        return false;
      }
    } else {
      cam.width = w;
      cam.height = h;
      cam.fps = fps > 0 ? fps : 30.0;
      cam.frames = frames;
      for (int64_t f = 0; f < frames; ++f)
        cam.timestamps_ns.push_back(static_cast<int64_t>(f * 1e9 / cam.fps));
    }
    const fs::path bg = fs::path(dir) / "background" / (cam.name + ".png");
    if (fs::exists(bg)) cam.background = (fs::path("background") / (cam.name + ".png")).string();
    if (common_frames < 0) common_frames = cam.frames;
    common_frames = std::min(common_frames, cam.frames);
  }
  if (!has_json) {
    bool found = false;
    if (!ReadCaliscopeTimestamps(fs::path(dir) / "timestamps.csv", &take->cameras, &found,
                                 &take->timestamps_layout, error))
      return false;
    if (found) take->clock = "host-monotonic";
  }
  if (has_json) {
    // Every frame index of the take is either on disk or counted as dropped, unless the camera
    // stopped during the take (then it may have fewer).
    for (const TakeCamera& cam : take->cameras) {
      const int64_t accounted = cam.frames + cam.dropped;
      if (accounted > take->frame_count || (accounted < take->frame_count && !cam.stopped)) {
        *error = json_path.string() + ": camera '" + cam.name + "' has " +
                 std::to_string(cam.frames) + " frames + " + std::to_string(cam.dropped) +
                 " dropped but the take has " + std::to_string(take->frame_count) +
                 " (mismatched frame counts)";
        return false;
      }
    }
  } else {
    for (const TakeCamera& cam : take->cameras)
      if (cam.frames != take->cameras[0].frames) {
        *error = dir + ": camera '" + cam.name + "' has " + std::to_string(cam.frames) +
                 " frames but '" + take->cameras[0].name + "' has " +
                 std::to_string(take->cameras[0].frames) + " (mismatched frame counts)";
        return false;
      }
    take->frame_count = common_frames;
  }
  return true;
}

bool WriteTakeMetadata(const Take& take, std::string* error) {
  const fs::path dir(take.dir);
  std::error_code ec;
  fs::create_directories(dir / "timestamps", ec);
  if (ec) {
    *error = take.dir + ": cannot create take folder: " + ec.message();
    return false;
  }
  const std::string suffix = ".tmp-" + std::to_string(::getpid());
  auto commit = [&](const fs::path& tmp, const fs::path& final_path) {
    return RenameIntoPlace(tmp.string(), final_path.string(), error);
  };
  nlohmann::json j;
  j["format"] = "mvcap-take";
  j["version"] = 1;
  j["source"] = take.source;
  j["created"] = take.created.empty() ? NowIso8601Utc() : take.created;
  j["clock"] = take.clock;
  j["frame_count"] = take.frame_count;
  j["cameras"] = nlohmann::json::array();
  for (const TakeCamera& cam : take.cameras) {
    j["cameras"].push_back({{"name", cam.name},
                            {"width", cam.width},
                            {"height", cam.height},
                            {"fps", cam.fps},
                            {"pixel_format", cam.pixel_format},
                            {"video", cam.video},
                            {"frames", cam.frames},
                            {"dropped", cam.dropped},
                            {"stopped", cam.stopped}});
    const fs::path ts = dir / "timestamps" / (cam.name + ".csv");
    const fs::path ts_tmp = ts.string() + suffix;
    {
      std::ofstream out(ts_tmp);
      out << "frame,timestamp_ns\n";
      for (size_t f = 0; f < cam.timestamps_ns.size(); ++f)
        out << f << "," << cam.timestamps_ns[f] << "\n";
      if (!out) {
        *error = ts.string() + ": cannot write timestamps";
        return false;
      }
    }
    if (!commit(ts_tmp, ts)) return false;
  }
  const fs::path json_path = dir / "take.json";
  const fs::path json_tmp = json_path.string() + suffix;
  {
    std::ofstream out(json_tmp);
    out << j.dump(2) << "\n";
    if (!out) {
      *error = json_path.string() + ": cannot write take.json";
      return false;
    }
  }
  return commit(json_tmp, json_path);
}

}  // namespace mvcap
