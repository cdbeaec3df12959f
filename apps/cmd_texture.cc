// `mvcap texture`: static and per-frame textures of a mesh sequence (or one mesh) from a take's
// videos (texture/): atlas, visibility, blending or view selection, colour correction, robust
// fusion; writes .glb, OBJ + MTL + PNG, dynamic atlases and report.json; --render CAM measures a
// held-out view against the ceiling (the same atlas from CAM's own pixels) and the baseline
// (per-vertex colour from the best-facing camera).

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <regex>
#include <sstream>

#include "apps/cli_util.h"
#include "apps/commands.h"
#include "apps/log.h"
#include "apps/outputs.h"
#include "calibration/calibration_report.h"
#include "calibration/rig.h"
#include "capture/take.h"
#include "capture/take_reader.h"
#include "core/atomic_file.h"
#include "core/clock.h"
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
#include "texture/vertex_colours.h"
#include "tracking/background_model.h"
#include "tracking/rig_video_fit.h"
#include "tracking/silhouette.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

using Clock = SteadyClock;

struct TextureArgs {
  std::string take, rig, mesh_seq, mesh, cameras, out, render, method = "select";
  std::string silhouettes = "auto", silhouette_cache;
  int frame = -1, atlas_size = 2048, threads = 2, render_every = 5, max_frames = 0;
  bool static_mode = false, dynamic = false, no_correction = false, no_frame_images = false;
  bool no_reference = false, no_seam_levelling = false, vertex_colours = false;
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
  if (!ReadMeshWithUvs(path, atlas_size, atlas_size, &m, &in->uv_atlas, &in->has_uvs, &error))
    Fail(error);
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
    if (std::regex_match(name, m, std::regex(R"((\d+)\.(ply|obj|off|stl))")))
      files[std::stoi(m[1])] = e.path();
  }
  if (files.empty()) Fail(a.mesh_seq + ": no NNNNNN.ply meshes");
  for (const auto& [frame, path] : files) {
    if (a.max_frames > 0 && static_cast<int>(in.frames.size()) >= a.max_frames) break;
    TriMesh m;
    if (in.frames.empty())
      m = in.first = ReadFirstMesh(path.string(), a.atlas_size, &in);
    else if (!ReadMesh(path.string(), &m, &error))
      Fail(error);
    if (m.V.rows() != in.first.V.rows() || m.F != in.first.F)
      Fail(path.string() +
           ": not the same mesh as the sequence's first (vertex count or faces differ)");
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
  /// `cache_dir` (with "auto"; may be empty): extracted silhouettes are also kept there as
  /// camNN/NNNNNN.png and read back by later runs on the same take instead of extracting them
  /// again (PNG is lossless, so the texture does not change); `take.txt` names the take the
  /// folder belongs to, and a folder of another take is refused.
  SilhouetteSource(const std::string& spec, const Take& take, const std::string& take_dir,
                   const std::string& cache_dir)
      : spec_(spec), cache_dir_(spec == "auto" ? cache_dir : "") {
    if (!cache_dir_.empty()) OpenCache(take_dir);
    if (spec == "auto") {
      for (size_t c = 0; c < take.cameras.size(); ++c) {
        const cv::Mat plate = ReadBackground(take, c);
        if (plate.empty()) {
          extractors_.clear();
          spdlog::warn("texture: {}: no clean plate, weights use the mesh's coverage only",
                       take.cameras[c].name);
          break;
        }
        extractors_.push_back(
            std::make_unique<SilhouetteExtractor>(BackgroundFromPlate(plate), SilhouetteOptions()));
      }
    } else if (spec != "none" && !fs::is_directory(spec)) {
      Fail("--silhouettes " + spec +
           ": expected auto, none or a folder camNN/NNNNNN.png or camNN.avi");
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
      cv::Mat mask = ReadCached(frame, name, image.size());
      if (mask.empty()) {
        extractors_[c]->Extract(image, &mask);
        WriteCached(frame, name, mask);
      }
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
  /// Creates the cache folder with its take.txt, or checks that an existing one is this take's.
  void OpenCache(const std::string& take_dir) {
    const std::string take = fs::weakly_canonical(take_dir).string();
    const fs::path stamp = fs::path(cache_dir_) / "take.txt";
    std::string error;
    if (fs::exists(stamp)) {
      std::ifstream in(stamp);
      std::string recorded;
      std::getline(in, recorded);
      if (recorded != take)
        Fail("--silhouette-cache " + cache_dir_ + ": holds the silhouettes of " + recorded +
             ", not of " + take);
      return;
    }
    std::error_code ec;
    fs::create_directories(cache_dir_, ec);
    if (ec || !WriteFileAtomic(stamp.string(), take + "\n", &error))
      Fail("--silhouette-cache " + cache_dir_ + ": cannot write take.txt" +
           (error.empty() ? "" : ": " + error));
  }

  fs::path CachedPath(int frame, const std::string& name) const {
    char file[32];
    std::snprintf(file, sizeof(file), "%06d.png", frame);
    return fs::path(cache_dir_) / name / file;
  }

  /// The cached silhouette of camera `name` at `frame`, or an empty Mat when there is none.
  cv::Mat ReadCached(int frame, const std::string& name, const cv::Size& size) const {
    if (cache_dir_.empty()) return cv::Mat();
    const fs::path p = CachedPath(frame, name);
    if (!fs::exists(p)) return cv::Mat();
    cv::Mat m = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
    if (m.empty() || m.size() != size)
      Fail(p.string() + ": not a silhouette of the camera's image size");
    return m;
  }

  void WriteCached(int frame, const std::string& name, const cv::Mat& mask) const {
    if (cache_dir_.empty()) return;
    const fs::path p = CachedPath(frame, name);
    std::error_code ec;
    fs::create_directories(p.parent_path(), ec);
    std::string error;
    if (ec || !WriteImageAtomic(p.string(), mask, &error))
      Fail(p.string() + ": cannot write the cached silhouette" +
           (error.empty() ? "" : ": " + error));
  }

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
      if (decoded.size() != size)
        Fail(video.string() + ": masks are not of the camera's image size");
      if (decoded.channels() == 3)
        cv::cvtColor(decoded, grey, cv::COLOR_BGR2GRAY);
      else
        grey = decoded;
      cache_[{v.next++, c}] = grey > 127;
    }
    return cache_.at({frame, c});
  }

  struct MaskVideo {
    cv::VideoCapture capture;
    int next = 0;
  };
  std::string spec_, cache_dir_;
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
    return {{"psnr_db", n ? psnr / n : 0.0},
            {"ssim", n ? ssim / n : 0.0},
            {"mean_abs_grey", n ? grey / n : 0.0},
            {"frames", n}};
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

/// One `mvcap texture` run into a staging folder, in named steps: inputs (rig, take, meshes,
/// cameras), atlas, texturing (with the dynamic frames' outputs as they come), the chunk outputs
/// or the full outputs, and the held-out view's evaluation.
class TextureRun {
 public:
  TextureRun(const TextureArgs& a, const std::string& out_dir) : a_(a), out_(out_dir) {}

  void Run() {
    const auto t0 = Clock::now();
    ReadInputs();
    BuildAtlasAndMap();
    ReadChunkInputs();
    TextureTheTake();
    if (a_.correction_only || !a_.colour_frames.empty()) return WriteChunkOutputs();
    if (video_) video_->release();
    const cv::Mat static_atlas = Paint(map_, padding_, ToBgr8(result_.static_bgr));
    spdlog::info(
        "texture: {} frames, {} cameras, coverage {:.4f} of the seen surface ({:.4f} seen); {} "
        "({:.2f} s)",
        result_.frames, input_.cameras.size(), result_.coverage, result_.seen_fraction,
        result_.correction_summary.BriefReport(), result_.timings_s["total"]);
    if (options_.seam_levelling) spdlog::info("texture: {}", result_.levelling.BriefReport());
    const auto t = Clock::now();
    WriteTexturedMeshes(static_atlas);
    nlohmann::json report = Report(static_atlas);
    report["timings_s"]["write_outputs"] = Seconds(t);
    if (render_cam_ >= 0) EvaluateHeldOut(static_atlas, &report);
    report["timings_s"]["command_total"] = Seconds(t0);
    std::string error;
    if (!WriteFileAtomic((out_ / "report.json").string(), report.dump(2) + "\n", &error))
      Fail(error);
  }

 private:
  /// The rig (fitted to the videos when asked), the take, the options, the meshes and the
  /// cameras, each matched to the take's camera of the same name.
  void ReadInputs() {
    std::string error;
    rig_ = ReadRigOrFail(a_.rig);
    take_ = ReadTakeOrFail(a_.take, /*verify_frames=*/true);
    if (a_.fit_rig) {
      std::vector<std::string> notes;
      if (!FitRigToTake(take_, RigVideoFitOptions{}, &rig_, &notes, &error))
        Fail(a_.rig + ": " + error);
      for (const std::string& n : notes) spdlog::info("texture: rig fitted to the video: {}", n);
    }
    SetOptions();
    meshes_ = LoadMeshes(a_);
    names_ = SplitCommaList(a_.cameras);
    if (names_.empty())
      for (const Camera& c : rig_.cameras) names_.push_back(c.name);
    input_.take = &take_;
    input_.F = meshes_.first.F;
    input_.frames = meshes_.frames;
    input_.V = meshes_.V;
    for (const std::string& n : names_) {
      const int r = rig_.Find(n), t = TakeIndex(n);
      if (r < 0) Fail(a_.rig + ": no camera " + n);
      if (t < 0) Fail(a_.take + ": no camera " + n);
      input_.cameras.push_back(rig_.cameras[r]);
      input_.take_camera.push_back(t);
    }
    for (int f : input_.frames)
      if (f < 0 || f >= take_.frame_count)
        Fail("frame " + std::to_string(f) + ": not in the take (" +
             std::to_string(take_.frame_count) + " frames)");
    silhouettes_ =
        std::make_unique<SilhouetteSource>(a_.silhouettes, take_, a_.take, a_.silhouette_cache);
    input_.silhouette = [this](int frame, int k, const cv::Mat& image) {
      return silhouettes_->Get(frame, input_.take_camera[k], input_.cameras[k].name, image);
    };
    render_cam_ = a_.render.empty() ? -1 : rig_.Find(a_.render);
    if (!a_.render.empty() && (render_cam_ < 0 || TakeIndex(a_.render) < 0))
      Fail("--render " + a_.render + ": no such camera in the rig and the take");
    for (size_t i = 0; i < input_.frames.size(); ++i) frame_pos_[input_.frames[i]] = i;
  }

  void SetOptions() {
    if (!ParseColourMethod(a_.method, &options_.colour.method))
      Fail("--method " + a_.method + ": expected blend or select");
    options_.colour_correction = !a_.no_correction;
    options_.seam_levelling = !a_.no_seam_levelling;
    options_.dynamic = a_.dynamic;
    options_.threads = options_.colour.threads = std::max(1, a_.threads);
    options_.correction_only = a_.correction_only;
    if (!a_.colour_frames.empty())
      std::tie(options_.colour_first, options_.colour_end) = ParseColourFrames(a_.colour_frames);
  }

  int TakeIndex(const std::string& name) const {
    for (size_t c = 0; c < take_.cameras.size(); ++c)
      if (take_.cameras[c].name == name) return static_cast<int>(c);
    return -1;
  }

  bool IsEvaluated(int i) const { return i % std::max(1, a_.render_every) == 0; }

  /// The mesh's own UVs, or charts along the rig's camera directions (all cameras, so the atlas
  /// does not depend on which cameras colour it); its texel map and padding.
  void BuildAtlasAndMap() {
    const auto t = Clock::now();
    AtlasOptions atlas_options;
    atlas_options.size_texels = a_.atlas_size;
    if (meshes_.has_uvs) {
      atlas_ = meshes_.uv_atlas;
    } else {
      std::vector<Eigen::Vector3d> centres;
      for (const Camera& c : rig_.cameras) centres.push_back(c.CenterInWorld());
      const Eigen::Vector3d body = meshes_.first.V.colwise().mean().transpose();
      try {
        atlas_ =
            BuildAtlas(meshes_.first, ChartDirectionsFromCameras(centres, body), atlas_options);
      } catch (const std::invalid_argument& e) {
        Fail(e.what());
      }
    }
    atlas_summary_ = SummarizeAtlas(meshes_.first, atlas_);
    map_ = BuildTexelMap(atlas_, input_.F.rows());
    padding_ = BuildPaddingPlan(map_, atlas_options.padding_texels + 1.0);
    input_.map = &map_;
    input_.atlas = &atlas_;
    t_atlas_ = Seconds(t);
    spdlog::info("texture: atlas {}x{}: {} ({:.2f} s)", atlas_.width, atlas_.height,
                 atlas_summary_.BriefReport(), t_atlas_);
  }

  /// Texturing in chunks: the take's corrections and the chunks' colours (in take order).
  void ReadChunkInputs() {
    std::string error;
    if (!a_.corrections.empty()) {
      if (!ReadColourCorrections(a_.corrections, names_, &given_corrections_, &given_summary_,
                                 &error))
        Fail(error);
      options_.given_corrections = &given_corrections_;
    }
    for (const std::string& dir : SplitCommaList(a_.fuse)) {
      chunks_.emplace_back();
      if (!ReadFusionChunk((fs::path(dir) / "colours.bin").string(), map_.size(), &chunks_.back(),
                           &error))
        Fail(error);
    }
    if (!a_.fuse.empty()) options_.given_chunks = &chunks_;
  }

  void TextureTheTake() {
    std::string error;
    if (a_.dynamic) fs::create_directories(out_ / "dynamic");
    if (a_.vertex_colours) fs::create_directories(out_ / "vertex_colours");
    DynamicFrameSink sink = [this](int frame, const std::vector<cv::Vec3b>& bgr, std::string* err) {
      return WriteDynamicFrame(frame, bgr, err);
    };
    if (!TextureTake(input_, options_, sink, &result_, &error)) Fail(error);
    if (!a_.corrections.empty()) result_.correction_summary = given_summary_;
  }

  /// A dynamic frame: its atlas into the video (and a PNG), its vertex colours, and its colours
  /// kept when the held-out view evaluates that frame.
  bool WriteDynamicFrame(int frame, const std::vector<cv::Vec3b>& bgr, std::string* err) {
    const fs::path dyn_dir = out_ / "dynamic";
    const cv::Mat img = Paint(map_, padding_, bgr);
    if (!video_) {
      const double fps = take_.cameras[0].fps > 0 ? take_.cameras[0].fps : 25.0;
      video_ = std::make_unique<cv::VideoWriter>((dyn_dir / "atlas.avi").string(),
                                                 cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
                                                 img.size());
      if (!video_->isOpened()) {
        *err = (dyn_dir / "atlas.avi").string() + ": cannot open video writer";
        return false;
      }
    }
    video_->write(img);
    if (!a_.no_frame_images &&
        !WriteImageAtomic((dyn_dir / FrameName("atlas_", frame, ".png")).string(), img, err))
      return false;
    if (a_.vertex_colours && !WriteVertexColours(frame_pos_.at(frame), img, err)) return false;
    if (render_cam_ >= 0 && IsEvaluated(frame_pos_.at(frame))) eval_dynamic_[frame] = bgr;
    return true;
  }

  /// OUT/vertex_colours/NNNNNN.ply of input frame i, coloured from `atlas_image`.
  bool WriteVertexColours(int i, const cv::Mat& atlas_image, std::string* err) const {
    const std::vector<cv::Vec3b> colours =
        VertexColoursFromAtlas(input_.V[i].rows(), input_.F, atlas_, atlas_image);
    const fs::path path = out_ / "vertex_colours" / FrameName("", input_.frames[i], ".ply");
    return WriteVertexColourPly(path.string(), input_.V[i], input_.F, colours, err);
  }

  static std::string FrameName(const std::string& prefix, int frame, const std::string& ext) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d", frame);
    return prefix + name + ext;
  }

  /// --correction-only: OUT/corrections.json; --colour-frames: OUT/colours.bin.
  void WriteChunkOutputs() {
    std::string error;
    if (a_.correction_only) {
      if (!WriteColourCorrections((out_ / "corrections.json").string(), names_, result_.corrections,
                                  result_.correction_summary, &error))
        Fail(error);
      spdlog::info("texture: colour correction of {} cameras ({})", names_.size(),
                   result_.correction_summary.BriefReport());
      return;
    }
    if (!WriteFusionChunk((out_ / "colours.bin").string(), result_.chunk, &error)) Fail(error);
    spdlog::info("texture: colours of {} frames ({} texels) for the fusion ({:.2f} s)",
                 result_.chunk.frames.size(), map_.size(),
                 result_.timings_s["colour_texels"] + result_.timings_s["read_frames"]);
  }

  /// glb (with the motion when a sequence), OBJ + MTL + PNG of the static texture, and the
  /// static vertex colours of every frame unless the dynamic frames wrote theirs.
  void WriteTexturedMeshes(const cv::Mat& static_atlas) {
    std::string error;
    std::vector<Eigen::MatrixX3d> morph;
    std::vector<double> times;
    const double fps = take_.cameras[0].fps > 0 ? take_.cameras[0].fps : 25.0;
    if (input_.frames.size() > 1)
      for (size_t i = 0; i < input_.frames.size(); ++i)
        morph.push_back(input_.V[i]), times.push_back(input_.frames[i] / fps);
    if (!WriteTexturedGlb((out_ / "textured.glb").string(), input_.V[0], input_.F, atlas_,
                          static_atlas, morph, times, &error) ||
        !WriteTexturedObj((out_ / "textured.obj").string(), input_.V[0], input_.F, atlas_,
                          static_atlas, &error))
      Fail(error);
    if (a_.vertex_colours && !a_.dynamic)
      for (size_t i = 0; i < input_.frames.size(); ++i)
        if (!WriteVertexColours(i, static_atlas, &error)) Fail(error);
  }

  nlohmann::json Report(const cv::Mat& static_atlas) const {
    const SeamJumps seams = MeasureSeams(input_.F, atlas_, static_atlas);
    nlohmann::json report;
    report["format"] = "mvcap-texture-report";
    report["version"] = 1;
    report["mode"] = a_.dynamic ? "dynamic" : "static";
    report["method"] = ColourMethodName(options_.colour.method);
    report["frames"] = input_.frames.size();
    report["cameras"] = names_;
    report["atlas"] = {{"width", atlas_.width},
                       {"height", atlas_.height},
                       {"own_uvs", meshes_.has_uvs},
                       {"charts", atlas_summary_.num_charts},
                       {"fill", atlas_summary_.fill},
                       {"density_texels_per_m", atlas_summary_.mean_density_texels_per_m},
                       {"density_spread", atlas_summary_.density_spread},
                       {"worst_stretch", atlas_summary_.worst_stretch},
                       {"mean_stretch", atlas_summary_.mean_stretch},
                       {"mapped_texels", map_.size()}};
    report["coverage"] = result_.coverage;
    report["seen_fraction"] = result_.seen_fraction;
    report["seams"] = {{"seam_jump_grey", seams.seam_mean},
                       {"in_chart_jump_grey", seams.in_chart_mean},
                       {"seam_edges", seams.seam_edges},
                       {"in_chart_edges", seams.in_chart_edges}};
    if (options_.seam_levelling) report["seam_levelling"] = LevellingJson();
    nlohmann::json corr = nlohmann::json::object();
    for (size_t k = 0; k < input_.cameras.size(); ++k) {
      const ColourCorrection& c = result_.corrections[k];
      corr[input_.cameras[k].name] = {{"gain_bgr", {c.gain[0], c.gain[1], c.gain[2]}},
                                      {"offset_bgr", {c.offset[0], c.offset[1], c.offset[2]}}};
    }
    report["colour_correction"] = {{"cameras", corr},
                                   {"points", result_.correction_summary.points},
                                   {"rms_before_grey", result_.correction_summary.rms_before},
                                   {"rms_after_grey", result_.correction_summary.rms_after}};
    report["timings_s"] = nlohmann::json(result_.timings_s);
    report["timings_s"]["atlas"] = t_atlas_;
    return report;
  }

  nlohmann::json LevellingJson() const {
    const SeamLevellingSummary& s = result_.levelling;
    nlohmann::json j = {{"unknowns", s.unknowns},
                        {"seam_points", s.seam_samples},
                        {"static_jump_before_grey", s.seam_jump_before},
                        {"static_jump_after_grey", s.seam_jump_after},
                        {"mean_abs_correction_grey", s.mean_abs_correction},
                        {"max_abs_correction_grey", s.max_abs_correction}};
    if (a_.dynamic)
      j["dynamic_mean_jump_before_grey"] = result_.dynamic_levelling.seam_jump_before,
      j["dynamic_mean_jump_after_grey"] = result_.dynamic_levelling.seam_jump_after;
    return j;
  }

  /// Ceiling colours: the same atlas coloured from the held-out camera's own pixels, without
  /// colour correction or seam levelling (static, and the evaluated dynamic frames).
  void TextureFromHeldOutCamera(std::vector<cv::Vec3b>* ceiling_static,
                                std::map<int, std::vector<cv::Vec3b>>* ceiling_dynamic) {
    const Camera& cam = rig_.cameras[render_cam_];
    const int cam_take = TakeIndex(a_.render);
    TakeTexturingInput ci = input_;
    ci.cameras = {cam};
    ci.take_camera = {cam_take};
    ci.silhouette = [this, cam_take, &cam](int frame, int, const cv::Mat& image) {
      return silhouettes_->Get(frame, cam_take, cam.name, image);
    };
    TakeTexturingOptions co = options_;
    co.colour_correction = false;
    co.seam_levelling = false;
    TakeTexturingResult cr;
    DynamicFrameSink csink = [&](int frame, const std::vector<cv::Vec3b>& bgr, std::string*) {
      if (IsEvaluated(frame_pos_.at(frame))) (*ceiling_dynamic)[frame] = bgr;
      return true;
    };
    std::string error;
    if (!TextureTake(ci, co, csink, &cr, &error)) Fail(error);
    *ceiling_static = ToBgr8(cr.static_bgr);
  }

  /// --render CAM: every evaluated frame rendered into CAM (render | real into OUT/render_CAM/),
  /// PSNR and SSIM inside CAM's silhouette for the texture, the ceiling and the baseline.
  void EvaluateHeldOut(const cv::Mat& static_atlas, nlohmann::json* report) {
    const auto t = Clock::now();
    std::string error;
    const Camera& cam = rig_.cameras[render_cam_];
    const int cam_take = TakeIndex(a_.render);
    std::vector<cv::Vec3b> ceiling_static;
    std::map<int, std::vector<cv::Vec3b>> ceiling_dynamic;
    if (!a_.no_reference) TextureFromHeldOutCamera(&ceiling_static, &ceiling_dynamic);
    const cv::Mat ceiling_static_atlas =
        a_.no_reference ? cv::Mat() : Paint(map_, padding_, ceiling_static);
    auto reader = TakeReader::Open(take_, &error);
    if (!reader) Fail(error);
    MeanComparison textured, ceiling, baseline;
    const fs::path render_dir = out_ / ("render_" + a_.render);
    fs::create_directories(render_dir);
    std::vector<cv::Mat> images;
    for (size_t i = 0; i < input_.frames.size(); ++i) {
      if (!IsEvaluated(i)) continue;
      const int frame = input_.frames[i];
      if (reader->next_frame() != frame && !reader->Seek(frame, &error)) Fail(error);
      if (!reader->Read(&images, &error))
        Fail(error.empty() ? "frame " + std::to_string(frame) + ": cannot read" : error);
      const cv::Mat& real = images[cam_take];
      const cv::Mat sil = silhouettes_->Get(frame, cam_take, cam.name, real);
      const cv::Mat atlas_img =
          a_.dynamic ? Paint(map_, padding_, eval_dynamic_.at(frame)) : static_atlas;
      cv::Mat rendered, mask;
      RenderTextured(cam, input_.V[i], input_.F, atlas_, atlas_img, &rendered, &mask);
      const cv::Mat eval_mask = sil.empty() ? mask : (mask & (sil > 0));
      textured.Add(CompareInMask(rendered, real, eval_mask));
      if (!a_.no_reference) {
        const cv::Mat c_atlas =
            a_.dynamic ? Paint(map_, padding_, ceiling_dynamic.at(frame)) : ceiling_static_atlas;
        ceiling.Add(CompareInMask(RenderWithAtlas(cam, i, c_atlas), real, eval_mask));
        baseline.Add(CompareInMask(RenderBaseline(cam, i, frame, images), real, eval_mask));
      }
      cv::Mat side;
      cv::hconcat(std::vector<cv::Mat>{rendered, real}, side);
      if (!WriteImageAtomic((render_dir / FrameName("", frame, ".png")).string(), side, &error))
        Fail(error);
    }
    (*report)["render"] = HeldOutJson(textured, ceiling, baseline);
    (*report)["timings_s"]["render_evaluation"] = Seconds(t);
    spdlog::info("texture: {} PSNR {:.2f} dB SSIM {:.4f}{}", a_.render,
                 textured.Json()["psnr_db"].get<double>(), textured.Json()["ssim"].get<double>(),
                 a_.no_reference ? std::string()
                                 : fmt::format(" (ceiling {:.2f} dB, baseline {:.2f} dB)",
                                               ceiling.Json()["psnr_db"].get<double>(),
                                               baseline.Json()["psnr_db"].get<double>()));
  }

  cv::Mat RenderWithAtlas(const Camera& cam, int i, const cv::Mat& atlas_image) const {
    cv::Mat image, mask;
    RenderTextured(cam, input_.V[i], input_.F, atlas_, atlas_image, &image, &mask);
    return image;
  }

  /// The baseline: per-vertex colour from the single best-facing camera, no correction.
  cv::Mat RenderBaseline(const Camera& cam, int i, int frame,
                         const std::vector<cv::Mat>& images) const {
    std::vector<CameraView> views;
    const std::vector<ColourCorrection> identity(input_.cameras.size());
    PrepareViews(input_, frame, input_.V[i], images, identity, options_.threads, &views);
    const Eigen::MatrixX3d vc =
        BestCameraVertexColours(views, input_.V[i].rows(), options_.colour.weights);
    cv::Mat image, mask;
    RenderVertexColours(cam, input_.V[i], input_.F, vc, &image, &mask);
    return image;
  }

  nlohmann::json HeldOutJson(const MeanComparison& textured, const MeanComparison& ceiling,
                             const MeanComparison& baseline) const {
    nlohmann::json held = {
        {"camera", a_.render},
        {"textured", textured.Json()},
        {"held_out", std::find(names_.begin(), names_.end(), a_.render) == names_.end()}};
    if (a_.no_reference) return held;
    held["ceiling"] = ceiling.Json();
    held["baseline"] = baseline.Json();
    held["below_ceiling_db"] =
        ceiling.Json()["psnr_db"].get<double>() - textured.Json()["psnr_db"].get<double>();
    held["above_baseline_db"] =
        textured.Json()["psnr_db"].get<double>() - baseline.Json()["psnr_db"].get<double>();
    return held;
  }

  const TextureArgs& a_;
  const fs::path out_;
  Rig rig_;
  Take take_;
  TakeTexturingOptions options_;
  MeshInput meshes_;
  std::vector<std::string> names_;
  TakeTexturingInput input_;
  std::unique_ptr<SilhouetteSource> silhouettes_;
  int render_cam_ = -1;
  std::map<int, int> frame_pos_;  // take frame -> input frame position
  Atlas atlas_;
  AtlasSummary atlas_summary_;
  TexelMap map_;
  PaddingPlan padding_;
  double t_atlas_ = 0;
  std::vector<ColourCorrection> given_corrections_;
  ColourCorrectionSummary given_summary_;
  std::vector<FusionChunk> chunks_;
  std::unique_ptr<cv::VideoWriter> video_;
  std::map<int, std::vector<cv::Vec3b>> eval_dynamic_;
  TakeTexturingResult result_;
};

