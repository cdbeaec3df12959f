#include "tracking/take_tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <queue>
#include <stdexcept>

#include "capture/take_reader.h"
#include "core/atomic_file.h"
#include "core/clock.h"
#include "deform/mesh_io.h"
#include "render/rasterizer.h"
#include "tracking/multi_view_silhouettes.h"
#include "tracking/track_io.h"
#include "tracking/tracker_state_io.h"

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
using Clock = SteadyClock;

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

}  // namespace

bool TakeCamerasInRig(const Take& take, const Rig& rig, std::vector<Camera>* cameras,
                      std::string* error) {
  cameras->clear();
  for (const TakeCamera& tc : take.cameras) {
    const int r = rig.Find(tc.name);
    if (r < 0 || rig.cameras[r].image_width != tc.width ||
        rig.cameras[r].image_height != tc.height) {
      if (error)
        *error = tc.name + (r < 0 ? ": camera not in the rig"
                                  : ": rig image size differs from the take's video size");
      return false;
    }
    cameras->push_back(rig.cameras[r]);
  }
  return true;
}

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
    if (shape_frames < 1)
      throw std::invalid_argument("TakeTrackOptions: shape_frames must be >= 1");
    if (shape_frame_step < 1)
      throw std::invalid_argument("TakeTrackOptions: shape_frame_step must be >= 1");
    shape.Check();
    if (refine_surface) surface.Check();
  }
  if (median_frames < 1)
    throw std::invalid_argument("TakeTrackOptions: median_frames must be >= 1");
  if (first_frame < 0) throw std::invalid_argument("TakeTrackOptions: first_frame must be >= 0");
  if (!(suspect_iou_drop >= 0 && suspect_iou_drop <= 1))
    throw std::invalid_argument("TakeTrackOptions: suspect_iou_drop must be in [0, 1]");
  if (initial_backward_frames < 0)
    throw std::invalid_argument("TakeTrackOptions: initial_backward_frames must be >= 0");
  if (arm_refit_lookback < 0)
    throw std::invalid_argument("TakeTrackOptions: arm_refit_lookback must be >= 0");
  if (initial_state && adapt_shape)
    throw std::invalid_argument("TakeTrackOptions: initial_state needs adapt_shape off");
  if (!initial_state && !earlier_confidences.empty())
    throw std::invalid_argument("TakeTrackOptions: earlier_confidences need an initial_state");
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

namespace {

// The take's cameras the tracker fits (by options.cameras, else every rig camera of the take) and
// those it only measures (held out): take and rig indices, fitted ones first.
struct CameraSelection {
  std::vector<int> fit_take, fit_rig, held_take, held_rig;
  std::vector<int> AllTake() const {
    std::vector<int> all = fit_take;
    all.insert(all.end(), held_take.begin(), held_take.end());
    return all;
  }
  int RigIndex(size_t selected) const {
    return selected < fit_rig.size() ? fit_rig[selected] : held_rig[selected - fit_rig.size()];
  }
};

bool SelectCameras(const Take& take, const Rig& rig, const TakeTrackOptions& options,
                   CameraSelection* sel, std::string* error) {
  std::vector<std::string> fit_names = options.cameras;
  if (fit_names.empty())
    for (const TakeCamera& tc : take.cameras)
      if (rig.Find(tc.name) >= 0) fit_names.push_back(tc.name);
  if (fit_names.empty()) {
    if (error) *error = take.dir + ": no camera of the take is in the rig";
    return false;
  }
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
    sel->fit_take.push_back(t), sel->fit_rig.push_back(r);
  }
  if (!options.measure_held_out) return true;
  for (int t = 0; t < static_cast<int>(take.cameras.size()); ++t) {
    const int r = rig.Find(take.cameras[t].name);
    if (r < 0 || std::find(sel->fit_take.begin(), sel->fit_take.end(), t) != sel->fit_take.end())
      continue;
    if (rig.cameras[r].image_width != take.cameras[t].width ||
        rig.cameras[r].image_height != take.cameras[t].height)
      continue;
    sel->held_take.push_back(t), sel->held_rig.push_back(r);
  }
  return true;
}

