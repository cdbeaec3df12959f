#include "export/blender_scene.h"

#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "calibration/rig.h"
#include "capture/take.h"
#include "core/atomic_file.h"
#include "core/clock.h"
#include "core/staged_output.h"
#include "deform/animation_io.h"
#include "deform/bvh.h"
#include "deform/mesh_io.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

bool Fail(std::string* error, const std::string& message) {
  if (error) *error = message;
  return false;
}

// `dir` itself, then its direct subfolders in sorted order.
std::vector<fs::path> SearchFolders(const fs::path& dir) {
  std::vector<fs::path> folders = {dir}, subs;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (entry.is_directory() && entry.path().filename().string().rfind('.', 0) != 0)
      subs.push_back(entry.path());
  std::sort(subs.begin(), subs.end());
  folders.insert(folders.end(), subs.begin(), subs.end());
  return folders;
}

// The first folder of `folders` holding `name`, as a path to it, or "".
std::string FirstWith(const std::vector<fs::path>& folders, const std::string& name) {
  for (const fs::path& f : folders)
    if (fs::exists(f / name)) return (f / name).string();
  return "";
}

// report.json beside `file`, or null when there is none; false on an unreadable one.
bool ReadReportBeside(const std::string& file, nlohmann::json* report, std::string* error) {
  *report = nullptr;
  const fs::path path = fs::path(file).parent_path() / "report.json";
  if (!fs::exists(path)) return true;
  std::ifstream in(path);
  *report = nlohmann::json::parse(in, nullptr, false);
  if (report->is_discarded()) return Fail(error, path.string() + ": not valid JSON");
  return true;
}

// Fills fps / first / last from a report's "timeline" when it has one.
bool TimelineFrom(const nlohmann::json& report, TakeResults* r) {
  if (!report.is_object() || !report.contains("timeline")) return false;
  const nlohmann::json& t = report["timeline"];
  if (!(t.value("fps", 0.0) > 0) || t.value("frames", 0) <= 0) return false;
  r->fps = t["fps"].get<double>();
  r->first_frame = t.value("first_frame", 0);
  r->last_frame = r->first_frame + t["frames"].get<int>() - 1;
  return true;
}

// A morph-target .glb of frames (source frames `names`, keyed at k / fps).
bool WriteMorphGlb(const std::string& path, const TriMesh& rest,
                   const std::vector<Eigen::MatrixX3d>& frames, const std::vector<int>& names,
                   double fps, std::string* error) {
  std::vector<double> times;
  for (int k : names) times.push_back(k / fps);
  return WriteGlbMorphAnimation(path, rest.V, rest.F, frames, times, names, fps, error);
}

// template_mesh/NNNNNN.ply as a morph-target .glb (the first frame is the base mesh).
bool TemplateSequenceToGlb(const std::string& dir, double fps, const std::string& glb,
                           std::string* error) {
  std::vector<std::pair<int, fs::path>> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string stem = entry.path().stem().string();
    if (entry.path().extension() != ".ply" || stem.size() != 6 ||
        stem.find_first_not_of("0123456789") != std::string::npos)
      continue;
    files.emplace_back(std::stoi(stem), entry.path());
  }
  if (files.empty()) return Fail(error, dir + ": no NNNNNN.ply template frames");
  std::sort(files.begin(), files.end());
  TriMesh rest;
  std::vector<Eigen::MatrixX3d> frames;
  std::vector<int> names;
  for (const auto& [k, path] : files) {
    TriMesh mesh;
    if (!ReadMesh(path.string(), &mesh, error)) return false;
    if (frames.empty()) rest = mesh;
    if (mesh.V.rows() != rest.V.rows())
      return Fail(error, path.string() + ": another vertex count than the first template frame");
    frames.push_back(mesh.V);
    names.push_back(k);
  }
  return WriteMorphGlb(glb, rest, frames, names, fps, error);
}

