// `mvcap texture`: static and per-frame textures of a mesh sequence (or one mesh) from a take's
// videos (texture/): atlas, visibility, blending or view selection, colour correction, robust
// fusion; writes .glb, OBJ + MTL + PNG, dynamic atlases and report.json; --render CAM measures a
// held-out view against the ceiling (the same atlas from CAM's own pixels) and the baseline
// (per-vertex colour from the best-facing camera).

#include <CLI/CLI.hpp>
#include <limits>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <regex>
#include <spdlog/spdlog.h>
#include <sstream>

#include "apps/cli_util.h"
#include "apps/commands.h"
#include "core/clock.h"
#include "apps/log.h"
#include "apps/outputs.h"
#include "calibration/calibration_report.h"
#include "calibration/rig.h"
#include "capture/take.h"
#include "capture/take_reader.h"
#include "core/atomic_file.h"
#include "deform/mesh_io.h"
#include "texture/atlas.h"
#include "texture/fusion_chunk.h"
#include "texture/mesh_uvs.h"
#include "texture/seam_metrics.h"
#include "texture/take_texturing.h"
#include "texture/texel_map.h"
#include "texture/textured_mesh_io.h"
#include "texture/textured_render.h"
#include "texture/vertex_colour_baseline.h"
#include "tracking/background_model.h"
#include "tracking/rig_video_fit.h"
#include "tracking/silhouette.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

using Clock = SteadyClock;

struct TextureArgs {
  std::string take, rig, mesh_seq, mesh, cameras, out, render, method = "select";
  std::string silhouettes = "auto";
  int frame = -1, atlas_size = 2048, threads = 2, render_every = 5, max_frames = 0;
  bool static_mode = false, dynamic = false, no_correction = false, no_frame_images = false;
  bool no_reference = false, no_seam_levelling = false;
  bool fit_rig = false;
  // Texturing in chunks (texture/fusion_chunk.h): the correction only, one chunk's colours, or
  // the fusion of the chunks' colours.
  bool correction_only = false;
  std::string corrections, colour_frames, fuse;
};

// --colour-frames START:END (take frames, END exclusive); bad usage otherwise.
std::pair<int, int> ParseColourFrames(const std::string& spec) {
  const std::regex range(R"((\d{1,9}):(\d{1,9}))");
  std::smatch m;
  if (!std::regex_match(spec, m, range) || std::stoi(m[1]) >= std::stoi(m[2]))
    UsageError("--colour-frames " + spec + ": expected START:END with START < END");
  return {std::stoi(m[1]), std::stoi(m[2])};
}

[[noreturn]] void Fail(const std::string& m) { throw CommandError{m}; }

/// Meshes of a sequence folder (NNNNNN.ply, NNNNNN = take frame) or one mesh at one frame.
struct MeshInput {
  TriMesh first;
  std::vector<int> frames;
  std::vector<Eigen::MatrixX3d> V;
  bool has_uvs = false;
  Atlas uv_atlas;
};

/// The first mesh with its own UVs when it has them (texture/mesh_uvs.h), or just the mesh.
TriMesh ReadFirstMesh(const std::string& path, int atlas_size, MeshInput* in) {
  TriMesh m;
  std::string error;
  if (!ReadMeshWithUvs(path, atlas_size, atlas_size, &m, &in->uv_atlas, &in->has_uvs, &error)) Fail(error);
  return m;
}