// One background model per take camera (clean plate, else the median or the stable run).
bool MakeBackgrounds(const Take& take, const TakeTrackOptions& options,
                     std::vector<BackgroundModel>* backgrounds, std::string* error) {
  if (options.background != TakeTrackOptions::Background::kStable)
    return BuildBackgrounds(take, options.median_frames, backgrounds, error);
  backgrounds->assign(take.cameras.size(), BackgroundModel());
  for (int t = 0; t < static_cast<int>(take.cameras.size()); ++t) {
    cv::Mat plate = ReadBackground(take, t);
    if (plate.empty() &&
        !StableBackgroundFromVideo(take.VideoPath(t), options.stable, &plate, error))
      return false;
    (*backgrounds)[t] = BackgroundFromPlate(plate);
  }
  return true;
}

std::vector<uchar> EncodeMask(const cv::Mat& mask) {
  std::vector<uchar> png;
  if (!mask.empty()) cv::imencode(".png", mask, png);
  return png;
}
cv::Mat DecodeMask(const std::vector<uchar>& png) {
  return png.empty() ? cv::Mat() : cv::imdecode(png, cv::IMREAD_GRAYSCALE);
}

// One frame of the track, kept until the outputs are written: its pose, what the tracker said,
// the held-out IoUs and the silhouettes (PNG in memory: fitted cameras, then held out; empty =
// no mask), which the backward pass and the mask videos reuse.
struct TrackedFrame {
  int frame = 0;
  Eigen::VectorXd params;
  TrackFrameSummary summary;
  std::vector<double> held_iou;
  std::vector<std::vector<uchar>> masks_png;
  bool backward = false;  ///< the backward pass's fit replaced the forward one

  // The weakest fitted camera's IoU (NaN when none was measured).
  double Confidence() const {
    double lo = std::numeric_limits<double>::quiet_NaN();
    for (double v : summary.iou)
      if (std::isfinite(v) && !(v >= lo)) lo = v;
    return lo;
  }
  std::vector<cv::Mat> FitMasks(size_t fit_count) const {
    std::vector<cv::Mat> masks;
    for (size_t i = 0; i < fit_count; ++i) masks.push_back(DecodeMask(masks_png[i]));
    return masks;
  }
};

// What the stages of the track share.
struct TrackContext {
  const Take& take;
  const Rig& rig;
  const TakeTrackOptions& options;
  CameraSelection sel;
  std::vector<Camera> fit_cams;
  std::unique_ptr<MultiViewSilhouettes> silhouettes;  // the cameras of sel.AllTake(), in order
  std::optional<HullConsistency> hull;                // built on the first frame whose views agree
  Eigen::AlignedBox3d hull_box;  // its box and the frame that found it (-1: none yet)
  int hull_frame = -1;
  std::vector<std::string> notes;
  std::optional<TrackContinuation> saved_state;  // after options.save_state_after_frame
};

// OUT/hull_box.json of a hull_cut track: the box and the frame that found it, doubles written
// to round-trip exactly, or {"found": false}.
bool WriteHullBoxUsed(const TrackContext& ctx, const std::string& path, std::string* error) {
  nlohmann::json j = {{"format", "mvcap-hull-box"}, {"found", ctx.hull_frame >= 0}};
  if (ctx.hull_frame >= 0) {
    const Eigen::Vector3d lo = ctx.hull_box.min(), hi = ctx.hull_box.max();
    j["frame"] = ctx.hull_frame;
    j["min_m"] = {lo.x(), lo.y(), lo.z()};
    j["max_m"] = {hi.x(), hi.y(), hi.z()};
  }
  std::string ignored;
  return WriteFileAtomic(path, j.dump(2) + "\n", error ? error : &ignored);
}