// animation.pc2 on rest.ply as a morph-target .glb, source frames from the PC2's start frame.
bool Pc2ToGlb(const TakeResults& r, const std::string& glb, std::string* error) {
  TriMesh rest;
  if (!ReadMesh(r.rest_ply, &rest, error)) return false;
  std::vector<Eigen::MatrixX3d> frames;
  double start = 0, rate = 1;
  if (!ReadPc2(r.animation_pc2, &frames, &start, &rate, error)) return false;
  if (frames.empty() || frames[0].rows() != rest.V.rows())
    return Fail(error, r.animation_pc2 + ": another vertex count than " + r.rest_ply);
  std::vector<int> names;
  for (size_t i = 0; i < frames.size(); ++i)
    names.push_back(static_cast<int>(std::lround(start + rate * static_cast<double>(i))));
  return WriteMorphGlb(glb, rest, frames, names, r.fps, error);
}

// The rig's cameras as the script wants them: K, cam_from_world R (row-major) and t, size, and
// the take's video of the camera when there is one.
nlohmann::json CamerasJson(const Rig& rig, const Take* take) {
  nlohmann::json cams = nlohmann::json::array();
  for (const Camera& c : rig.cameras) {
    const Eigen::Matrix3d R = c.cam_from_world.rotation.toRotationMatrix();
    nlohmann::json j = {
        {"name", c.name},
        {"width", c.image_width},
        {"height", c.image_height},
        {"fx", c.fx()},
        {"fy", c.fy()},
        {"cx", c.cx()},
        {"cy", c.cy()},
        {"R", {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)}},
        {"t",
         {c.cam_from_world.translation.x(), c.cam_from_world.translation.y(),
          c.cam_from_world.translation.z()}},
        {"video", ""}};
    if (take)
      for (const TakeCamera& tc : take->cameras)
        if (tc.name == c.name && !tc.video.empty())
          j["video"] = fs::absolute(fs::path(take->dir) / tc.video).string();
    cams.push_back(j);
  }
  return cams;
}

// Blender's exporters keep the extension they expect.
std::string StagedName(const std::string& path) { return TemporaryPathKeepingExtension(path); }

// The script's own "mvcap: error: " line of `log` (without the prefix), else the last line that
// looks like an error (Python traceback or Blender message), else the last line.
std::string LastErrorLine(const std::string& log) {
  std::ifstream in(log);
  std::string line, last, any;
  const std::string ours = "mvcap: error: ";
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (line.rfind(ours, 0) == 0) return line.substr(ours.size());
    any = line;
    if (line.find("Error") != std::string::npos || line.find("error") != std::string::npos)
      last = line;
  }
  return last.empty() ? any : last;
}

}  // namespace

void BlenderSceneOptions::Check() const {
  if (results_dir.empty()) throw std::invalid_argument("BlenderSceneOptions: results_dir is empty");
  if (blend.empty()) throw std::invalid_argument("BlenderSceneOptions: blend is empty");
}

std::string BlenderSceneSummary::BriefReport() const {
  std::ostringstream os;
  os << "Blender " << blender_version << ": " << cameras.size() << " cameras, " << objects.size()
     << " objects, frames " << results.first_frame << ".." << results.last_frame << " at "
     << results.fps << " fps, " << seconds << " s; wrote";
  for (const std::string& w : written) os << " " << w;
  return os.str();
}

std::string LocateBlenderSceneScript() {
  if (const char* env = std::getenv("MVCAP_BLENDER_SCRIPT")) return env;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed =
        exe.parent_path().parent_path() / "share" / "mvcap" / "blender_scene.py";
    if (fs::exists(installed)) return installed.string();
  }
  return MVCAP_BLENDER_SCRIPT_SOURCE;
}