// Usage first (exit 2), then the run into a staged --out that replaces the old one at the end.
void RunTexture(const TextureArgs& a) {
  if (a.mesh.empty() == a.mesh_seq.empty())
    UsageError("give exactly one of --mesh-seq DIR or --mesh FILE --frame N");
  if (!a.mesh.empty() && a.frame < 0) UsageError("--mesh needs --frame N");
  if (a.static_mode && a.dynamic) UsageError("give --static or --dynamic, not both");
  if (int(a.correction_only) + int(!a.colour_frames.empty()) + int(!a.fuse.empty()) > 1)
    UsageError("give one of --correction-only, --colour-frames, --fuse");
  if (!a.fuse.empty() && a.corrections.empty() && !a.no_correction)
    UsageError("--fuse needs the chunks' --corrections (or --no-colour-correction)");
  if (!a.fuse.empty() && !a.render.empty())
    UsageError("--fuse does not evaluate (--render): texture in one run");
  if (!a.silhouette_cache.empty() && a.silhouettes != "auto")
    UsageError("--silhouette-cache keeps extracted silhouettes: it needs --silhouettes auto");
  RefuseOutputOverInputs(
      {"--out", a.out},
      {{"--take", a.take},
       {"--rig", a.rig},
       {"--mesh-seq", a.mesh_seq},
       {"--mesh", a.mesh},
       {"--silhouettes", a.silhouettes == "auto" || a.silhouettes == "none" ? "" : a.silhouettes},
       {"--silhouette-cache", a.silhouette_cache}});
  WriteOutputFolder(a.out, [&](const std::string& dir) { TextureRun(a, dir).Run(); });
  spdlog::info("texture: wrote {}", a.out);
}

}  // namespace