// The silhouettes of one frameset for every selected camera (take order), cut to the other
// views' hull when options.hull_cut; `fit_masks` gets the fitted cameras' masks.
void FrameSilhouettes(TrackContext* ctx, int frame, const std::vector<cv::Mat>& images,
                      std::vector<cv::Mat>* masks, std::vector<cv::Mat>* fit_masks) {
  const std::vector<int> all_take = ctx->sel.AllTake();
  masks->assign(ctx->take.cameras.size(), cv::Mat());
  std::vector<cv::Mat> selected_images, selected_masks;
  for (int t : all_take) selected_images.push_back(images[t]);
  ctx->silhouettes->Extract(selected_images, &selected_masks);
  for (size_t i = 0; i < all_take.size(); ++i) (*masks)[all_take[i]] = selected_masks[i];
  fit_masks->clear();
  for (int t : ctx->sel.fit_take) fit_masks->push_back((*masks)[t]);
  if (!ctx->options.hull_cut) return;
  if (!ctx->hull) {
    HullBox box;
    std::string why;
    if (ctx->options.given_hull_box) {
      box.box = *ctx->options.given_hull_box;
      ctx->hull_frame = ctx->options.given_hull_box_frame;
    } else if (FindHullBox(ctx->fit_cams, *fit_masks, ctx->options.hull_box, frame, &box, &why)) {
      ctx->hull_frame = frame;
    } else {
      ctx->notes.push_back(why + " (silhouettes not cut)");
      return;
    }
    ctx->hull_box = box.box;
    HullConsistencyOptions h = ctx->options.hull;
    h.keep = ctx->options.silhouettes;
    ctx->hull.emplace(ctx->fit_cams, box.box, h);
  }
  ctx->hull->Apply(fit_masks);
  for (size_t i = 0; i < ctx->sel.fit_take.size(); ++i)
    (*masks)[ctx->sel.fit_take[i]] = (*fit_masks)[i];
}

// The adapted body's surface fitted to the shape frames' silhouettes, the poses re-fitted
// between the fits (options.surface.pose_rounds).
bool RefineAdaptedSurface(TrackContext& ctx, const std::vector<std::vector<cv::Mat>>& masks,
                          std::vector<Eigen::VectorXd>* params, SkinnedMesh* body,
                          std::string* error) {
  SkinnedMesh refined;
  SurfaceRefineSummary summary;
  if (!RefineSurfaceAndPoses(*body, ctx.fit_cams, masks, ctx.options.tracker, params,
                             ctx.options.surface, &refined, &summary, error))
    return false;
  *body = std::move(refined);
  const int fits = ctx.options.surface.pose_rounds;
  ctx.notes.push_back(summary.BriefReport() + (fits > 1 ? " (the last of " + std::to_string(fits) +
                                                              " fits, the poses re-fitted between)"
                                                        : ""));
  return true;
}

// Shape adaptation on the first frames (options.shape_frames, shape_frame_step apart): tracks
// them with the template, AdaptShape, writes template_adapted.ply/.json; the reader is rewound.
bool AdaptShapeOnFirstFrames(TrackContext* ctx, TakeReader* reader,
                             const SkinnedMesh& template_body, const std::string& out_dir,
                             SkinnedMesh* adapted, Eigen::VectorXd* first_pose,
                             std::string* error) {
  const TakeTrackOptions& options = ctx->options;
  PoseTracker first(template_body, ctx->fit_cams, options.tracker);
  std::vector<std::vector<cv::Mat>> shape_masks;
  std::vector<Eigen::VectorXd> shape_poses;
  std::vector<cv::Mat> images, masks, fit_masks;
  bool first_frame_used = false;
  const int last = options.max_frames >= 0 ? options.first_frame + options.max_frames
                                           : std::numeric_limits<int>::max();
  for (int frame = options.first_frame;
       frame < last && static_cast<int>(shape_masks.size()) < options.shape_frames; ++frame) {
    const FrameRead read = ReadNextFrame(reader, &images, error);
    if (read == FrameRead::kError) return false;
    if (read == FrameRead::kEnd) break;
    FrameSilhouettes(ctx, frame, images, &masks, &fit_masks);
    const TrackFrameSummary s = first.Track(fit_masks);  // every frame, so the track holds
    if ((frame - options.first_frame) % options.shape_frame_step != 0) continue;
    if (!s.IsSolutionUsable()) continue;
    if (shape_masks.empty()) first_frame_used = frame == options.first_frame;
    shape_masks.push_back(fit_masks);
    shape_poses.push_back(first.params());
  }
  if (shape_masks.empty()) {
    if (error)
      *error = ctx->take.dir + ": shape adaptation: no usable frame at the start of the take";
    return false;
  }
  ShapeAdaptSummary summary;
  if (!AdaptShape(template_body, ctx->fit_cams, shape_masks, &shape_poses, options.shape, &summary,
                  error))
    return false;
  *adapted = ApplyShape(template_body, summary.shape);
  ctx->notes.push_back(summary.BriefReport());
  if (options.refine_surface &&
      !RefineAdaptedSurface(*ctx, shape_masks, &shape_poses, adapted, error))
    return false;
  if (first_frame_used) *first_pose = shape_poses.front();
  // The body tracked is the body written: template_adapted.ply holds float32 coordinates, and a
  // run continuing this track (the next chunk of a take) reads its body from there.
  adapted->mesh.V = adapted->mesh.V.cast<float>().cast<double>();
  if (!WriteSkinnedMesh((fs::path(out_dir) / "template_adapted.ply").string(),
                        (fs::path(out_dir) / "template_adapted.json").string(), *adapted, error))
    return false;
  return reader->Seek(options.first_frame, error);
}