bool FindTakeResults(const std::string& dir, TakeResults* r, std::string* error) {
  if (!fs::is_directory(dir)) return Fail(error, dir + ": no such folder");
  *r = TakeResults{};
  const std::vector<fs::path> folders = SearchFolders(dir);
  r->bvh = FirstWith(folders, "motion.bvh");
  r->animation_glb = FirstWith(folders, "animation.glb");
  if (r->animation_glb.empty()) {
    r->animation_pc2 = FirstWith(folders, "animation.pc2");
    if (!r->animation_pc2.empty()) {
      r->rest_ply = (fs::path(r->animation_pc2).parent_path() / "rest.ply").string();
      if (!fs::exists(r->rest_ply)) return Fail(error, r->rest_ply + ": missing beside the .pc2");
    }
  }
  r->rig = FirstWith(folders, "rig.yaml");
  const std::string animation = !r->animation_glb.empty() ? r->animation_glb : r->animation_pc2;
  if (r->bvh.empty() && animation.empty())
    return Fail(error, dir +
                           ": holds no motion.bvh and no animation.glb/.pc2 (here or one level "
                           "down)");
  nlohmann::json track_report, animate_report;
  bool have_timeline = false;
  if (!r->bvh.empty()) {
    const fs::path track = fs::path(r->bvh).parent_path();
    if (fs::exists(track / "joints.csv")) r->joints_csv = (track / "joints.csv").string();
    if (fs::is_directory(track / "template_mesh"))
      r->template_dir = (track / "template_mesh").string();
    if (!ReadReportBeside(r->bvh, &track_report, error)) return false;
    have_timeline = TimelineFrom(track_report, r);
    if (!have_timeline) {
      BvhMotion motion;
      if (!ReadBvh(r->bvh, &motion, error)) return false;
      r->fps = 1.0 / motion.frame_time_s;
      const nlohmann::json frames =
          track_report.is_object() ? track_report.value("frame_indices", nlohmann::json::array())
                                   : nlohmann::json::array();
      r->first_frame = frames.empty() ? 0 : frames.front().get<int>();
      r->last_frame = r->first_frame + motion.num_frames() - 1;
      have_timeline = true;
    }
  }
  if (!animation.empty()) {
    if (!ReadReportBeside(animation, &animate_report, error)) return false;
    TakeResults from_animation = *r;
    if (TimelineFrom(animate_report, &from_animation)) {
      if (!have_timeline) *r = from_animation;
      have_timeline = true;
    }
  }
  if (!have_timeline) {
    r->fps = 25.0;
    const bool listed = animate_report.is_object() && animate_report.contains("per_frame") &&
                        animate_report["per_frame"].is_object();
    const nlohmann::json frames =
        listed ? animate_report["per_frame"].value("source_frame", nlohmann::json::array())
               : nlohmann::json::array();
    if (frames.empty())
      return Fail(error, animation + ": no report.json with its frames beside it");
    r->first_frame = frames.front().get<int>();
    r->last_frame = frames.back().get<int>();
  }
  return true;
}

