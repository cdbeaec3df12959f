#include "pipeline/chunk_merge.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>
#include <set>

namespace fs = std::filesystem;

namespace mvcap {
namespace {

std::string FrameFile(int frame) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.ply", frame);
  return name;
}

int OwnerOf(const std::vector<ChunkRange>& chunks, int frame) {
  for (int k = 0; k < static_cast<int>(chunks.size()); ++k)
    if (frame >= chunks[k].own_first && frame < chunks[k].own_end) return k;
  return -1;
}

bool Copy(const fs::path& from, const fs::path& to, std::string* error) {
  std::error_code ec;
  fs::copy_file(from, to, fs::copy_options::overwrite_existing, ec);
  if (ec) *error = from.string() + ": cannot copy to " + to.string() + " (" + ec.message() + ")";
  return !ec;
}

bool ReadJsonFile(const fs::path& path, nlohmann::json* j, std::string* error) {
  std::ifstream in(path);
  *j = nlohmann::json::parse(in, nullptr, false);
  if (!in.is_open() || j->is_discarded()) {
    *error = path.string() + ": missing or not JSON";
    return false;
  }
  return true;
}

/// Replaces every per-frame array of `merged` (an array as long as chunk 0's processed range, not
/// named in `not_per_frame`) by the owning chunk's elements over the merged range.
void MergePerFrameArrays(nlohmann::json* merged, const std::vector<nlohmann::json>& reports,
                         const std::vector<ChunkRange>& chunks,
                         const std::vector<std::string>& path) {
  static const std::set<std::string> not_per_frame = {"cameras", "notes"};
  for (auto it = merged->begin(); it != merged->end(); ++it) {
    if (!merged->is_object()) return;
    std::vector<std::string> here = path;
    here.push_back(it.key());
    if (it->is_object()) {
      MergePerFrameArrays(&it.value(), reports, chunks, here);
      continue;
    }
    if (!it->is_array() || not_per_frame.count(it.key()) ||
        static_cast<int>(it->size()) != chunks[0].end - chunks[0].first)
      continue;
    nlohmann::json out = nlohmann::json::array();
    for (int k = 0; k < static_cast<int>(chunks.size()); ++k) {
      const nlohmann::json* node = &reports[k];
      for (const std::string& key : here) node = node->contains(key) ? &(*node)[key] : nullptr;
      if (!node || !node->is_array()) break;
      for (int f = chunks[k].own_first; f < chunks[k].own_end; ++f) {
        const int i = f - chunks[k].first;
        if (i < static_cast<int>(node->size())) out.push_back((*node)[i]);
      }
    }
    *it = out;
  }
}

/// The merged report.json of a chunked stage: chunk 0's, with per-frame arrays over the whole
/// range, `summed` counters added up, `maxed` figures maximized, the timeline's frame count and
/// first frame set, and every chunk's own report under "chunks".
bool MergeReports(const std::vector<std::string>& chunk_dirs, const std::vector<ChunkRange>& chunks,
                  const std::vector<std::string>& summed, const std::vector<std::string>& maxed,
                  const fs::path& out, std::string* error) {
  std::vector<nlohmann::json> reports(chunk_dirs.size());
  for (size_t k = 0; k < chunk_dirs.size(); ++k)
    if (!ReadJsonFile(fs::path(chunk_dirs[k]) / "report.json", &reports[k], error)) return false;
  nlohmann::json merged = reports[0];
  MergePerFrameArrays(&merged, reports, chunks, {});
  const int frames = chunks.back().own_end - chunks.front().own_first;
  for (const std::string& key : summed) {
    if (!merged.contains(key) || !merged[key].is_number()) continue;
    double total = 0;
    for (const nlohmann::json& r : reports) total += r.value(key, 0.0);
    merged[key] = total;
  }
  for (const std::string& key : maxed) {
    if (!merged.contains(key) || !merged[key].is_number()) continue;
    double m = 0;
    for (const nlohmann::json& r : reports) m = std::max(m, r.value(key, 0.0));
    merged[key] = m;
  }
  if (merged.contains("frames") && merged["frames"].is_number()) merged["frames"] = frames;
  if (merged.contains("timeline")) {
    merged["timeline"]["first_frame"] = chunks.front().own_first;
    merged["timeline"]["frames"] = frames;
  }
  nlohmann::json list = nlohmann::json::array();
  for (size_t k = 0; k < reports.size(); ++k)
    list.push_back({{"first", chunks[k].first},
                    {"end", chunks[k].end},
                    {"own_first", chunks[k].own_first},
                    {"own_end", chunks[k].own_end},
                    {"report", reports[k]}});
  merged["chunks"] = list;
  std::ofstream o(out / "report.json");
  o << merged.dump(2) << "\n";
  if (!o) {
    *error = (out / "report.json").string() + ": cannot write";
    return false;
  }
  return true;
}

/// joints.csv of one chunk: per frame its rows (the text after "frame,").
bool ReadJointRows(const fs::path& path, std::map<int, std::vector<std::string>>* rows,
                   std::string* error) {
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line)) {
    *error = path.string() + ": missing or empty";
    return false;
  }
  while (std::getline(in, line)) {
    const size_t comma = line.find(',');
    if (comma == std::string::npos) continue;
    (*rows)[std::stoi(line.substr(0, comma))].push_back(line.substr(comma + 1));
  }
  return true;
}