// Held-out IoUs of the tracker's current pose against the held-out cameras' masks.
std::vector<double> HeldOutIoU(const TrackContext& ctx, const PoseTracker& tracker,
                               const std::vector<cv::Mat>& held_masks) {
  const Eigen::MatrixX3d V = tracker.Vertices();
  std::vector<double> iou;
  for (size_t i = 0; i < ctx.sel.held_take.size(); ++i)
    iou.push_back(SilhouetteIoU(ctx.rig.cameras[ctx.sel.held_rig[i]], V, tracker.body().mesh.F,
                                held_masks[i]));
  return iou;
}

struct PassTimes {
  double decode = 0, silhouettes = 0, fit = 0, iou = 0, recovery = 0;
};

// What a run continuing after the last of `frames` needs: the tracker's state now and the
// forward-pass confidences of every frame tracked so far, the earlier runs' included.
TrackContinuation Continuation(const TrackContext& ctx, const PoseTracker& tracker,
                               const std::vector<TrackedFrame>& frames) {
  TrackContinuation c;
  c.frame = frames.back().frame;
  c.state = tracker.State();
  c.confidences = ctx.options.earlier_confidences;
  for (const TrackedFrame& f : frames) c.confidences.push_back(f.Confidence());
  return c;
}

// The forward pass over the take: silhouettes and a fit per frame, kept in *frames.
bool TrackForward(TrackContext* ctx, TakeReader* reader, PoseTracker* tracker,
                  std::vector<TrackedFrame>* frames, PassTimes* times, std::string* error) {
  const TakeTrackOptions& options = ctx->options;
  const std::vector<int> all_take = ctx->sel.AllTake();
  std::vector<cv::Mat> images, masks, fit_masks;
  for (int frame = options.first_frame;; ++frame) {
    if (options.max_frames >= 0 && frame - options.first_frame >= options.max_frames) break;
    const auto a = Clock::now();
    const FrameRead read = ReadNextFrame(reader, &images, error);
    if (read == FrameRead::kError) return false;
    if (read == FrameRead::kEnd) break;
    const auto b = Clock::now();
    FrameSilhouettes(ctx, frame, images, &masks, &fit_masks);
    const auto c = Clock::now();
    TrackedFrame tf;
    tf.frame = frame;
    tf.summary = tracker->Track(fit_masks);
    tf.params = tracker->params();
    const auto d = Clock::now();
    std::vector<cv::Mat> held_masks;
    for (int t : ctx->sel.held_take) held_masks.push_back(masks[t]);
    tf.held_iou = HeldOutIoU(*ctx, *tracker, held_masks);
    for (int t : all_take) tf.masks_png.push_back(EncodeMask(masks[t]));
    times->decode += Seconds(a, b);
    times->silhouettes += Seconds(b, c);
    times->fit += tf.summary.silhouette_seconds + tf.summary.fit_seconds;
    times->iou += tf.summary.iou_seconds - tf.summary.recovery_seconds + Seconds(d, Clock::now());
    times->recovery += tf.summary.recovery_seconds;
    frames->push_back(std::move(tf));
    if (frame == options.save_state_after_frame)
      ctx->saved_state = Continuation(*ctx, *tracker, *frames);
  }
  return true;
}

// The median of a growing set of numbers, kept in two heaps (the lower half a max-heap, the upper
// half a min-heap); Median() of an empty set is NaN.
class RunningMedian {
 public:
  void Add(double v) {
    if (lower_.empty() || v <= lower_.top())
      lower_.push(v);
    else
      upper_.push(v);
    if (lower_.size() > upper_.size() + 1) {
      upper_.push(lower_.top());
      lower_.pop();
    }
    if (upper_.size() > lower_.size()) {
      lower_.push(upper_.top());
      upper_.pop();
    }
  }
  /// The upper median for an even count (as nth_element at size / 2 gives).
  double Median() const {
    if (lower_.empty()) return std::numeric_limits<double>::quiet_NaN();
    return lower_.size() == upper_.size() ? upper_.top() : lower_.top();
  }

