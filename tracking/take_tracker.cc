#include "tracking/take_tracker.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <stdexcept>

#include "capture/take_reader.h"
#include "deform/mesh_io.h"
#include "render/rasterizer.h"
#include "tracking/track_io.h"

namespace mvcap {
namespace {

enum class FrameRead { kFrame, kEnd, kError };

// The next frame of every camera into *images: kFrame, kEnd when the take is over, or kError
// with the reader's message in *error (when given).
FrameRead ReadNextFrame(TakeReader* reader, std::vector<cv::Mat>* images, std::string* error) {
  std::string err;
  if (reader->Read(images, &err)) return FrameRead::kFrame;
  if (err.empty()) return FrameRead::kEnd;
  if (error) *error = err;
  return FrameRead::kError;
}

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

std::string Frame6(int f) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%06d", f);
  return buf;
}

// Opens a lossless writer (FFV1 in AVI), falling back to MJPG.
bool OpenWriter(cv::VideoWriter* w, const std::string& path, double fps, cv::Size size,
                bool colour) {
  if (w->open(path, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), fps, size, colour)) return true;
  return w->open(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, size, colour);
}

template <typename Fn>
void ForCameras(int n, const Fn& fn) {
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) fn(i);
  }, n);
}

}  // namespace

SilhouetteOptions VideoSilhouetteOptions() {
  // The boundary refinement (refine_band_px, on by default) decides edges by luminance, which
  // 4:2:0 video keeps at full resolution: no extra erosion for the chroma bleed.
  return SilhouetteOptions();
}

void TakeTrackOptions::Check() const {
  silhouettes.Check();
  tracker.Check();
  stable.Check();
  hull.Check();
  hull_box.Check();
  if (adapt_shape) {
    if (shape_frames < 1) throw std::invalid_argument("TakeTrackOptions: shape_frames must be >= 1");
    if (shape_frame_step < 1)
      throw std::invalid_argument("TakeTrackOptions: shape_frame_step must be >= 1");
    shape.Check();
  }
  if (median_frames < 1) throw std::invalid_argument("TakeTrackOptions: median_frames must be >= 1");
  if (first_frame < 0) throw std::invalid_argument("TakeTrackOptions: first_frame must be >= 0");
}

bool BuildBackgrounds(const Take& take, int median_frames, std::vector<BackgroundModel>* models,
                      std::string* error) {
  const int nc = static_cast<int>(take.cameras.size());
  models->assign(nc, BackgroundModel());
  bool need_median = false;
  for (int c = 0; c < nc; ++c) {
    const cv::Mat plate = ReadBackground(take, c);
    if (!plate.empty()) {
      (*models)[c] = BackgroundFromPlate(plate);
    } else {
      need_median = true;
    }
  }
  if (!need_median) return true;
  auto reader = TakeReader::Open(take, error);
  if (!reader) return false;
  const int64_t n = std::max<int64_t>(1, take.frame_count);
  const int64_t step = std::max<int64_t>(1, n / median_frames);
  std::vector<std::vector<cv::Mat>> samples(nc);
  std::vector<cv::Mat> images;
  for (int64_t f = 0; f < n; ++f) {
    const FrameRead read = ReadNextFrame(reader.get(), &images, error);
    if (read == FrameRead::kError) return false;
    if (read == FrameRead::kEnd) break;
    if (f % step != 0) continue;
    for (int c = 0; c < nc; ++c)
      if ((*models)[c].empty() && !images[c].empty()) samples[c].push_back(images[c].clone());
  }
  for (int c = 0; c < nc; ++c) {
    if (!(*models)[c].empty()) continue;
    if (samples[c].empty()) {
      if (error) *error = take.cameras[c].name + ": no frames for a median background";
      return false;
    }
    (*models)[c] = BackgroundFromMedian(samples[c]);
  }
  return true;
}