bool MergeJoints(const std::vector<std::string>& dirs, const std::vector<ChunkRange>& chunks,
                 const fs::path& out, std::string* error) {
  std::vector<std::map<int, std::vector<std::string>>> rows(dirs.size());
  std::string header;
  for (size_t k = 0; k < dirs.size(); ++k) {
    if (!ReadJointRows(fs::path(dirs[k]) / "joints.csv", &rows[k], error)) return false;
  }
  std::ifstream first(fs::path(dirs[0]) / "joints.csv");
  std::getline(first, header);
  std::ofstream o(out / "joints.csv");
  o << header << "\n";
  for (int f = chunks.front().own_first; f < chunks.back().own_end; ++f) {
    const int k = OwnerOf(chunks, f);
    if (!rows[k].count(f)) continue;  // a frame the tracker did not write stays absent
    for (const std::string& r : rows[k].at(f)) o << f << "," << r << "\n";
  }
  if (!o) {
    *error = (out / "joints.csv").string() + ": cannot write";
    return false;
  }
  return true;
}

bool MergeMeshes(const std::vector<std::string>& dirs, const std::vector<ChunkRange>& chunks,
                 const fs::path& out, std::string* error) {
  fs::create_directories(out / "template_mesh");
  for (int f = chunks.front().own_first; f < chunks.back().own_end; ++f) {
    const fs::path mine = fs::path(dirs[OwnerOf(chunks, f)]) / "template_mesh" / FrameFile(f);
    if (fs::exists(mine) && !Copy(mine, out / "template_mesh" / FrameFile(f), error)) return false;
  }
  return true;
}

/// A BVH split into its text before the frame lines (up to "Frame Time:") and its frame lines.
bool ReadBvhText(const fs::path& path, std::vector<std::string>* header,
                 std::vector<std::string>* frames, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path.string() + ": missing";
    return false;
  }
  std::string line;
  bool motion = false;
  while (std::getline(in, line)) {
    if (!motion) {
      header->push_back(line);
      if (line.rfind("Frame Time:", 0) == 0) motion = true;
    } else if (!line.empty()) {
      frames->push_back(line);
    }
  }
  if (!motion) *error = path.string() + ": no MOTION section";
  return motion;
}

bool MergeBvh(const std::vector<std::string>& dirs, const std::vector<ChunkRange>& chunks,
              const fs::path& out, std::string* error) {
  std::vector<std::vector<std::string>> headers(dirs.size()), frames(dirs.size());
  for (size_t k = 0; k < dirs.size(); ++k)
    if (!ReadBvhText(fs::path(dirs[k]) / "motion.bvh", &headers[k], &frames[k], error))
      return false;
  std::vector<std::string> lines;
  for (int f = chunks.front().own_first; f < chunks.back().own_end; ++f) {
    const int k = OwnerOf(chunks, f);
    const int i = f - chunks[k].first;
    if (i >= static_cast<int>(frames[k].size())) {
      *error = (fs::path(dirs[k]) / "motion.bvh").string() + ": has no frame " + std::to_string(f);
      return false;
    }
    lines.push_back(frames[k][i]);
  }
  std::ofstream o(out / "motion.bvh");
  for (const std::string& h : headers[0])
    o << (h.rfind("Frames:", 0) == 0 ? "Frames: " + std::to_string(lines.size()) : h) << "\n";
  for (const std::string& l : lines) o << l << "\n";
  if (!o) *error = (out / "motion.bvh").string() + ": cannot write";
  return static_cast<bool>(o);
}