 private:
  std::priority_queue<double> lower_;
  std::priority_queue<double, std::vector<double>, std::greater<double>> upper_;
};

// Frames the backward pass re-tracks: the first `initial` frames (the take's initialization has
// no earlier frame to check it against), re-initialized or recovered ones, those whose weakest
// camera's IoU is `drop` below the median of that figure over the take up to and including the
// frame (`earlier`, the confidences of the frames earlier runs of the take tracked, then
// `frames`), and the up to `lookback` frames before a frame whose arm was refitted (the arm had
// lost its place before: back to the take's start or the previous refit). The median looks only
// backwards, so a take tracked in chained chunks judges every frame as one run over it does.
std::vector<bool> SuspectFrames(const std::vector<TrackedFrame>& frames,
                                const std::vector<double>& earlier, double drop, int lookback,
                                int initial) {
  RunningMedian median;
  for (double c : earlier)
    if (std::isfinite(c)) median.Add(c);
  std::vector<bool> suspect(frames.size(), false);
  if (initial < static_cast<int>(frames.size()))
    std::fill(suspect.begin(), suspect.begin() + initial, true);
  for (size_t k = 0; k < frames.size(); ++k) {
    const double confidence = frames[k].Confidence();
    if (std::isfinite(confidence)) median.Add(confidence);
    const TrackTermination term = frames[k].summary.termination;
    suspect[k] = suspect[k] || term == TrackTermination::kReinitialized ||
                 term == TrackTermination::kRecovered || !(confidence >= median.Median() - drop);
    if (frames[k].summary.hidden_arms.empty()) continue;
    for (int b = static_cast<int>(k) - 1; b >= 0 && b >= static_cast<int>(k) - lookback; --b) {
      if (!frames[b].summary.hidden_arms.empty()) break;
      suspect[b] = true;
    }
  }
  return suspect;
}

// The backward pass: each span of suspect frames followed by a good frame is tracked again from
// that frame's pose backwards; a frame keeps the fit with the higher mean IoU over the fitted
// cameras. Returns the frames replaced.
int RetrackBackward(const TrackContext& ctx, PoseTracker* tracker,
                    std::vector<TrackedFrame>* frames, PassTimes* times) {
  const std::vector<bool> suspect =
      SuspectFrames(*frames, ctx.options.earlier_confidences, ctx.options.suspect_iou_drop,
                    ctx.options.arm_refit_lookback,
                    ctx.options.initial_state ? 0 : ctx.options.initial_backward_frames);
  const size_t nfit = ctx.sel.fit_take.size();
  int replaced = 0;
  for (int end = static_cast<int>(frames->size()) - 2; end >= 0; --end) {
    if (!suspect[end] || suspect[end + 1]) continue;  // `end` closes a span before a good frame
    tracker->SetPose((*frames)[end + 1].params);      // keeps the per-camera IoU histories
    for (int k = end; k >= 0 && suspect[k]; --k) {
      TrackedFrame& tf = (*frames)[k];
      const auto a = Clock::now();
      const TrackFrameSummary s = tracker->Track(tf.FitMasks(nfit));
      times->fit += Seconds(a, Clock::now());
      if (!(s.MeanIoU() > tf.summary.MeanIoU())) continue;
      std::vector<cv::Mat> held_masks;
      for (size_t i = nfit; i < tf.masks_png.size(); ++i)
        held_masks.push_back(DecodeMask(tf.masks_png[i]));
      tf.summary = s;
      tf.params = tracker->params();
      tf.held_iou = HeldOutIoU(ctx, *tracker, held_masks);
      tf.backward = true;
      ++replaced;
    }
  }
  return replaced;
}

// The mesh, joints and pose of a tracked frame.
Pose FramePose(const PoseTracker& tracker, const TrackedFrame& tf) {
  return tracker.space().ToPose(tf.params);
}

