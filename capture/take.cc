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
#include <optional>
#include <sstream>
#include <stdexcept>

#include "capture/timestamps_csv.h"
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

/// Opens a video and returns its size and a frame count (decoded when `decode_all`).
bool ProbeVideo(const std::string& path, const std::string& camera, bool decode_all, int* width,
                int* height, double* fps, int64_t* frames, std::string* error) {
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

// Limits of a take.json's values: a frame count of 1e8 is 39 days at 30 fps; 65536 pixels is
// beyond every camera sensor's side.
constexpr int64_t kMaxTakeFrames = 100000000;
constexpr int kMaxImageSide = 65536;
constexpr double kMaxFps = 100000.0;

// An integer field of take.json (`fallback` when absent). Throws std::out_of_range naming the
// file, camera and field when it is absent without a fallback, not an integer, or outside
// min..max, so a value such as 1e300 or -5 never reaches a conversion or an allocation.
int64_t IntField(const nlohmann::json& j, const char* key, std::optional<int64_t> fallback,
                 int64_t min, int64_t max, const std::string& json_path,
                 const std::string& camera) {
  if (!j.contains(key)) {
    if (fallback) return *fallback;
    throw std::out_of_range(json_path + ": " + camera + "missing '" + key + "'");
  }
  const nlohmann::json& v = j.at(key);
  if (!v.is_number_integer())
    throw std::out_of_range(json_path + ": " + camera + "'" + key + "' is not an integer");
  if (v.is_number_unsigned() && v.get<uint64_t>() > static_cast<uint64_t>(INT64_MAX))
    throw std::out_of_range(json_path + ": " + camera + "'" + key + "' is out of range");
  const int64_t value = v.get<int64_t>();
  if (value < min || value > max)
    throw std::out_of_range(json_path + ": " + camera + "'" + key + "' " + std::to_string(value) +
                            " is not in " + std::to_string(min) + ".." + std::to_string(max));
  return value;
}

// Checks the values ReadTakeJson read, naming the field and the camera.
bool CheckTakeJsonValues(const std::string& json_path, const Take& take, std::string* error) {
  for (size_t i = 0; i < take.cameras.size(); ++i) {
    const TakeCamera& cam = take.cameras[i];
    const std::string label = json_path + ": camera '" + cam.name + "': ";
    if (cam.name.empty()) {
      *error = json_path + ": camera #" + std::to_string(i) + ": empty 'name'";
      return false;
    }
    if (!(cam.fps > 0 && cam.fps <= kMaxFps)) {
      *error = label + "'fps' " + std::to_string(cam.fps) + " is not a frame rate (> 0, finite)";
      return false;
    }
    if (cam.video.empty()) {
      *error = label + "empty 'video'";
      return false;
    }
  }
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
    take->frame_count = IntField(j, "frame_count", -1, -1, kMaxTakeFrames, json_path, "");
    for (const auto& c : j.at("cameras")) {
      TakeCamera cam;
      cam.name = c.at("name").get<std::string>();
      const std::string camera = "camera '" + cam.name + "': ";
      cam.width =
          static_cast<int>(IntField(c, "width", std::nullopt, 1, kMaxImageSide, json_path, camera));
      cam.height = static_cast<int>(
          IntField(c, "height", std::nullopt, 1, kMaxImageSide, json_path, camera));
      cam.fps = c.at("fps").get<double>();
      cam.pixel_format = c.value("pixel_format", "bgr8");
      cam.video = c.at("video").get<std::string>();
      cam.frames = IntField(c, "frames", std::max<int64_t>(take->frame_count, 0), 0, kMaxTakeFrames,
                            json_path, camera);
      cam.dropped = IntField(c, "dropped", 0, 0, kMaxTakeFrames, json_path, camera);
      cam.stopped = c.value("stopped", false);
      take->cameras.push_back(cam);
    }
  } catch (const nlohmann::json::exception& e) {
    *error = json_path + ": broken take.json (" + e.what() + ")";
    return false;
  } catch (const std::out_of_range& e) {
    *error = e.what();
    return false;
  }
  return CheckTakeJsonValues(json_path, *take, error);
}

