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
    if (names[i] == "DataRate" && ToDouble(values[i], &v)) d.data_rate_hz = v;
    if (names[i] == "NumFrames" && ToDouble(values[i], &v)) d.header_frames = static_cast<int>(v);
    if (names[i] == "NumMarkers" && ToDouble(values[i], &v)) num_markers = static_cast<int>(v);
    if (names[i] == "Units") units = values[i];
  }
  if (num_markers <= 0) {
    *error = path + ":3: no NumMarkers in the header";
    return false;
  }
  double to_m = 1e-3;
  if (units == "m") to_m = 1.0;
  else if (units == "cm") to_m = 1e-2;
  else if (units != "mm") {
    *error = path + ":3: unknown Units '" + units + "'";
    return false;
  }
  const auto marker_row = Split(header[3], sep);
  for (size_t i = 2; i < marker_row.size(); i += 3)
    if (!marker_row[i].empty()) d.marker_names.push_back(marker_row[i]);
  if (static_cast<int>(d.marker_names.size()) != num_markers) {
    *error = path + ":4: " + std::to_string(d.marker_names.size()) + " marker names but NumMarkers " +
             std::to_string(num_markers);
    return false;
  }
  std::string line;
  int line_no = 5;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t,\r") == std::string::npos) continue;  // blank line
    const auto cells = Split(line, sep);
    double frame, time;
    if (cells.size() < 2 || !ToDouble(cells[0], &frame) || !ToDouble(cells[1], &time)) {
      *error = path + ":" + std::to_string(line_no) + ": row does not start with frame and time";
      return false;
    }
    if (static_cast<int>(cells.size()) < 2 + 3 * num_markers) {
      *error = path + ":" + std::to_string(line_no) + ": row of frame " +
               std::to_string(static_cast<int>(frame)) + " has " + std::to_string(cells.size() - 2) +
               " values, expected " + std::to_string(3 * num_markers) + " (truncated row)";
      return false;
    }
    Eigen::MatrixX3d P(num_markers, 3);
    for (int k = 0; k < num_markers; ++k)
      for (int c = 0; c < 3; ++c) {
        const std::string& cell = cells[2 + 3 * k + c];
        double v;
        if (cell.empty()) {
          P(k, c) = std::numeric_limits<double>::quiet_NaN();
        } else if (ToDouble(cell, &v)) {
          P(k, c) = v * to_m;
        } else {
          *error = path + ":" + std::to_string(line_no) + ": bad number '" + cell + "'";
          return false;
        }
      }
    d.frame_numbers.push_back(static_cast<int>(frame));
    d.times_s.push_back(time);
    d.positions.push_back(std::move(P));
  }
  if (d.header_frames > 0 && d.num_frames() < d.header_frames) {
    const std::string notice = path + ": header says " + std::to_string(d.header_frames) +
                               " frames but the file ends after " +
                               std::to_string(d.num_frames()) + " (truncated)";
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