// template_mesh/NNNNNN.ply, the mask videos and the overlay videos (the take is decoded again
// for the overlays).
bool WriteFrameOutputs(const TrackContext& ctx, const PoseTracker& tracker,
                       const std::vector<TrackedFrame>& frames, const std::string& out_dir,
                       double fps, std::string* error) {
  const TakeTrackOptions& options = ctx.options;
  const SkinnedMesh& body = tracker.body();
  const std::vector<int> all_take = ctx.sel.AllTake();
  std::error_code ec;
  if (options.write_overlays) fs::create_directories(fs::path(out_dir) / "overlay", ec);
  if (options.write_masks) fs::create_directories(fs::path(out_dir) / "silhouettes", ec);
  std::unique_ptr<TakeReader> reader;
  if (options.write_overlays) {
    reader = TakeReader::Open(ctx.take, error);
    if (!reader || (options.first_frame > 0 && !reader->Seek(options.first_frame, error)))
      return false;
  }
  std::vector<cv::VideoWriter> overlays(all_take.size()), mask_writers(all_take.size());
  std::vector<cv::Mat> images;
  for (const TrackedFrame& tf : frames) {
    const Eigen::MatrixX3d V = SkinVertices(body, FramePose(tracker, tf));
    if (options.write_meshes) {
      const std::string path =
          (fs::path(out_dir) / "template_mesh" / (Frame6(tf.frame) + ".ply")).string();
      if (!WriteMesh(path, TriMesh{V, body.mesh.F}, error)) return false;
    }
    if (reader && ReadNextFrame(reader.get(), &images, error) != FrameRead::kFrame) {
      if (error && error->empty())
        *error = ctx.take.dir + ": the take ended early on the second read";
      return false;
    }
    for (size_t i = 0; i < all_take.size(); ++i) {
      const int t = all_take[i];
      const cv::Mat mask = DecodeMask(tf.masks_png[i]);
      const std::string& name = ctx.take.cameras[t].name;
      const cv::Size size(ctx.take.cameras[t].width, ctx.take.cameras[t].height);
      if (options.write_masks && !mask.empty()) {
        if (!mask_writers[i].isOpened() &&
            !OpenWriter(&mask_writers[i],
                        (fs::path(out_dir) / "silhouettes" / (name + ".avi")).string(), fps, size,
                        false)) {
          if (error) *error = name + ": cannot open the mask video";
          return false;
        }
        mask_writers[i].write(mask);
      }
      if (!reader || images[t].empty()) continue;
      if (!overlays[i].isOpened() &&
          !OpenWriter(&overlays[i], (fs::path(out_dir) / "overlay" / (name + ".avi")).string(), fps,
                      size, true)) {
        if (error) *error = name + ": cannot open the overlay video";
        return false;
      }
      cv::Mat model;
      RasterizeSilhouette(ctx.rig.cameras[ctx.sel.RigIndex(i)], V, body.mesh.F, RasterOptions(),
                          &model);
      cv::Mat img = images[t].clone();
      if (!mask.empty()) img = DrawOutline(img, mask, cv::Scalar(255, 255, 0));
      overlays[i].write(DrawOutline(img, model, cv::Scalar(0, 0, 255)));
    }
  }
  for (auto& w : overlays) w.release();
  for (auto& w : mask_writers) w.release();
  return true;
}

// The report of the track: IoU per camera and frame, confidence and state per frame, notes.
TrackReport MakeReport(const TrackContext& ctx, const std::vector<TrackedFrame>& frames) {
  TrackReport report;
  report.notes = ctx.notes;
  for (int t : ctx.sel.AllTake()) report.cameras.push_back(ctx.take.cameras[t].name);
  report.iou.assign(report.cameras.size(), {});
  int reinit = 0, recovered = 0, backward = 0, arm_refits = 0;
  for (const TrackedFrame& tf : frames) {
    report.frames.push_back(tf.frame);
    for (size_t i = 0; i < ctx.sel.fit_take.size(); ++i) report.iou[i].push_back(tf.summary.iou[i]);
    for (size_t i = 0; i < tf.held_iou.size(); ++i)
      report.iou[ctx.sel.fit_take.size() + i].push_back(tf.held_iou[i]);
    report.confidence.push_back(tf.Confidence());
    report.states.push_back(tf.backward ? "backward" : TerminationName(tf.summary.termination));
    reinit += tf.summary.termination == TrackTermination::kReinitialized;
    recovered += tf.summary.termination == TrackTermination::kRecovered;
    backward += tf.backward;
    arm_refits += static_cast<int>(tf.summary.hidden_arms.size());
    const std::string at = "frame " + std::to_string(tf.frame) + ": ";
    for (const std::string& note : tf.summary.skipped) report.notes.push_back(at + note);
    for (const std::string& arm : tf.summary.hidden_arms)
      report.notes.push_back(at + arm + " refitted from canonical starts (its place uncovered)");
    if (tf.summary.termination != TrackTermination::kTracked)
      report.notes.push_back(at + TerminationName(tf.summary.termination) +
                             (tf.summary.recovery.empty() ? "" : " (" + tf.summary.recovery + ")"));
  }
  report.extra["reinitializations"] = reinit;
  report.extra["recoveries"] = recovered;
  report.extra["backward_frames"] = backward;
  report.extra["arm_refits"] = arm_refits;
  report.extra["fitted_cameras"] = static_cast<double>(ctx.sel.fit_take.size());
  return report;
}

}  // namespace