bool BuildBlenderScene(const BlenderSceneOptions& options, BlenderSceneSummary* summary,
                       std::string* error) {
  options.Check();
  BlenderSceneSummary s;
  if (!FindTakeResults(options.results_dir, &s.results, error)) return false;
  TakeResults& r = s.results;
  if (!options.rig.empty()) r.rig = options.rig;
  Rig rig;
  if (!r.rig.empty() && !ReadRig(r.rig, &rig, error)) return false;
  Take take;
  const bool have_take = !options.take_dir.empty();
  if (have_take) {
    ReadTakeOptions ro;
    ro.verify_frames = false;
    if (!ReadTake(options.take_dir, ro, &take, error)) return false;
    if (!take.cameras.empty() && take.cameras[0].fps > 0) r.fps = take.cameras[0].fps;
  }
  const std::string script = options.script.empty() ? LocateBlenderSceneScript() : options.script;
  if (!fs::exists(script)) return Fail(error, script + ": the Blender scene script is missing");

  // Work folder: the job, the converted animations and Blender's log.
  const fs::path work =
      fs::temp_directory_path() /
      ("mvcap_blender_" + std::to_string(::getpid()) + "_" +
       std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
  fs::create_directories(work);
  auto cleanup = [&] {
    std::error_code ec;
    fs::remove_all(work, ec);
  };
  std::string scan_glb = r.animation_glb;
  if (scan_glb.empty() && !r.animation_pc2.empty()) {
    scan_glb = (work / "scan.glb").string();
    if (!Pc2ToGlb(r, scan_glb, error)) return cleanup(), false;
  }
  std::string template_glb;
  if (!r.template_dir.empty()) {
    template_glb = (work / "template.glb").string();
    if (!TemplateSequenceToGlb(r.template_dir, r.fps, template_glb, error)) return cleanup(), false;
  }
  struct Output {
    std::string path, staged;
  };
  std::vector<Output> outputs;
  for (const std::string& p : {options.blend, options.abc, options.fbx})
    if (!p.empty()) {
      fs::create_directories(fs::absolute(p).parent_path());
      outputs.push_back({p, StagedName(fs::absolute(p).string())});
    }
  auto staged = [&](const std::string& p) {
    for (const Output& o : outputs)
      if (o.path == p && !p.empty()) return o.staged;
    return std::string();
  };
  const nlohmann::json job = {{"fps", r.fps},
                              {"first_frame", r.first_frame},
                              {"last_frame", r.last_frame},
                              {"bvh", r.bvh.empty() ? "" : fs::absolute(r.bvh).string()},
                              {"scan_glb", scan_glb.empty() ? "" : fs::absolute(scan_glb).string()},
                              {"template_glb", template_glb},
                              {"cameras", CamerasJson(rig, have_take ? &take : nullptr)},
                              {"floor", options.floor},
                              {"blend", staged(options.blend)},
                              {"abc", staged(options.abc)},
                              {"fbx", staged(options.fbx)},
                              {"summary", (work / "summary.json").string()}};
  const fs::path job_path = work / "job.json";
  std::ofstream(job_path) << job.dump(1) << "\n";
  const fs::path log = work / "blender.log";
  const std::string cmd = "'" + options.blender +
                          "' -b --factory-startup --python-exit-code 1 --python '" + script +
                          "' -- '" + job_path.string() + "' > '" + log.string() + "' 2>&1";
  const auto t0 = SteadyClock::now();
  const int status = std::system(cmd.c_str());
  s.seconds = Seconds(t0);
  std::ifstream summary_in(work / "summary.json");
  if (status != 0 || !summary_in) {
    const std::string kept = options.blend + ".log";
    std::error_code ec;
    fs::copy_file(log, kept, fs::copy_options::overwrite_existing, ec);
    for (const Output& o : outputs) fs::remove(o.staged, ec);
    const std::string line = LastErrorLine(log.string());
    cleanup();
    return Fail(error, options.blender + " failed building " + options.blend + ": " + line +
                           " (log: " + kept + ")");
  }
  const nlohmann::json done = nlohmann::json::parse(summary_in, nullptr, false);
  if (!done.is_discarded()) {
    s.blender_version = done.value("blender", "");
    s.cameras = done.value("cameras", std::vector<std::string>{});
    s.objects = done.value("objects", std::vector<std::string>{});
  }
  for (const Output& o : outputs) {
    std::string why;
    if (!fs::exists(o.staged)) {
      cleanup();
      return Fail(error, o.path + ": Blender did not write it (see the script's log)");
    }
    if (!CheckWritten(o.staged, &why)) {
      std::error_code ec;
      for (const Output& q : outputs) fs::remove(q.staged, ec);
      cleanup();
      return Fail(error, o.path + ": " + why);
    }
  }
  for (const Output& o : outputs) {
    std::error_code ec;
    fs::rename(o.staged, o.path, ec);
    if (ec) {
      cleanup();
      return Fail(error, o.path + ": cannot rename into place: " + ec.message());
    }
    s.written.push_back(o.path);
  }
  cleanup();
  if (summary) *summary = std::move(s);
  return true;
}

}  // namespace mvcap
