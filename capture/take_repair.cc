#include "capture/take_repair.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "capture/video_writer.h"

namespace fs = std::filesystem;

namespace mvcap {

std::string RepairSummary::BriefReport() const {
  std::ostringstream out;
  out << "repaired " << cameras_changed << " camera(s); frames kept:";
  for (int64_t f : frames) out << " " << f;
  return out.str();
}

namespace {

// Reads the rows "frame,timestamp_ns" in order; stops at the first malformed or partial row.
std::vector<int64_t> ReadTimestampRows(const fs::path& path) {
  std::vector<int64_t> out;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return out;
  while (std::getline(in, line)) {
    if (in.eof()) break;  // last line without newline: possibly cut mid-write
    long long frame = 0, t = 0;
    char comma = 0;
    std::istringstream ss(line);
    if (!(ss >> frame >> comma >> t) || comma != ',' || frame != static_cast<long long>(out.size()))
      break;
    out.push_back(t);
  }
  return out;
}

}  // namespace

bool RepairTake(const std::string& dir, RepairSummary* summary, std::string* error) {
  RepairSummary local;
  RepairSummary& s = summary ? *summary : local;
  s = RepairSummary();
  const fs::path json_path = fs::path(dir) / "take.json";
  Take take;
  std::string parse_error;
  if (!ReadTakeJson(json_path.string(), &take, &parse_error)) {
    if (error) *error = parse_error;
    return false;
  }
  take.dir = dir;
  bool changed = false;
  int64_t span = 0;
  for (TakeCamera& cam : take.cameras) {
    const std::string video = (fs::path(dir) / cam.video).string();
    const fs::path csv = fs::path(dir) / "timestamps" / (cam.name + ".csv");
    const int64_t packets = CountVideoPackets(video, error);
    if (packets < 0) return false;
    std::vector<int64_t> rows = ReadTimestampRows(csv);
    const int64_t keep = std::min<int64_t>(packets, static_cast<int64_t>(rows.size()));
    if (keep < cam.frames)
      spdlog::warn("{}: take.json listed {} frames, only {} complete on disk", cam.name, cam.frames,
                   keep);
    const bool camera_changed =
        keep != cam.frames || packets != keep || static_cast<int64_t>(rows.size()) != keep;
    if (packets > keep && !TruncateVideo(video, keep, error)) return false;
    rows.resize(keep);
    // Frames beyond the snapshot were written after it: they were neither written nor dropped
    // in the snapshot's count, so the camera's dropped count stays as it was.
    cam.frames = keep;
    cam.timestamps_ns = rows;
    span = std::max(span, cam.frames + cam.dropped);
    if (camera_changed) {
      changed = true;
      ++s.cameras_changed;
    }
    s.frames.push_back(keep);
  }
  // Cameras with no complete frame are left out (no reader opens an empty video).
  std::vector<TakeCamera> kept;
  for (TakeCamera& cam : take.cameras)
    if (cam.frames > 0)
      kept.push_back(cam);
    else
      spdlog::warn("{}: no complete frame: left out of take.json", cam.name);
  if (!kept.empty() && kept.size() != take.cameras.size()) {
    take.cameras = std::move(kept);
    changed = true;
  }
  for (TakeCamera& cam : take.cameras) {
    if (cam.frames + cam.dropped < span && !cam.stopped) {
      cam.stopped = true;
      changed = true;
    }
  }
  if (take.frame_count != span) changed = true;
  take.frame_count = span;
  if (!changed) return true;
  return WriteTakeMetadata(take, error);
}

}  // namespace mvcap