namespace {

// Reads take.json into `take` and checks what the rest of ReadTake relies on: a frame count
// and at least one camera, each named once.
bool ReadListedCameras(const fs::path& json_path, Take* take, std::string* error) {
  if (!ReadTakeJson(json_path.string(), take, error)) return false;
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
  return true;
}

// A bare folder: one camera per video file, named by the file stem, in sorted order.
bool ListBareFolderCameras(const std::string& dir, Take* take, std::string* error) {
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
  return true;
}

// A camera listed in take.json: its video's size and frame count against the listing, and
// its timestamps file (cut to the listed frame count; fewer is an error).
bool CheckListedCamera(const std::string& dir, const std::string& video, int w, int h,
                       int64_t frames, const ReadTakeOptions& options, TakeCamera* cam,
                       std::string* error) {
  if (w != cam->width || h != cam->height) {
    *error = video + ": camera '" + cam->name + "': video is " + std::to_string(w) + "x" +
             std::to_string(h) + " but take.json says " + std::to_string(cam->width) + "x" +
             std::to_string(cam->height);
    return false;
  }
  // A recording cut by kill -9 may hold up to a second more frames than its last take.json
  // snapshot; those are read as absent (the take ends at `frames`). Fewer is a truncation.
  if (options.verify_frames && frames < cam->frames) {
    *error = video + ": camera '" + cam->name + "': video has " + std::to_string(frames) +
             " frames but take.json says " + std::to_string(cam->frames) +
             (frames < cam->frames ? " (truncated video?)" : "");
    return false;
  }
  const fs::path ts = fs::path(dir) / "timestamps" / (cam->name + ".csv");
  if (!ReadTimestampsCsv(ts.string(), cam->name, &cam->timestamps_ns, error)) return false;
  if (static_cast<int64_t>(cam->timestamps_ns.size()) > cam->frames)
    cam->timestamps_ns.resize(static_cast<size_t>(cam->frames));
  if (static_cast<int64_t>(cam->timestamps_ns.size()) != cam->frames) {
    *error = ts.string() + ": camera '" + cam->name +
             "': " + std::to_string(cam->timestamps_ns.size()) + " timestamps for " +
             std::to_string(cam->frames) + " frames";
    return false;
  }
  return true;
}

// A camera of a bare folder: size, rate (30 fps when the video has none) and frame count from
// its video, timestamps at the nominal rate.
void DescribeFromVideo(int w, int h, double fps, int64_t frames, TakeCamera* cam) {
  cam->width = w;
  cam->height = h;
  cam->fps = fps > 0 ? fps : 30.0;
  cam->frames = frames;
  for (int64_t f = 0; f < frames; ++f)
    cam->timestamps_ns.push_back(static_cast<int64_t>(f * 1e9 / cam->fps));
}

// Every frame index of a listed take is either on disk or counted as dropped, unless the
// camera stopped during the take (then it may have fewer).
bool CheckFramesAccounted(const fs::path& json_path, const Take& take, std::string* error) {
  for (const TakeCamera& cam : take.cameras) {
    const int64_t accounted = cam.frames + cam.dropped;
    if (accounted > take.frame_count || (accounted < take.frame_count && !cam.stopped)) {
      *error = json_path.string() + ": camera '" + cam.name + "' has " +
               std::to_string(cam.frames) + " frames + " + std::to_string(cam.dropped) +
               " dropped but the take has " + std::to_string(take.frame_count) +
               " (mismatched frame counts)";
      return false;
    }
  }
  return true;
}

// The videos of a bare folder must have one frame count, which becomes the take's.
bool CheckEqualFrameCounts(const std::string& dir, Take* take, std::string* error) {
  for (const TakeCamera& cam : take->cameras)
    if (cam.frames != take->cameras[0].frames) {
      *error = dir + ": camera '" + cam.name + "' has " + std::to_string(cam.frames) +
               " frames but '" + take->cameras[0].name + "' has " +
               std::to_string(take->cameras[0].frames) + " (mismatched frame counts)";
      return false;
    }
  take->frame_count = take->cameras[0].frames;
  return true;
}

}  // namespace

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
  if (has_json ? !ReadListedCameras(json_path, take, error)
               : !ListBareFolderCameras(dir, take, error))
    return false;
  take->dir = dir;
  for (TakeCamera& cam : take->cameras) {
    const std::string video = (fs::path(dir) / cam.video).string();
    int w = 0, h = 0;
    double fps = 0;
    int64_t frames = 0;
    if (!ProbeVideo(video, cam.name, options.verify_frames || !has_json, &w, &h, &fps, &frames,
                    error))
      return false;
    if (!has_json)
      DescribeFromVideo(w, h, fps, frames, &cam);
    else if (!CheckListedCamera(dir, video, w, h, frames, options, &cam, error))
      return false;
    const fs::path bg = fs::path(dir) / "background" / (cam.name + ".png");
    if (fs::exists(bg)) cam.background = (fs::path("background") / (cam.name + ".png")).string();
  }
  if (has_json) return CheckFramesAccounted(json_path, *take, error);
  bool found = false;
  if (!ReadCaliscopeTimestamps((fs::path(dir) / "timestamps.csv").string(), &take->cameras, &found,
                               &take->timestamps_layout, error))
    return false;
  if (found) take->clock = "host-monotonic";
  return CheckEqualFrameCounts(dir, take, error);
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