/// One camera's overlay video (FFV1, lossless) over the merged range: frame f from its source
/// chunk's video, frame f - first of that chunk.
bool MergeOverlayVideo(const std::vector<std::string>& dirs, const std::vector<ChunkRange>& chunks,
                       const std::string& name, const fs::path& out, std::string* error) {
  std::vector<cv::VideoCapture> videos(dirs.size());
  std::vector<int> next(dirs.size(), 0);  // the next frame index each chunk's video reads
  cv::VideoWriter writer;
  cv::Mat image;
  for (int f = chunks.front().own_first; f < chunks.back().own_end; ++f) {
    const int k = OwnerOf(chunks, f);
    const fs::path path = fs::path(dirs[k]) / "overlay" / name;
    if (!videos[k].isOpened() && !videos[k].open(path.string())) {
      *error = path.string() + ": cannot open the overlay video";
      return false;
    }
    const int wanted = f - chunks[k].first;
    for (; next[k] < wanted; ++next[k]) videos[k].grab();
    ++next[k];
    if (!videos[k].read(image) || image.empty()) {
      *error = path.string() + ": has no frame " + std::to_string(f);
      return false;
    }
    if (!writer.isOpened() &&
        !writer.open((out / "overlay" / name).string(), cv::VideoWriter::fourcc('F', 'F', 'V', '1'),
                     videos[k].get(cv::CAP_PROP_FPS), image.size(), true)) {
      *error = (out / "overlay" / name).string() + ": cannot write";
      return false;
    }
    writer.write(image);
  }
  return true;
}

/// overlay/<camera>.avi of every camera chunk 0 wrote, when every chunk wrote overlays.
bool MergeOverlays(const std::vector<std::string>& dirs, const std::vector<ChunkRange>& chunks,
                   const fs::path& out, std::string* error) {
  for (const std::string& d : dirs)
    if (!fs::is_directory(fs::path(d) / "overlay")) return true;
  fs::create_directories(out / "overlay");
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(fs::path(dirs[0]) / "overlay"))
    if (entry.path().extension() == ".avi") names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  for (const std::string& name : names)
    if (!MergeOverlayVideo(dirs, chunks, name, out, error)) return false;
  return true;
}

}  // namespace

bool MergeTrackChunks(const std::vector<std::string>& chunk_dirs,
                      const std::vector<ChunkRange>& chunks, const std::string& out_dir,
                      std::string* error) {
  if (chunk_dirs.size() != chunks.size() || chunks.empty())
    throw std::invalid_argument("MergeTrackChunks: one folder per chunk");
  const fs::path out(out_dir);
  fs::create_directories(out);
  if (!MergeMeshes(chunk_dirs, chunks, out, error) ||
      !MergeJoints(chunk_dirs, chunks, out, error) || !MergeBvh(chunk_dirs, chunks, out, error) ||
      !MergeOverlays(chunk_dirs, chunks, out, error))
    return false;
  for (const char* name : {"template_adapted.ply", "template_adapted.json"})
    if (fs::exists(fs::path(chunk_dirs[0]) / name) &&
        !Copy(fs::path(chunk_dirs[0]) / name, out / name, error))
      return false;
  return MergeReports(chunk_dirs, chunks, {"reinitializations", "recoveries", "backward_frames"},
                      {}, out, error);
}

bool MergeAnimateChunks(const std::vector<std::string>& chunk_dirs,
                        const std::vector<ChunkRange>& chunks, const std::string& out_dir,
                        std::string* error) {
  if (chunk_dirs.size() != chunks.size() || chunks.empty())
    throw std::invalid_argument("MergeAnimateChunks: one folder per chunk");
  const fs::path out(out_dir);
  fs::create_directories(out);
  for (size_t k = 0; k < chunks.size(); ++k)
    for (int f = chunks[k].own_first; f < chunks[k].own_end; ++f) {
      const fs::path from = fs::path(chunk_dirs[k]) / FrameFile(f);
      if (!fs::exists(from)) {
        *error = from.string() + ": missing (animate chunks must use --format ply)";
        return false;
      }
      if (!Copy(from, out / FrameFile(f), error)) return false;
    }
  return MergeReports(
      chunk_dirs, chunks,
      {"flipped_triangles", "flipped_triangles_before_repair", "rereferenced_frames"},
      {"volume_change_max", "volume_change_max_before_correction"}, out, error);
}

}  // namespace mvcap