bool TrackTake(const Take& take, const Rig& rig, const SkinnedMesh& template_body,
               const TakeTrackOptions& options, const std::string& out_dir, TrackReport* report_out,
               std::string* error) {
  options.Check();
  const auto t_start = Clock::now();
  TrackContext ctx{take, rig, options, {}, {}, {}, {}, {}, -1, {}, {}};
  if (!SelectCameras(take, rig, options, &ctx.sel, error)) return false;
  std::error_code ec;
  fs::create_directories(fs::path(out_dir) / "template_mesh", ec);
  if (ec) {
    if (error) *error = out_dir + ": cannot create the output folder";
    return false;
  }
  const auto t_bg0 = Clock::now();
  std::vector<BackgroundModel> backgrounds;
  if (!MakeBackgrounds(take, options, &backgrounds, error)) return false;
  const double background_s = Seconds(t_bg0, Clock::now());
  std::vector<BackgroundModel> selected_backgrounds;
  std::vector<Camera> selected_cameras;
  for (size_t i = 0; i < ctx.sel.AllTake().size(); ++i) {
    selected_backgrounds.push_back(backgrounds[ctx.sel.AllTake()[i]]);
    selected_cameras.push_back(rig.cameras[ctx.sel.RigIndex(i)]);
  }
  ctx.silhouettes = std::make_unique<MultiViewSilhouettes>(selected_backgrounds, selected_cameras,
                                                           options.silhouettes);
  for (int r : ctx.sel.fit_rig) ctx.fit_cams.push_back(rig.cameras[r]);

  auto reader = TakeReader::Open(take, error);
  if (!reader) return false;
  if (options.first_frame > 0 && !reader->Seek(options.first_frame, error)) return false;
  SkinnedMesh adapted_body;
  Eigen::VectorXd first_pose;  // the shape stage's re-fitted pose of first_frame, if it has one
  const auto t_shape0 = Clock::now();
  if (options.adapt_shape && !AdaptShapeOnFirstFrames(&ctx, reader.get(), template_body, out_dir,
                                                      &adapted_body, &first_pose, error))
    return false;
  const double shape_s = Seconds(t_shape0, Clock::now());
  const SkinnedMesh& body = options.adapt_shape ? adapted_body : template_body;
  PoseTracker tracker(body, ctx.fit_cams, options.tracker);
  // The take starts from the pose the shape was fitted in rather than from a second
  // initialization with the adapted body, which may settle elsewhere.
  if (first_pose.size() == tracker.space().num_dofs()) tracker.SetPose(first_pose);
  if (options.initial_state) tracker.SetState(*options.initial_state);

  std::vector<TrackedFrame> frames;
  PassTimes times;
  if (!TrackForward(&ctx, reader.get(), &tracker, &frames, &times, error)) return false;
  if (frames.empty()) {
    if (error) *error = take.dir + ": no frame could be read";
    return false;
  }
  const auto t_back0 = Clock::now();
  if (options.backward_pass) RetrackBackward(ctx, &tracker, &frames, &times);
  const double backward_s = Seconds(t_back0, Clock::now());

  const double fps =
      take.cameras.empty() || !(take.cameras[0].fps > 0) ? 25.0 : take.cameras[0].fps;
  const auto t_write0 = Clock::now();
  if (!WriteFrameOutputs(ctx, tracker, frames, out_dir, fps, error)) return false;
  if (ctx.saved_state && !WriteTrackerState((fs::path(out_dir) / "tracker_state.json").string(),
                                            *ctx.saved_state, error))
    return false;
  if (options.hull_cut &&
      !WriteHullBoxUsed(ctx, (fs::path(out_dir) / "hull_box.json").string(), error))
    return false;
  std::vector<Eigen::MatrixX3d> joints;
  std::vector<Pose> poses;
  std::vector<int> frame_indices;
  for (const TrackedFrame& tf : frames) {
    poses.push_back(FramePose(tracker, tf));
    joints.push_back(JointPositions(body.skeleton, poses.back()));
    frame_indices.push_back(tf.frame);
  }
  if (!WriteJointsCsv((fs::path(out_dir) / "joints.csv").string(), frame_indices, joints,
                      body.skeleton.names, error))
    return false;
  if (!WriteBvh((fs::path(out_dir) / "motion.bvh").string(), body.skeleton, poses, 1.0 / fps,
                error))
    return false;
  TrackReport report = MakeReport(ctx, frames);
  const double n = static_cast<double>(frames.size());
  report.timings_s["background"] = background_s;
  if (options.adapt_shape) report.timings_s["shape"] = shape_s;
  report.timings_s["decode"] = times.decode;
  report.timings_s["silhouettes"] = times.silhouettes;
  report.timings_s["fit"] = times.fit;
  report.timings_s["recovery"] = times.recovery;
  report.timings_s["backward"] = backward_s;
  report.timings_s["iou"] = times.iou;
  report.timings_s["write"] = Seconds(t_write0, Clock::now());
  report.timings_s["total"] = Seconds(t_start, Clock::now());
  // Frames per second of the capture-to-pose path on frames that need no recovery: silhouettes +
  // fit (recoveries, the backward pass, IoU measurement, decode and writing reported apart).
  report.fps = n / std::max(1e-9, times.silhouettes + times.fit);
  report.timeline_fps = fps;
  report.extra["fps_with_iou"] = n / std::max(1e-9, times.silhouettes + times.fit + times.iou);
  report.extra["fps_overall"] = n / std::max(1e-9, Seconds(t_start, Clock::now()));
  if (!WriteTrackReport((fs::path(out_dir) / "report.json").string(), report, error)) return false;
  if (report_out) *report_out = std::move(report);
  return true;
}