MeshInput LoadMeshes(const TextureArgs& a) {
  MeshInput in;
  std::string error;
  if (!a.mesh.empty()) {
    if (a.frame < 0) Fail("--mesh needs --frame N");
    in.first = ReadFirstMesh(a.mesh, a.atlas_size, &in);
    in.frames = {a.frame};
    in.V = {in.first.V};
    return in;
  }
  if (!fs::is_directory(a.mesh_seq)) Fail(a.mesh_seq + ": not a folder");
  std::map<int, fs::path> files;
  for (const auto& e : fs::directory_iterator(a.mesh_seq)) {
    std::smatch m;
    const std::string name = e.path().filename().string();
    if (std::regex_match(name, m, std::regex(R"((\d+)\.(ply|obj|off|stl))"))) files[std::stoi(m[1])] = e.path();
  }
  if (files.empty()) Fail(a.mesh_seq + ": no NNNNNN.ply meshes");
  for (const auto& [frame, path] : files) {
    if (a.max_frames > 0 && static_cast<int>(in.frames.size()) >= a.max_frames) break;
    TriMesh m;
    if (in.frames.empty()) m = in.first = ReadFirstMesh(path.string(), a.atlas_size, &in);
    else if (!ReadMesh(path.string(), &m, &error)) Fail(error);
    if (m.V.rows() != in.first.V.rows() || m.F != in.first.F)
      Fail(path.string() + ": not the same mesh as the sequence's first (vertex count or faces differ)");
    in.frames.push_back(frame);
    in.V.push_back(m.V);
  }
  return in;
}

/// Image silhouettes: "none", "auto" (background subtraction against the take's clean plates,
/// tracking/silhouette.h; none when the take has no plates) or a folder of camNN/NNNNNN.png or of
/// camNN.avi mask videos (what `mvcap track --masks` writes into OUT/silhouettes/; video frame k
/// is take frame k, so the track must start at the take's first frame).
class SilhouetteSource {
 public:
  SilhouetteSource(const std::string& spec, const Take& take) : spec_(spec) {
    if (spec == "auto") {
      for (size_t c = 0; c < take.cameras.size(); ++c) {
        const cv::Mat plate = ReadBackground(take, c);
        if (plate.empty()) {
          extractors_.clear();
          spdlog::warn("texture: {}: no clean plate, weights use the mesh's coverage only",
                       take.cameras[c].name);
          break;
        }
        extractors_.push_back(std::make_unique<SilhouetteExtractor>(BackgroundFromPlate(plate), SilhouetteOptions()));
      }
    } else if (spec != "none" && !fs::is_directory(spec)) {
      Fail("--silhouettes " + spec + ": expected auto, none or a folder camNN/NNNNNN.png or camNN.avi");
    }
  }
  /// Silhouette of take camera `c` at `frame`, or an empty Mat. Extracted silhouettes and those
  /// decoded from mask videos are kept (the texturing passes and the evaluation ask for the same
  /// ones). Thread-safe.
  cv::Mat Get(int frame, int c, const std::string& name, const cv::Mat& image) {
    if (spec_ == "none") return cv::Mat();
    if (spec_ == "auto") {
      if (extractors_.empty()) return cv::Mat();
      {
        std::lock_guard<std::mutex> lock(mutex_);
        auto it = cache_.find({frame, c});
        if (it != cache_.end()) return it->second;
      }
      cv::Mat mask;
      extractors_[c]->Extract(image, &mask);
      std::lock_guard<std::mutex> lock(mutex_);
      cache_[{frame, c}] = mask;
      return mask;
    }
    const fs::path video = fs::path(spec_) / (name + ".avi");
    if (fs::exists(video)) return FromVideo(frame, c, video, image.size());
    char file[32];
    std::snprintf(file, sizeof(file), "%06d.png", frame);
    const fs::path p = fs::path(spec_) / name / file;
    cv::Mat m = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
    if (m.empty()) Fail(p.string() + ": cannot read silhouette");
    return m;
  }