bool TrackTake(const Take& take, const Rig& rig, const SkinnedMesh& template_body,
               const TakeTrackOptions& options, const std::string& out_dir, TrackReport* report_out,
               std::string* error) {
  options.Check();
  const auto t_start = Clock::now();
  // Cameras: fitted (by name) and held out (the rest of the take that the rig knows).
  std::vector<std::string> fit_names = options.cameras;
  if (fit_names.empty())
    for (const TakeCamera& tc : take.cameras)
      if (rig.Find(tc.name) >= 0) fit_names.push_back(tc.name);
  if (fit_names.empty()) {
    if (error) *error = take.dir + ": no camera of the take is in the rig";
    return false;
  }
  std::vector<int> fit_take, fit_rig, held_take, held_rig;
  for (const std::string& n : fit_names) {
    const int t = take.Find(n), r = rig.Find(n);
    if (t < 0 || r < 0) {
      if (error) *error = n + ": camera not in the " + (t < 0 ? "take" : "rig");
      return false;
    }
    if (rig.cameras[r].image_width != take.cameras[t].width ||
        rig.cameras[r].image_height != take.cameras[t].height) {
      if (error) *error = n + ": rig image size differs from the take's video size";
      return false;
    }
    fit_take.push_back(t), fit_rig.push_back(r);
  }
  if (options.measure_held_out)
    for (int t = 0; t < static_cast<int>(take.cameras.size()); ++t) {
      const int r = rig.Find(take.cameras[t].name);
      if (r < 0 || std::find(fit_take.begin(), fit_take.end(), t) != fit_take.end()) continue;
      if (rig.cameras[r].image_width != take.cameras[t].width ||
          rig.cameras[r].image_height != take.cameras[t].height)
        continue;
      held_take.push_back(t), held_rig.push_back(r);
    }
  std::error_code ec;
  fs::create_directories(fs::path(out_dir) / "template_mesh", ec);
  if (ec) {
    if (error) *error = out_dir + ": cannot create the output folder";
    return false;
  }
  std::vector<BackgroundModel> backgrounds;
  const auto t_bg0 = Clock::now();
  if (options.background == TakeTrackOptions::Background::kStable) {
    backgrounds.assign(take.cameras.size(), BackgroundModel());
    for (int t = 0; t < static_cast<int>(take.cameras.size()); ++t) {
      cv::Mat plate = ReadBackground(take, t);
      if (plate.empty() &&
          !StableBackgroundFromVideo(take.VideoPath(t), options.stable, &plate, error))
        return false;
      backgrounds[t] = BackgroundFromPlate(plate);
    }
  } else if (!BuildBackgrounds(take, options.median_frames, &backgrounds, error)) {
    return false;
  }
  const double background_s = Seconds(t_bg0, Clock::now());
  std::vector<int> all_take = fit_take;
  all_take.insert(all_take.end(), held_take.begin(), held_take.end());
  std::vector<std::unique_ptr<SilhouetteExtractor>> extractors(take.cameras.size());
  for (int t : all_take)
    extractors[t] = std::make_unique<SilhouetteExtractor>(backgrounds[t], options.silhouettes);

  std::vector<Camera> fit_cams;
  for (int r : fit_rig) fit_cams.push_back(rig.cameras[r]);
  std::optional<HullConsistency> hull;  // built on the first frame whose views agree

  auto reader = TakeReader::Open(take, error);
  if (!reader) return false;
  if (options.first_frame > 0 && !reader->Seek(options.first_frame, error)) return false;

  // Shape adaptation on the first frames (the reader is rewound afterwards).
  SkinnedMesh adapted_body;
  std::vector<std::string> shape_notes;
  double shape_s = 0;
  if (options.adapt_shape) {
    const auto t_shape0 = Clock::now();
    PoseTracker first(template_body, fit_cams, options.tracker);
    std::vector<std::vector<cv::Mat>> shape_masks;
    std::vector<Eigen::VectorXd> shape_poses;
    std::vector<cv::Mat> images;
    const int last = options.max_frames >= 0 ? options.first_frame + options.max_frames
                                             : std::numeric_limits<int>::max();
    for (int frame = options.first_frame;
         frame < last && static_cast<int>(shape_masks.size()) < options.shape_frames; ++frame) {
      const FrameRead read = ReadNextFrame(reader.get(), &images, error);
      if (read == FrameRead::kError) return false;
      if (read == FrameRead::kEnd) break;
      std::vector<cv::Mat> masks(fit_take.size());
      ForCameras(static_cast<int>(fit_take.size()), [&](int i) {
        const int t = fit_take[i];
        if (!images[t].empty()) extractors[t]->Extract(images[t], &masks[i]);
      });
      const TrackFrameSummary s = first.Track(masks);  // every frame, so the track holds
      if ((frame - options.first_frame) % options.shape_frame_step != 0) continue;
      if (!s.IsSolutionUsable()) continue;
      shape_masks.push_back(masks);
      shape_poses.push_back(first.params());
    }
    ShapeAdaptSummary summary;
    if (shape_masks.empty() || !AdaptShape(template_body, fit_cams, shape_masks, &shape_poses,
                                           options.shape, &summary, error)) {
      if (error && shape_masks.empty())
        *error = take.dir + ": shape adaptation: no usable frame at the start of the take";
      return false;
    }
    adapted_body = ApplyShape(template_body, summary.shape);
    shape_notes.push_back(summary.BriefReport());
    if (!WriteSkinnedMesh((fs::path(out_dir) / "template_adapted.ply").string(),
                          (fs::path(out_dir) / "template_adapted.json").string(), adapted_body,
                          error))
      return false;
    if (!reader->Seek(options.first_frame, error)) return false;
    shape_s = Seconds(t_shape0, Clock::now());
  }
  const SkinnedMesh& body = options.adapt_shape ? adapted_body : template_body;
  PoseTracker tracker(body, fit_cams, options.tracker);
  const double fps = take.cameras.empty() || !(take.cameras[0].fps > 0) ? 25.0 : take.cameras[0].fps;
  std::vector<cv::VideoWriter> overlays(all_take.size()), mask_writers(all_take.size());
  if (options.write_overlays) fs::create_directories(fs::path(out_dir) / "overlay", ec);
  if (options.write_masks) fs::create_directories(fs::path(out_dir) / "silhouettes", ec);

  TrackReport report;
  report.notes = shape_notes;
  for (int t : all_take) report.cameras.push_back(take.cameras[t].name);
  report.iou.assign(all_take.size(), {});
  std::vector<Eigen::MatrixX3d> joints;
  std::vector<Pose> poses;
  double t_decode = 0, t_sil = 0, t_fit = 0, t_iou = 0, t_write = 0;
  int reinit = 0;
  std::vector<cv::Mat> images;
  int frame = options.first_frame;
  for (;; ++frame) {
    if (options.max_frames >= 0 && frame - options.first_frame >= options.max_frames) break;
    const auto a = Clock::now();
    const FrameRead read = ReadNextFrame(reader.get(), &images, error);
    if (read == FrameRead::kError) return false;
    if (read == FrameRead::kEnd) break;
    const auto b = Clock::now();
    std::vector<cv::Mat> masks(take.cameras.size());
    ForCameras(static_cast<int>(all_take.size()), [&](int i) {
      const int t = all_take[i];
      if (images[t].empty()) return;  // missing frame: the tracker skips the camera
      extractors[t]->Extract(images[t], &masks[t]);
    });
    const auto c = Clock::now();
    std::vector<cv::Mat> fit_masks;
    for (int t : fit_take) fit_masks.push_back(masks[t]);
    if (options.hull_cut) {
      HullBox box;
      std::string why;
      if (!hull && FindHullBox(fit_cams, fit_masks, options.hull_box, frame, &box, &why)) {
        HullConsistencyOptions h = options.hull;
        h.keep = options.silhouettes;
        hull.emplace(fit_cams, box.box, h);
      }
      if (hull) {
        hull->Apply(&fit_masks);
        for (size_t i = 0; i < fit_take.size(); ++i) masks[fit_take[i]] = fit_masks[i];
      } else {
        report.notes.push_back(why + " (silhouettes not cut)");
      }
    }
    const TrackFrameSummary s = tracker.Track(fit_masks);
    const auto d = Clock::now();
    if (s.termination == "reinitialized") ++reinit;
    for (const std::string& note : s.skipped)
      report.notes.push_back("frame " + std::to_string(frame) + ": " + note);
    if (s.termination != "tracked")
      report.notes.push_back("frame " + std::to_string(frame) + ": " + s.termination);
    const Eigen::MatrixX3d V = tracker.Vertices();
    for (size_t i = 0; i < fit_take.size(); ++i) report.iou[i].push_back(s.iou[i]);
    std::vector<cv::Mat> model_masks(all_take.size());
    for (size_t i = 0; i < held_take.size(); ++i) {
      const int t = held_take[i];
      report.iou[fit_take.size() + i].push_back(
          SilhouetteIoU(rig.cameras[held_rig[i]], V, body.mesh.F, masks[t]));
    }
    const auto e = Clock::now();
    report.frames.push_back(frame);
    joints.push_back(tracker.Joints());
    poses.push_back(tracker.pose());
    if (options.write_meshes) {
      TriMesh m{V, body.mesh.F};
      const std::string path =
          (fs::path(out_dir) / "template_mesh" / (Frame6(frame) + ".ply")).string();
      if (!WriteMesh(path, m, error)) return false;
    }
    if (options.write_overlays || options.write_masks) {
      for (size_t i = 0; i < all_take.size(); ++i) {
        const int t = all_take[i];
        if (images[t].empty()) continue;
        const Camera& cam = rig.cameras[i < fit_rig.size() ? fit_rig[i] : held_rig[i - fit_rig.size()]];
        const cv::Size size(images[t].cols, images[t].rows);
        if (options.write_overlays) {
          if (!overlays[i].isOpened() &&
              !OpenWriter(&overlays[i],
                          (fs::path(out_dir) / "overlay" / (take.cameras[t].name + ".avi")).string(),
                          fps, size, true)) {
            if (error) *error = take.cameras[t].name + ": cannot open the overlay video";
            return false;
          }
          cv::Mat model;
          RasterizeSilhouette(cam, V, body.mesh.F, RasterOptions(), &model);
          cv::Mat img = images[t].clone();
          if (!masks[t].empty()) img = DrawOutline(img, masks[t], cv::Scalar(255, 255, 0));
          overlays[i].write(DrawOutline(img, model, cv::Scalar(0, 0, 255)));
        }
        if (options.write_masks && !masks[t].empty()) {
          if (!mask_writers[i].isOpened() &&
              !OpenWriter(&mask_writers[i],
                          (fs::path(out_dir) / "silhouettes" / (take.cameras[t].name + ".avi")).string(),
                          fps, size, false)) {
            if (error) *error = take.cameras[t].name + ": cannot open the mask video";
            return false;
          }
          mask_writers[i].write(masks[t]);
        }
      }
    }
    const auto g = Clock::now();
    t_decode += Seconds(a, b);
    t_sil += Seconds(b, c);
    t_fit += s.silhouette_seconds + s.fit_seconds;
    t_iou += s.iou_seconds + Seconds(d, e);
    t_write += Seconds(e, g);
  }
  for (auto& w : overlays) w.release();
  for (auto& w : mask_writers) w.release();
  if (report.frames.empty()) {
    if (error) *error = take.dir + ": no frame could be read";
    return false;
  }
  const std::string jpath = (fs::path(out_dir) / "joints.csv").string();
  if (!WriteJointsCsv(jpath, report.frames, joints, body.skeleton.names, error)) return false;
  if (!WriteBvh((fs::path(out_dir) / "motion.bvh").string(), body.skeleton, poses, 1.0 / fps,
                error))
    return false;
  const double n = static_cast<double>(report.frames.size());
  report.timings_s["background"] = background_s;
  if (options.adapt_shape) report.timings_s["shape"] = shape_s;
  report.timings_s["decode"] = t_decode;
  report.timings_s["silhouettes"] = t_sil;
  report.timings_s["fit"] = t_fit;
  report.timings_s["iou"] = t_iou;
  report.timings_s["write"] = t_write;
  report.timings_s["total"] = Seconds(t_start, Clock::now());
  // Frames per second of the capture-to-pose path: silhouettes + fit (IoU measurement, decode
  // and output writing are reported separately).
  report.fps = n / std::max(1e-9, t_sil + t_fit);
  report.timeline_fps = fps;
  report.extra["fps_with_iou"] = n / std::max(1e-9, t_sil + t_fit + t_iou);
  report.extra["reinitializations"] = reinit;
  report.extra["fitted_cameras"] = static_cast<double>(fit_take.size());
  if (!WriteTrackReport((fs::path(out_dir) / "report.json").string(), report, error)) return false;
  if (report_out) *report_out = std::move(report);
  return true;
}

