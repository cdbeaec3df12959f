#include "capture/timestamps_csv.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace mvcap {
namespace {

// Latest capture time accepted (s): about 292 years, the range of int64 nanoseconds.
constexpr double kMaxTimeS = 9.2e9;

std::string Where(const std::string& path, int line_no) {
  return path + ":" + std::to_string(line_no) + ": ";
}

}  // namespace

bool ReadTimestampsCsv(std::istream& in, const std::string& path, const std::string& camera,
                       std::vector<int64_t>* out, std::string* error) {
  std::string line;
  std::getline(in, line);
  if (line.rfind("frame", 0) != 0) {
    *error = path + ": camera '" + camera + "': expected header 'frame,timestamp_ns'";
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
      *error = Where(path, line_no) + "malformed row '" + line.substr(0, 80) + "'";
      return false;
    }
    if (frame != expected) {
      *error = Where(path, line_no) + "frame " + std::to_string(frame) + " where " +
               std::to_string(expected) + " was expected";
      return false;
    }
    if (t < 0) {
      *error = Where(path, line_no) + "negative timestamp_ns " + std::to_string(t);
      return false;
    }
    out->push_back(t);
    ++expected;
  }
  return true;
}

bool ReadTimestampsCsv(const std::string& path, const std::string& camera,
                       std::vector<int64_t>* out, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path + ": camera '" + camera + "': missing timestamps file";
    return false;
  }
  return ReadTimestampsCsv(in, path, camera, out, error);
}

bool ReadCaliscopeTimestamps(std::istream& in, const std::string& path,
                             std::vector<TakeCamera>* cameras, bool* found, std::string* layout,
                             std::string* error) {
  *found = false;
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
  const int sync_col = column("sync_index"), cam_col = column("cam_id"),
            time_col = column("frame_time");
  if (sync_col < 0 || cam_col < 0 || time_col < 0) {
    *error = path + ": caliscope header '" + line.substr(0, 80) + "' lacks a " +
             (sync_col < 0  ? "sync_index"
              : cam_col < 0 ? "cam_id"
                            : "frame_time") +
             " column";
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
      *error = Where(path, line_no) + "malformed row '" + line.substr(0, 80) + "'";
      return false;
    }
    if (!(t >= 0 && t <= kMaxTimeS)) {
      *error = Where(path, line_no) + "frame_time " + cells[time_col] +
               " is not a time in seconds (finite, >= 0)";
      return false;
    }
    if (cam < 0) {
      *error = Where(path, line_no) + "negative cam_id " + std::to_string(cam);
      return false;
    }
    rows[cam].emplace_back(sync, t);
  }
  for (auto& [cam, r] : rows) {
    std::sort(r.begin(), r.end());
    for (TakeCamera& tc : *cameras) {
      if (tc.name != "cam_" + std::to_string(cam)) continue;
      if (static_cast<int64_t>(r.size()) < tc.frames) {
        *error = path + ": camera '" + tc.name + "': " + std::to_string(r.size()) +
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

bool ReadCaliscopeTimestamps(const std::string& path, std::vector<TakeCamera>* cameras, bool* found,
                             std::string* layout, std::string* error) {
  *found = false;
  std::ifstream in(path);
  if (!in) return true;
  return ReadCaliscopeTimestamps(in, path, cameras, found, layout, error);
}

}  // namespace mvcap