 private:
  /// Frame `frame` of a mask video, decoding forward from where the camera's video stands and
  /// keeping every decoded mask.
  cv::Mat FromVideo(int frame, int c, const fs::path& video, const cv::Size& size) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = cache_.find({frame, c});
    if (it != cache_.end()) return it->second;
    MaskVideo& v = videos_[c];
    if (!v.capture.isOpened() && !v.capture.open(video.string(), cv::CAP_FFMPEG))
      Fail(video.string() + ": cannot open the mask video");
    cv::Mat decoded, grey;
    while (v.next <= frame) {
      if (!v.capture.read(decoded) || decoded.empty())
        Fail(video.string() + ": no mask for frame " + std::to_string(frame) + " (the video has " +
             std::to_string(v.next) + ")");
      if (decoded.size() != size) Fail(video.string() + ": masks are not of the camera's image size");
      if (decoded.channels() == 3) cv::cvtColor(decoded, grey, cv::COLOR_BGR2GRAY);
      else grey = decoded;
      cache_[{v.next++, c}] = grey > 127;
    }
    return cache_.at({frame, c});
  }

  struct MaskVideo {
    cv::VideoCapture capture;
    int next = 0;
  };
  std::string spec_;
  std::vector<std::unique_ptr<SilhouetteExtractor>> extractors_;
  std::mutex mutex_;
  std::map<std::pair<int, int>, cv::Mat> cache_;
  std::map<int, MaskVideo> videos_;
};

/// Mean of per-frame comparisons.
struct MeanComparison {
  double psnr = 0, ssim = 0, grey = 0;
  int n = 0;
  void Add(const ImageComparison& c) {
    if (c.pixels == 0) return;
    psnr += c.psnr_db, ssim += c.ssim, grey += c.mean_abs_grey, ++n;
  }
  nlohmann::json Json() const {
    return {{"psnr_db", n ? psnr / n : 0.0}, {"ssim", n ? ssim / n : 0.0},
            {"mean_abs_grey", n ? grey / n : 0.0}, {"frames", n}};
  }
};

cv::Mat Paint(const TexelMap& map, const PaddingPlan& plan, const std::vector<cv::Vec3b>& bgr) {
  cv::Mat atlas;
  PaintAtlas(map, plan, bgr, cv::Vec3b(128, 128, 128), &atlas);
  return atlas;
}

std::vector<cv::Vec3b> ToBgr8(const std::vector<Eigen::Vector3f>& c) {
  std::vector<cv::Vec3b> out(c.size());
  for (size_t i = 0; i < c.size(); ++i) out[i] = mvcap::ToBgr8(c[i]);
  return out;
}