bool ExtractTakeSilhouettes(const Take& take, const SilhouetteOptions& options, int median_frames,
                            const std::string& out_dir, std::vector<SilhouetteTakeStats>* stats_out,
                            std::string* error) {
  options.Check();
  std::vector<BackgroundModel> backgrounds;
  if (!BuildBackgrounds(take, median_frames, &backgrounds, error)) return false;
  const int nc = static_cast<int>(take.cameras.size());
  std::vector<std::unique_ptr<SilhouetteExtractor>> ex(nc);
  std::vector<SilhouetteTakeStats> stats(nc);
  for (int c = 0; c < nc; ++c) {
    ex[c] = std::make_unique<SilhouetteExtractor>(backgrounds[c], options);
    stats[c].camera = take.cameras[c].name;
    stats[c].background = backgrounds[c].source;
  }
  std::error_code ec;
  const fs::path dir = fs::path(out_dir) / "silhouettes";
  fs::create_directories(dir, ec);
  if (ec) {
    if (error) *error = out_dir + ": cannot create the output folder";
    return false;
  }
  auto reader = TakeReader::Open(take, error);
  if (!reader) return false;
  std::vector<cv::VideoWriter> writers(nc);
  std::vector<cv::Mat> images;
  for (;;) {
    const FrameRead read = ReadNextFrame(reader.get(), &images, error);
    if (read == FrameRead::kError) return false;
    if (read == FrameRead::kEnd) break;
    std::vector<cv::Mat> masks(nc);
    std::vector<SilhouetteStats> fs_stats(nc);
    std::vector<int> ok(nc, 0);
    ForCameras(nc, [&](int c) {
      if (!images[c].empty()) ok[c] = ex[c]->Extract(images[c], &masks[c], &fs_stats[c]);
    });
    for (int c = 0; c < nc; ++c) {
      if (images[c].empty()) continue;
      SilhouetteTakeStats& s = stats[c];
      ++s.frames;
      s.empty_frames += !ok[c];
      s.mean_noise_sigma += fs_stats[c].noise_sigma;
      s.mean_threshold += fs_stats[c].chroma_threshold;
      s.mean_silhouette_px += fs_stats[c].silhouette_px;
      s.mean_components += fs_stats[c].num_components;
      if (!writers[c].isOpened() &&
          !OpenWriter(&writers[c], (dir / (take.cameras[c].name + ".avi")).string(),
                      take.cameras[c].fps > 0 ? take.cameras[c].fps : 25.0, masks[c].size(),
                      false)) {
        if (error) *error = take.cameras[c].name + ": cannot open the mask video";
        return false;
      }
      writers[c].write(masks[c]);
    }
  }
  for (auto& w : writers) w.release();
  nlohmann::json j;
  j["format"] = "mvcap-silhouette-stats";
  j["version"] = 1;
  for (SilhouetteTakeStats& s : stats) {
    if (s.frames > 0) {
      s.mean_noise_sigma /= s.frames;
      s.mean_threshold /= s.frames;
      s.mean_silhouette_px /= s.frames;
      s.mean_components /= s.frames;
    }
    j["cameras"].push_back({{"camera", s.camera}, {"background", s.background},
                            {"frames", s.frames}, {"empty_frames", s.empty_frames},
                            {"mean_noise_sigma", s.mean_noise_sigma},
                            {"mean_chroma_threshold", s.mean_threshold},
                            {"mean_silhouette_px", s.mean_silhouette_px},
                            {"mean_components", s.mean_components}});
  }
  const std::string path = (dir / "stats.json").string();
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream f(tmp);
    f << j.dump(2) << "\n";
    if (!f) {
      if (error) *error = path + ": write failed";
      return false;
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    if (error) *error = path + ": cannot rename into place";
    return false;
  }
  if (stats_out) *stats_out = std::move(stats);
  return true;
}

}  // namespace mvcap