bool ExtractTakeSilhouettes(const Take& take, const SilhouetteOptions& options, int median_frames,
                            const std::string& out_dir, std::vector<SilhouetteTakeStats>* stats_out,
                            std::string* error) {
  return ExtractTakeSilhouettes(take, nullptr, options, median_frames, out_dir, stats_out, error);
}

bool ExtractTakeSilhouettes(const Take& take, const Rig* rig, const SilhouetteOptions& options,
                            int median_frames, const std::string& out_dir,
                            std::vector<SilhouetteTakeStats>* stats_out, std::string* error) {
  options.Check();
  std::vector<Camera> cameras;
  if (rig && !TakeCamerasInRig(take, *rig, &cameras, error)) return false;
  std::vector<BackgroundModel> backgrounds;
  if (!BuildBackgrounds(take, median_frames, &backgrounds, error)) return false;
  const int nc = static_cast<int>(take.cameras.size());
  MultiViewSilhouettes ex(backgrounds, cameras, options);
  std::vector<SilhouetteTakeStats> stats(nc);
  for (int c = 0; c < nc; ++c) {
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
    std::vector<cv::Mat> masks;
    std::vector<SilhouetteStats> fs_stats;
    std::vector<int> ok;
    ex.Extract(images, &masks, &ok, &fs_stats);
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
    j["cameras"].push_back({{"camera", s.camera},
                            {"background", s.background},
                            {"frames", s.frames},
                            {"empty_frames", s.empty_frames},
                            {"mean_noise_sigma", s.mean_noise_sigma},
                            {"mean_chroma_threshold", s.mean_threshold},
                            {"mean_silhouette_px", s.mean_silhouette_px},
                            {"mean_components", s.mean_components}});
  }
  const std::string path = (dir / "stats.json").string();
  std::string ignored;
  if (!WriteFileAtomic(path, j.dump(2) + "\n", error ? error : &ignored)) return false;
  if (stats_out) *stats_out = std::move(stats);
  return true;
}

}  // namespace mvcap