// The whole texture run, writing into `out_dir` (the staging folder of --out).
void RunTextureInto(const TextureArgs& a, const std::string& out_dir) {
  const auto t0 = Clock::now();
  std::string error;
  Rig rig = ReadRigOrFail(a.rig);
  const Take take = ReadTakeOrFail(a.take, /*verify_frames=*/true);
  if (a.fit_rig) {
    std::vector<std::string> notes;
    if (!FitRigToTake(take, RigVideoFitOptions{}, &rig, &notes, &error)) Fail(a.rig + ": " + error);
    for (const std::string& n : notes) spdlog::info("texture: rig fitted to the video: {}", n);
  }
  TakeTexturingOptions options;
  if (!ParseColourMethod(a.method, &options.colour.method)) Fail("--method " + a.method + ": expected blend or select");
  options.colour_correction = !a.no_correction;
  options.seam_levelling = !a.no_seam_levelling;
  options.dynamic = a.dynamic;
  options.threads = options.colour.threads = std::max(1, a.threads);
  options.correction_only = a.correction_only;
  if (!a.colour_frames.empty()) std::tie(options.colour_first, options.colour_end) = ParseColourFrames(a.colour_frames);

  MeshInput meshes = LoadMeshes(a);
  // Cameras: the chosen ones, each matched to the take's camera of the same name.
  auto take_index = [&](const std::string& name) {
    for (size_t c = 0; c < take.cameras.size(); ++c)
      if (take.cameras[c].name == name) return static_cast<int>(c);
    return -1;
  };
  std::vector<std::string> names = SplitCommaList(a.cameras);
  if (names.empty())
    for (const Camera& c : rig.cameras) names.push_back(c.name);
  TakeTexturingInput input;
  input.take = &take;
  input.F = meshes.first.F;
  input.frames = meshes.frames;
  input.V = meshes.V;
  for (const std::string& n : names) {
    const int r = rig.Find(n), t = take_index(n);
    if (r < 0) Fail(a.rig + ": no camera " + n);
    if (t < 0) Fail(a.take + ": no camera " + n);
    input.cameras.push_back(rig.cameras[r]);
    input.take_camera.push_back(t);
  }
  for (int f : input.frames)
    if (f < 0 || f >= take.frame_count) Fail("frame " + std::to_string(f) + ": not in the take (" + std::to_string(take.frame_count) + " frames)");
  SilhouetteSource silhouettes(a.silhouettes, take);
  input.silhouette = [&](int frame, int k, const cv::Mat& image) {
    return silhouettes.Get(frame, input.take_camera[k], input.cameras[k].name, image);
  };

  // Atlas: the mesh's own UVs, or charts along the rig's camera directions (all cameras, so the
  // atlas does not depend on which cameras colour it).
  auto t = Clock::now();
  Atlas atlas;
  AtlasOptions atlas_options;
  atlas_options.size_texels = a.atlas_size;
  if (meshes.has_uvs) {
    atlas = meshes.uv_atlas;
  } else {
    std::vector<Eigen::Vector3d> centres;
    for (const Camera& c : rig.cameras) centres.push_back(c.CenterInWorld());
    const Eigen::Vector3d body = meshes.first.V.colwise().mean().transpose();
    try {
      atlas = BuildAtlas(meshes.first, ChartDirectionsFromCameras(centres, body), atlas_options);
    } catch (const std::invalid_argument& e) {
      Fail(e.what());
    }
  }
  const AtlasSummary atlas_summary = SummarizeAtlas(meshes.first, atlas);
  const TexelMap map = BuildTexelMap(atlas, input.F.rows());
  const PaddingPlan padding = BuildPaddingPlan(map, atlas_options.padding_texels + 1.0);
  input.map = &map;
  input.atlas = &atlas;
  const double t_atlas = Seconds(t);
  spdlog::info("texture: atlas {}x{}: {} ({:.2f} s)", atlas.width, atlas.height, atlas_summary.BriefReport(), t_atlas);

  const fs::path out(out_dir);
  // Frames to evaluate on the held-out camera (every render_every-th) keep their dynamic colours.
  const int render_cam = a.render.empty() ? -1 : rig.Find(a.render);
  if (!a.render.empty() && (render_cam < 0 || take_index(a.render) < 0))
    Fail("--render " + a.render + ": no such camera in the rig and the take");
  std::map<int, std::vector<cv::Vec3b>> eval_dynamic;
  auto is_eval = [&](int i) { return i % std::max(1, a.render_every) == 0; };
  std::map<int, int> frame_pos;
  for (size_t i = 0; i < input.frames.size(); ++i) frame_pos[input.frames[i]] = i;
  std::unique_ptr<cv::VideoWriter> video;
  const fs::path dyn_dir = out / "dynamic";
  if (a.dynamic) fs::create_directories(dyn_dir);
  DynamicFrameSink sink = [&](int frame, const std::vector<cv::Vec3b>& bgr, std::string* err) {
    const cv::Mat img = Paint(map, padding, bgr);
    if (!video) {
      video = std::make_unique<cv::VideoWriter>((dyn_dir / "atlas.avi").string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                                                take.cameras[0].fps > 0 ? take.cameras[0].fps : 25.0, img.size());
      if (!video->isOpened()) {
        *err = (dyn_dir / "atlas.avi").string() + ": cannot open video writer";
        return false;
      }
    }
    video->write(img);
    if (!a.no_frame_images) {
      char name[32];
      std::snprintf(name, sizeof(name), "atlas_%06d.png", frame);
      if (!WriteImageAtomic((dyn_dir / name).string(), img, err)) return false;
    }
    if (render_cam >= 0 && is_eval(frame_pos[frame])) eval_dynamic[frame] = bgr;
    return true;
  };
  // The chunks' inputs: the take's corrections, the chunks' colours (in take order).
  std::vector<ColourCorrection> given_corrections;
  ColourCorrectionSummary given_summary;
  if (!a.corrections.empty()) {
    if (!ReadColourCorrections(a.corrections, names, &given_corrections, &given_summary, &error)) Fail(error);
    options.given_corrections = &given_corrections;
  }
  std::vector<FusionChunk> chunks;
  for (const std::string& dir : SplitCommaList(a.fuse)) {
    chunks.emplace_back();
    if (!ReadFusionChunk((fs::path(dir) / "colours.bin").string(), map.size(), &chunks.back(), &error)) Fail(error);
  }
  if (!a.fuse.empty()) options.given_chunks = &chunks;
  TakeTexturingResult result;
  if (!TextureTake(input, options, sink, &result, &error)) Fail(error);
  if (!a.corrections.empty()) result.correction_summary = given_summary;
  if (a.correction_only) {
    if (!WriteColourCorrections((out / "corrections.json").string(), names, result.corrections,
                                result.correction_summary, &error))
      Fail(error);
    spdlog::info("texture: colour correction of {} cameras ({})", names.size(), result.correction_summary.BriefReport());
    return;
  }
  if (!a.colour_frames.empty()) {
    if (!WriteFusionChunk((out / "colours.bin").string(), result.chunk, &error)) Fail(error);
    spdlog::info("texture: colours of {} frames ({} texels) for the fusion ({:.2f} s)", result.chunk.frames.size(),
                 map.size(), result.timings_s["colour_texels"] + result.timings_s["read_frames"]);
    return;
  }
  if (video) video->release();
  const cv::Mat static_atlas = Paint(map, padding, ToBgr8(result.static_bgr));
  spdlog::info("texture: {} frames, {} cameras, coverage {:.4f} of the seen surface ({:.4f} seen); {} ({:.2f} s)",
               result.frames, input.cameras.size(), result.coverage, result.seen_fraction,
               result.correction_summary.BriefReport(), result.timings_s["total"]);

  // Outputs: glb (with the motion when a sequence), OBJ + MTL + PNG of the static texture.
  t = Clock::now();
  std::vector<Eigen::MatrixX3d> morph;
  std::vector<double> times;
  const double fps = take.cameras[0].fps > 0 ? take.cameras[0].fps : 25.0;
  if (input.frames.size() > 1)
    for (size_t i = 0; i < input.frames.size(); ++i) morph.push_back(input.V[i]), times.push_back(input.frames[i] / fps);
  if (!WriteTexturedGlb((out / "textured.glb").string(), input.V[0], input.F, atlas, static_atlas, morph, times, &error) ||
      !WriteTexturedObj((out / "textured.obj").string(), input.V[0], input.F, atlas, static_atlas, &error))
    Fail(error);
  const double t_write = Seconds(t);
  const SeamJumps seams = MeasureSeams(input.F, atlas, static_atlas);

  nlohmann::json report;
  report["format"] = "mvcap-texture-report";
  report["version"] = 1;
  report["mode"] = a.dynamic ? "dynamic" : "static";
  report["method"] = ColourMethodName(options.colour.method);
  report["frames"] = input.frames.size();
  report["cameras"] = names;
  report["atlas"] = {{"width", atlas.width}, {"height", atlas.height}, {"own_uvs", meshes.has_uvs},
                     {"charts", atlas_summary.num_charts}, {"fill", atlas_summary.fill},
                     {"density_texels_per_m", atlas_summary.mean_density_texels_per_m},
                     {"density_spread", atlas_summary.density_spread},
                     {"worst_stretch", atlas_summary.worst_stretch}, {"mean_stretch", atlas_summary.mean_stretch},
                     {"mapped_texels", map.size()}};
  report["coverage"] = result.coverage;
  report["seen_fraction"] = result.seen_fraction;
  report["seams"] = {{"seam_jump_grey", seams.seam_mean}, {"in_chart_jump_grey", seams.in_chart_mean},
                     {"seam_edges", seams.seam_edges}, {"in_chart_edges", seams.in_chart_edges}};
  if (options.seam_levelling)
    report["seam_levelling"] = {{"unknowns", result.levelling.unknowns}, {"seam_points", result.levelling.seam_samples},
                                {"static_jump_before_grey", result.levelling.seam_jump_before},
                                {"static_jump_after_grey", result.levelling.seam_jump_after},
                                {"mean_abs_correction_grey", result.levelling.mean_abs_correction},
                                {"max_abs_correction_grey", result.levelling.max_abs_correction},
                                {"dynamic_jump_before_grey", result.dynamic_levelling.seam_jump_before},
                                {"dynamic_jump_after_grey", result.dynamic_levelling.seam_jump_after}};
  nlohmann::json corr = nlohmann::json::object();
  for (size_t k = 0; k < input.cameras.size(); ++k) {
    const ColourCorrection& c = result.corrections[k];
    corr[input.cameras[k].name] = {{"gain_bgr", {c.gain[0], c.gain[1], c.gain[2]}},
                                   {"offset_bgr", {c.offset[0], c.offset[1], c.offset[2]}}};
  }
  report["colour_correction"] = {{"cameras", corr}, {"points", result.correction_summary.points},
                                 {"rms_before_grey", result.correction_summary.rms_before},
                                 {"rms_after_grey", result.correction_summary.rms_after}};
  nlohmann::json timings(result.timings_s);
  timings["atlas"] = t_atlas;
  timings["write_outputs"] = t_write;

  if (render_cam >= 0) {
    t = Clock::now();
    const Camera& cam = rig.cameras[render_cam];
    const int cam_take = take_index(a.render);
    // Ceiling: the same atlas coloured from the held-out camera's own pixels.
    std::vector<cv::Vec3b> ceiling_static;
    std::map<int, std::vector<cv::Vec3b>> ceiling_dynamic;
    if (!a.no_reference) {
      TakeTexturingInput ci = input;
      ci.cameras = {cam};
      ci.take_camera = {cam_take};
      ci.silhouette = [&](int frame, int, const cv::Mat& image) { return silhouettes.Get(frame, cam_take, cam.name, image); };
      TakeTexturingOptions co = options;
      co.colour_correction = false;
      co.seam_levelling = false;
      TakeTexturingResult cr;
      DynamicFrameSink csink = [&](int frame, const std::vector<cv::Vec3b>& bgr, std::string*) {
        if (is_eval(frame_pos[frame])) ceiling_dynamic[frame] = bgr;
        return true;
      };
      if (!TextureTake(ci, co, csink, &cr, &error)) Fail(error);
      ceiling_static = ToBgr8(cr.static_bgr);
    }
    const cv::Mat ceiling_static_atlas = a.no_reference ? cv::Mat() : Paint(map, padding, ceiling_static);
    auto reader = TakeReader::Open(take, &error);
    if (!reader) Fail(error);
    MeanComparison textured, ceiling, baseline;
    const fs::path render_dir = out / ("render_" + a.render);
    fs::create_directories(render_dir);
    std::vector<cv::Mat> images;
    std::vector<CameraView> views;
    std::vector<ColourCorrection> identity(input.cameras.size());
    for (size_t i = 0; i < input.frames.size(); ++i) {
      if (!is_eval(i)) continue;
      const int frame = input.frames[i];
      if (reader->next_frame() != frame && !reader->Seek(frame, &error)) Fail(error);
      if (!reader->Read(&images, &error)) Fail(error.empty() ? "frame " + std::to_string(frame) + ": cannot read" : error);
      const cv::Mat& real = images[cam_take];
      const cv::Mat sil = silhouettes.Get(frame, cam_take, cam.name, real);
      const cv::Mat atlas_img = a.dynamic ? Paint(map, padding, eval_dynamic.at(frame)) : static_atlas;
      cv::Mat rendered, mask;
      RenderTextured(cam, input.V[i], input.F, atlas, atlas_img, &rendered, &mask);
      cv::Mat eval_mask = sil.empty() ? mask : (mask & (sil > 0));
      textured.Add(CompareInMask(rendered, real, eval_mask));
      cv::Mat ceiling_img;
      if (!a.no_reference) {
        const cv::Mat c_atlas = a.dynamic ? Paint(map, padding, ceiling_dynamic.at(frame)) : ceiling_static_atlas;
        cv::Mat m2;
        RenderTextured(cam, input.V[i], input.F, atlas, c_atlas, &ceiling_img, &m2);
        ceiling.Add(CompareInMask(ceiling_img, real, eval_mask));
        PrepareViews(input, frame, input.V[i], images, identity, options.threads, &views);
        const Eigen::MatrixX3d vc = BestCameraVertexColours(views, input.V[i].rows(), options.colour.weights);
        cv::Mat base_img, m3;
        RenderVertexColours(cam, input.V[i], input.F, vc, &base_img, &m3);
        baseline.Add(CompareInMask(base_img, real, eval_mask));
      }
      cv::Mat side;
      cv::hconcat(std::vector<cv::Mat>{rendered, real}, side);
      char name[32];
      std::snprintf(name, sizeof(name), "%06d.png", frame);
      if (!WriteImageAtomic((render_dir / name).string(), side, &error)) Fail(error);
    }
    nlohmann::json held = {{"camera", a.render}, {"textured", textured.Json()},
                           {"held_out", std::find(names.begin(), names.end(), a.render) == names.end()}};
    if (!a.no_reference) {
      held["ceiling"] = ceiling.Json();
      held["baseline"] = baseline.Json();
      held["below_ceiling_db"] = ceiling.Json()["psnr_db"].get<double>() - textured.Json()["psnr_db"].get<double>();
      held["above_baseline_db"] = textured.Json()["psnr_db"].get<double>() - baseline.Json()["psnr_db"].get<double>();
    }
    report["render"] = held;
    timings["render_evaluation"] = Seconds(t);
    spdlog::info("texture: {} PSNR {:.2f} dB SSIM {:.4f}{}", a.render, textured.Json()["psnr_db"].get<double>(),
                 textured.Json()["ssim"].get<double>(),
                 a.no_reference ? std::string()
                                : fmt::format(" (ceiling {:.2f} dB, baseline {:.2f} dB)",
                                              ceiling.Json()["psnr_db"].get<double>(), baseline.Json()["psnr_db"].get<double>()));
  }
  timings["command_total"] = Seconds(t0);
  report["timings_s"] = timings;
  const std::string rpath = (out / "report.json").string();
  if (video) video->release();
  if (!WriteFileAtomic(rpath, report.dump(2) + "\n", &error)) Fail(error);
}