void RegisterTextureCommand(CLI::App& app) {
  auto a = std::make_shared<TextureArgs>();
  CLI::App* cmd =
      app.add_subcommand("texture", "Static and per-frame textures of a mesh sequence from a take");
  cmd->add_option("--take", a->take, "Take folder")->required();
  cmd->add_option("--rig", a->rig, "rig.yaml")->required();
  cmd->add_option("--mesh-seq", a->mesh_seq, "Folder of NNNNNN.ply meshes (NNNNNN = take frame)");
  cmd->add_option("--mesh", a->mesh,
                  "One mesh (.ply, .obj, .off, .stl, .glb, .gltf): its own UVs when it has them "
                  "(OBJ vt, PLY s,t / u,v / texture_u,texture_v, glTF TEXCOORD_0)");
  cmd->add_option("--frame", a->frame, "Take frame of --mesh")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  cmd->add_option("--cameras", a->cameras, "Cameras that colour the texture (default: all)");
  cmd->add_flag("--static", a->static_mode, "One texture fused over all frames (default)");
  cmd->add_flag("--dynamic", a->dynamic,
                "Also one atlas per frame (same UVs): dynamic/atlas_NNNNNN.png and atlas.avi");
  cmd->add_option("--atlas-size", a->atlas_size, "Atlas side, texels")
      ->capture_default_str()
      ->check(CLI::Range(16, 16384));
  cmd->add_option("--method", a->method,
                  "select (per-face view selection; measured 0.23 dB better on the held-out cam07 "
                  "of the fixture, static) or blend (per-texel weighted blending)")
      ->capture_default_str();
  cmd->add_option("--silhouettes", a->silhouettes,
                  "auto (clean plates), none, or a folder camNN/NNNNNN.png or camNN.avi (mvcap "
                  "track --masks)")
      ->capture_default_str();
  cmd->add_option("--silhouette-cache", a->silhouette_cache,
                  "With --silhouettes auto: keep the extracted silhouettes in this folder "
                  "(camNN/NNNNNN.png) and read them back in later runs on the same take");
  cmd->add_flag("--fit-rig-to-videos", a->fit_rig,
                "Scale the intrinsics of a camera whose video was resampled after calibration (as "
                "mvcap track)");
  cmd->add_flag("--no-colour-correction", a->no_correction,
                "Skip the per-camera gain/offset correction");
  cmd->add_flag("--no-seam-levelling", a->no_seam_levelling,
                "Skip the global seam levelling (an additive correction per vertex and chart, "
                "Waechter et al. 2014)");
  cmd->add_option("--render", a->render,
                  "Render the textured mesh into this rig camera and compare (PSNR, SSIM)");
  cmd->add_option("--render-every", a->render_every, "Evaluate every N-th frame")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--no-reference", a->no_reference,
                "With --render: skip the ceiling and baseline figures");
  cmd->add_flag("--vertex-colours", a->vertex_colours,
                "Also OUT/vertex_colours/NNNNNN.ply per frame: the frame's mesh with per-vertex "
                "colour from its "
                "dynamic atlas (--dynamic) or the static one");
  cmd->add_flag("--no-frame-images", a->no_frame_images,
                "With --dynamic: only the video, no PNG per frame");
  cmd->add_option("--max-frames", a->max_frames,
                  "Use only the first N meshes of --mesh-seq (0 = all)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  cmd->add_option("--threads", a->threads, "Worker threads")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  cmd->add_flag("--correction-only", a->correction_only,
                "Texturing in chunks: only estimate the colour correction (OUT/corrections.json)");
  cmd->add_option("--corrections", a->corrections,
                  "A corrections.json of --correction-only: use it instead of estimating");
  cmd->add_option("--colour-frames", a->colour_frames,
                  "Texturing in chunks: colour only take frames START:END (END exclusive) into "
                  "OUT/colours.bin");
  cmd->add_option("--fuse", a->fuse,
                  "Texturing in chunks: fuse the colours.bin of these folders (comma-separated, in "
                  "frame order) "
                  "instead of reading frames; writes the outputs of one run");
  cmd->add_option("--out", a->out, "Output folder")->required();
  cmd->callback([a] { RunTexture(*a); });
}

}  // namespace mvcap
