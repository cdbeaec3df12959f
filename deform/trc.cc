#include "deform/trc.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

namespace mvcap {
namespace {

std::vector<std::string> Split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream ss(line);
  while (std::getline(ss, cell, sep)) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
    out.push_back(cell);
  }
  if (!line.empty() && line.back() == sep) out.push_back("");
  return out;
}

bool ToDouble(const std::string& s, double* v) {
  if (s.empty()) return false;
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return *end == '\0';
}

// A whole number in 0..max (a header count or a frame number), so no out-of-range double
// reaches an int conversion.
bool ToCount(const std::string& s, double max, int* v) {
  double d;
  if (!ToDouble(s, &d) || !(d >= 0 && d <= max) || d != std::floor(d)) return false;
  *v = static_cast<int>(d);
  return true;
}

// Most markers and frames a TRC header may declare (a larger count is a corrupt file).
constexpr double kMaxTrcMarkers = 100000;
constexpr double kMaxTrcFrames = 1e8;

}  // namespace

bool ReadTrc(const std::string& path, const TrcReadOptions& options, TrcData* data,
             std::string* warning, std::string* error) {
  options.Check();
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot open TRC file";
    return false;
  }
  std::vector<std::string> header(5);
  for (int i = 0; i < 5; ++i)
    if (!std::getline(in, header[i])) {
      *error = path + ":" + std::to_string(i + 1) + ": TRC header ends early";
      return false;
    }
  const char sep = header[0].find('\t') != std::string::npos ? '\t' : ',';
  if (header[0].rfind("PathFileType", 0) != 0) {
    *error = path + ":1: not a TRC file (no PathFileType)";
    return false;
  }
  const auto names = Split(header[1], sep), values = Split(header[2], sep);
  TrcData d;
  std::string units = "mm";
  int num_markers = -1;
  for (size_t i = 0; i < names.size() && i < values.size(); ++i) {
    double v;
    const std::string bad = path + ":3: " + names[i] + " '" + values[i].substr(0, 40) + "' is not ";
    if (names[i] == "DataRate") {
      if (!ToDouble(values[i], &v) || !(v > 0 && v < 1e6)) {
        *error = bad + "a rate in Hz";
        return false;
      }
      d.data_rate_hz = v;
    }
    if (names[i] == "NumFrames" && !ToCount(values[i], kMaxTrcFrames, &d.header_frames)) {
      *error = bad + "a frame count in 0..1e8";
      return false;
    }
    if (names[i] == "NumMarkers" && !ToCount(values[i], kMaxTrcMarkers, &num_markers)) {
      *error = bad + "a marker count in 0..100000";
      return false;
    }
    if (names[i] == "Units") units = values[i];
  }
  if (num_markers <= 0) {
    *error = path + ":3: no NumMarkers in the header";
    return false;
  }
  double to_m = 1e-3;
  if (units == "m")
    to_m = 1.0;
  else if (units == "cm")
    to_m = 1e-2;
  else if (units != "mm") {
    *error = path + ":3: unknown Units '" + units + "'";
    return false;
  }
  const auto marker_row = Split(header[3], sep);
  for (size_t i = 2; i < marker_row.size(); i += 3)
    if (!marker_row[i].empty()) d.marker_names.push_back(marker_row[i]);
  if (static_cast<int>(d.marker_names.size()) != num_markers) {
    *error = path + ":4: " + std::to_string(d.marker_names.size()) +
             " marker names but NumMarkers " + std::to_string(num_markers);
    return false;
  }
  std::string line;
  int line_no = 5;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t,\r") == std::string::npos) continue;  // blank line
    const auto cells = Split(line, sep);
    int frame;
    double time;
    if (cells.size() < 2 || !ToCount(cells[0], kMaxTrcFrames, &frame) ||
        !ToDouble(cells[1], &time) || !std::isfinite(time)) {
      *error = path + ":" + std::to_string(line_no) + ": row does not start with frame and time";
      return false;
    }
    if (static_cast<int>(cells.size()) < 2 + 3 * num_markers) {
      *error = path + ":" + std::to_string(line_no) + ": row of frame " + std::to_string(frame) +
               " has " + std::to_string(cells.size() - 2) + " values, expected " +
               std::to_string(3 * num_markers) + " (truncated row)";
      return false;
    }
    Eigen::MatrixX3d P(num_markers, 3);
    for (int k = 0; k < num_markers; ++k)
      for (int c = 0; c < 3; ++c) {
        const std::string& cell = cells[2 + 3 * k + c];
        double v;
        if (cell.empty()) {
          P(k, c) = std::numeric_limits<double>::quiet_NaN();
        } else if (ToDouble(cell, &v) && !std::isinf(v)) {
          P(k, c) = v * to_m;  // NaN, as an empty cell, is a missing marker
        } else {
          *error = path + ":" + std::to_string(line_no) + ": bad number '" + cell + "'";
          return false;
        }
      }
    d.frame_numbers.push_back(frame);
    d.times_s.push_back(time);
    d.positions.push_back(std::move(P));
  }
  if (d.header_frames > 0 && d.num_frames() < d.header_frames) {
    const std::string notice = path + ": header says " + std::to_string(d.header_frames) +
                               " frames but the file ends after " + std::to_string(d.num_frames()) +
                               " (truncated)";
    if (!options.allow_truncated) {
      *error = notice;
      return false;
    }
    d.truncated = true;
    if (warning) *warning = notice;
  }
  if (d.num_frames() == 0) {
    *error = path + ": no data rows";
    return false;
  }
  *data = std::move(d);
  return true;
}

}  // namespace mvcap