// Usage first (exit 2), then the run into a staged --out that replaces the old one at the end.
void RunTexture(const TextureArgs& a) {
  if (a.mesh.empty() == a.mesh_seq.empty()) UsageError("give exactly one of --mesh-seq DIR or --mesh FILE --frame N");
  if (!a.mesh.empty() && a.frame < 0) UsageError("--mesh needs --frame N");
  if (a.static_mode && a.dynamic) UsageError("give --static or --dynamic, not both");
  if (int(a.correction_only) + int(!a.colour_frames.empty()) + int(!a.fuse.empty()) > 1)
    UsageError("give one of --correction-only, --colour-frames, --fuse");
  if (!a.fuse.empty() && a.corrections.empty() && !a.no_correction)
    UsageError("--fuse needs the chunks' --corrections (or --no-colour-correction)");
  if (!a.fuse.empty() && !a.render.empty()) UsageError("--fuse does not evaluate (--render): texture in one run");
  RefuseOutputOverInputs({"--out", a.out}, {{"--take", a.take},
                                            {"--rig", a.rig},
                                            {"--mesh-seq", a.mesh_seq},
                                            {"--mesh", a.mesh},
                                            {"--silhouettes", a.silhouettes == "auto" || a.silhouettes == "none" ? "" : a.silhouettes}});
  WriteOutputFolder(a.out, [&](const std::string& dir) { RunTextureInto(a, dir); });
  spdlog::info("texture: wrote {}", a.out);
}

}  // namespace

void RegisterTextureCommand(CLI::App& app) {
  auto a = std::make_shared<TextureArgs>();
  CLI::App* cmd = app.add_subcommand("texture", "Static and per-frame textures of a mesh sequence from a take");
  cmd->add_option("--take", a->take, "Take folder")->required();
  cmd->add_option("--rig", a->rig, "rig.yaml")->required();
  cmd->add_option("--mesh-seq", a->mesh_seq, "Folder of NNNNNN.ply meshes (NNNNNN = take frame)");
  cmd->add_option("--mesh", a->mesh, "One mesh (.ply, .obj, .off, .stl, .glb, .gltf): its own UVs when it has them (OBJ vt, PLY s,t / u,v / texture_u,texture_v, glTF TEXCOORD_0)");
  cmd->add_option("--frame", a->frame, "Take frame of --mesh")->check(CLI::Range(0, std::numeric_limits<int>::max()));
  cmd->add_option("--cameras", a->cameras, "Cameras that colour the texture (default: all)");
  cmd->add_flag("--static", a->static_mode, "One texture fused over all frames (default)");
  cmd->add_flag("--dynamic", a->dynamic, "Also one atlas per frame (same UVs): dynamic/atlas_NNNNNN.png and atlas.avi");
  cmd->add_option("--atlas-size", a->atlas_size, "Atlas side, texels")->capture_default_str()->check(CLI::Range(16, 16384));
  cmd->add_option("--method", a->method, "select (per-face view selection; measured 0.23 dB better on the held-out cam07 of the fixture, static) or blend (per-texel weighted blending)")
      ->capture_default_str();
  cmd->add_option("--silhouettes", a->silhouettes, "auto (clean plates), none, or a folder camNN/NNNNNN.png or camNN.avi (mvcap track --masks)")
      ->capture_default_str();
  cmd->add_flag("--fit-rig-to-videos", a->fit_rig,
                "Scale the intrinsics of a camera whose video was resampled after calibration (as mvcap track)");
  cmd->add_flag("--no-colour-correction", a->no_correction, "Skip the per-camera gain/offset correction");
  cmd->add_flag("--no-seam-levelling", a->no_seam_levelling,
                "Skip the global seam levelling (an additive correction per vertex and chart, Waechter et al. 2014)");
  cmd->add_option("--render", a->render, "Render the textured mesh into this rig camera and compare (PSNR, SSIM)");
  cmd->add_option("--render-every", a->render_every, "Evaluate every N-th frame")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_flag("--no-reference", a->no_reference, "With --render: skip the ceiling and baseline figures");
  cmd->add_flag("--no-frame-images", a->no_frame_images, "With --dynamic: only the video, no PNG per frame");
  cmd->add_option("--max-frames", a->max_frames, "Use only the first N meshes of --mesh-seq (0 = all)")->check(CLI::Range(0, std::numeric_limits<int>::max()));
  cmd->add_option("--threads", a->threads, "Worker threads")->capture_default_str()->check(CLI::Range(1, 1024));
  cmd->add_flag("--correction-only", a->correction_only,
                "Texturing in chunks: only estimate the colour correction (OUT/corrections.json)");
  cmd->add_option("--corrections", a->corrections, "A corrections.json of --correction-only: use it instead of estimating");
  cmd->add_option("--colour-frames", a->colour_frames,
                  "Texturing in chunks: colour only take frames START:END (END exclusive) into OUT/colours.bin");
  cmd->add_option("--fuse", a->fuse,
                  "Texturing in chunks: fuse the colours.bin of these folders (comma-separated, in frame order) "
                  "instead of reading frames; writes the outputs of one run");
  cmd->add_option("--out", a->out, "Output folder")->required();
  cmd->callback([a] { RunTexture(*a); });
}

}  // namespace mvcap
