#include "texture/take_texturing.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <mutex>
#include <stdexcept>

#include "capture/take_reader.h"
#include "core/clock.h"
#include "core/parallel_for.h"
#include "render/mesh_normals.h"
#include "texture/face_adjacency.h"
#include "texture/frame_pipeline.h"

namespace mvcap {
namespace {

using Clock = SteadyClock;

void CheckInput(const TakeTexturingInput& in) {
  if (!in.take || !in.map)
    throw std::invalid_argument("TextureTake: take and texel map are required");
  if (in.cameras.empty() || in.cameras.size() != in.take_camera.size())
    throw std::invalid_argument("TextureTake: one take camera per camera expected");
  for (int c : in.take_camera)
    if (c < 0 || c >= static_cast<int>(in.take->cameras.size()))
      throw std::invalid_argument("TextureTake: take camera index out of range");
  if (in.frames.empty() || in.frames.size() != in.V.size())
    throw std::invalid_argument("TextureTake: one mesh per frame expected");
  for (size_t i = 1; i < in.frames.size(); ++i)
    if (in.frames[i] <= in.frames[i - 1])
      throw std::invalid_argument("TextureTake: frames must increase");
}

/// Worker threads over frames and threads inside each frame's work: frames in parallel when
/// there are several (the read is their only serial step), texels in parallel for one frame.
struct ThreadSplit {
  int over_frames = 1, per_frame = 1;
};
ThreadSplit SplitThreads(int threads, int frames) {
  ThreadSplit s;
  s.over_frames = std::max(1, std::min(threads, frames));
  s.per_frame = std::max(1, threads / s.over_frames);
  return s;
}

/// Per-frame buffers a worker reuses from frame to frame (camera views with their raster and
/// distance images, the frame's texel colours), so no atlas- or image-sized buffer is allocated
/// per frame: taken for a frame and given back after it, at most one per worker thread.
struct FrameScratch {
  std::vector<CameraView> views;
  FrameColours colours;
};
class ScratchPool {
 public:
  std::unique_ptr<FrameScratch> Take() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (free_.empty()) return std::make_unique<FrameScratch>();
    std::unique_ptr<FrameScratch> s = std::move(free_.back());
    free_.pop_back();
    return s;
  }
  void Give(std::unique_ptr<FrameScratch> s) {
    std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(s));
  }

 private:
  std::mutex mutex_;
  std::vector<std::unique_ptr<FrameScratch>> free_;
};

/// The input frame positions the colouring pass colours: all, or with `chunk_only` those whose
/// take frame is in [colour_first, colour_end).
std::vector<int> ColouredPositions(const TakeTexturingInput& in, const TakeTexturingOptions& o,
                                   bool chunk_only) {
  std::vector<int> positions;
  for (int i = 0; i < static_cast<int>(in.frames.size()); ++i)
    if (!chunk_only ||
        !(in.frames[i] < o.colour_first || (o.colour_end >= 0 && in.frames[i] >= o.colour_end)))
      positions.push_back(i);
  return positions;
}

}  // namespace

/// Colours the input frames (those in [colour_first, colour_end) when `chunk_only`) into
/// `fusion`, in frame order, in parallel over frames, taking the frames `decoded` kept; with the
/// stage timings in `r`.
bool ColourAllFrames(const TakeTexturingInput& in, const TakeTexturingOptions& o,
                     const std::vector<ColourCorrection>& corrections, TakeReader* reader,
                     DecodedFrameCache* decoded, bool chunk_only, StaticFusion* fusion,
                     TakeTexturingResult* r, std::string* error) {
  const std::vector<int> positions = ColouredPositions(in, o, chunk_only);
  std::vector<int> take_frames;
  for (int i : positions) take_frames.push_back(in.frames[i]);
  const Eigen::MatrixX3i neighbours = FaceAdjacency(in.F);
  const ThreadSplit split = SplitThreads(o.threads, positions.size());
  FrameColourOptions colour = o.colour;
  colour.threads = split.per_frame;
  std::vector<std::vector<cv::Vec4b>> quantised(positions.size());
  std::vector<uint8_t> seen(in.map->size(), 0);  // ORed over the frames
  std::vector<double> views_s(positions.size(), 0.0);
  std::mutex seen_mutex;
  FramePipelineTimes times;
  ScratchPool scratch;
  const bool ok = ForEachFrameInParallel(
      reader, take_frames, split.over_frames,
      [&](int slot, const std::vector<cv::Mat>& images) {
        const int i = positions[slot];
        const auto t = SteadyClock::now();
        std::unique_ptr<FrameScratch> s = scratch.Take();
        PrepareViews(in, in.frames[i], in.V[i], images, corrections, split.per_frame, &s->views);
        views_s[slot] = Seconds(t);
        ColourFrame(*in.map, in.F, neighbours, s->views, colour, &s->colours);
        StaticFusion::Quantise(s->colours, &quantised[slot]);
        {
          std::lock_guard<std::mutex> lock(seen_mutex);
          for (size_t k = 0; k < seen.size(); ++k) seen[k] |= s->colours.seen[k];
        }
        scratch.Give(std::move(s));
      },
      &times, error, nullptr, decoded);
  if (!ok) return false;
  for (std::vector<cv::Vec4b>& q : quantised) fusion->AddQuantised(std::move(q));
  fusion->MarkSeen(seen);
  double views_total = 0;
  for (double s : views_s) views_total += s;
  if (chunk_only) r->chunk.frames = take_frames;
  r->timings_s["read_frames"] = times.read_s;
  r->timings_s["prepare_views"] = views_total;
  r->timings_s["colour_texels"] = times.work_s - views_total;
  r->timings_s["colour_frames_wall"] = times.wall_s;
  return true;
}

void TakeTexturingOptions::Check() const {
  colour.Check();
  correction.Check();
  fusion.Check();
  if (correction_frames < 1 || correction_points_per_frame < 1)
    throw std::invalid_argument(
        "TakeTexturingOptions: correction_frames and correction_points_per_frame must be >= 1");
  if (!(dynamic_static_prior > 0))
    throw std::invalid_argument("TakeTexturingOptions: dynamic_static_prior <= 0");
  if (threads < 1) throw std::invalid_argument("TakeTexturingOptions: threads < 1");
  if (decoded_frame_cache_mib < 0)
    throw std::invalid_argument("TakeTexturingOptions: decoded_frame_cache_mib < 0");
}

void PrepareViews(const TakeTexturingInput& in, int frame, const Eigen::MatrixX3d& V,
                  const std::vector<cv::Mat>& images, const std::vector<ColourCorrection>& corr,
                  int threads, std::vector<CameraView>* views) {
  const Eigen::MatrixX3d N = ComputeVertexNormals(V, in.F);
  views->resize(in.cameras.size());
  ParallelForBlocks(in.cameras.size(), threads, [&](int begin, int end) {
    for (int k = begin; k < end; ++k) {
      const cv::Mat& image = images[in.take_camera[k]];
      const cv::Mat sil = in.silhouette ? in.silhouette(frame, k, image) : cv::Mat();
      PrepareView(in.cameras[k], image, sil, V, in.F, N, &(*views)[k]);
      (*views)[k].correction = corr[k];
    }
  });
}

bool TextureTake(const TakeTexturingInput& in, const TakeTexturingOptions& o,
                 const DynamicFrameSink& sink, TakeTexturingResult* result, std::string* error) {
  o.Check();
  CheckInput(in);
  const auto t_all = Clock::now();
  TakeTexturingResult r;
  const int nc = in.cameras.size(), nfr = in.frames.size();
  r.corrections.assign(nc, ColourCorrection());
  auto reader = TakeReader::Open(*in.take, error);
  if (!reader) return false;
  const bool chunk_only = o.colour_first >= 0 || o.colour_end >= 0;
  std::vector<int> coloured_frames;
  if (!o.given_chunks && !o.correction_only)
    for (int i : ColouredPositions(in, o, chunk_only)) coloured_frames.push_back(in.frames[i]);
  DecodedFrameCache decoded(coloured_frames, int64_t(o.decoded_frame_cache_mib) << 20);

  if (o.given_corrections) {
    if (static_cast<int>(o.given_corrections->size()) != nc)
      throw std::invalid_argument("TextureTake: given_corrections is not one per camera");
    r.corrections = *o.given_corrections;
  } else if (o.colour_correction && nc >= 2) {
    const auto t = Clock::now();
    const int k = std::min(o.correction_frames, nfr);
    const int stride = std::max(1, in.map->num_interior / o.correction_points_per_frame);
    std::vector<int> chosen;  // input frame positions, spread over the sequence
    for (int j = 0; j < k; ++j) {
      const int i = k == 1 ? 0 : static_cast<int>(int64_t(j) * (nfr - 1) / (k - 1));
      if (chosen.empty() || chosen.back() != i) chosen.push_back(i);
    }
    std::vector<int> take_frames;
    for (int i : chosen) take_frames.push_back(in.frames[i]);
    const ThreadSplit split = SplitThreads(o.threads, chosen.size());
    std::vector<std::vector<Correspondence>> per_frame(chosen.size());
    // Frames are read in order, reading through the frames between (a seek re-opens and
    // decodes from the start in most containers).
    if (!ForEachFrameInParallel(
            reader.get(), take_frames, split.over_frames,
            [&](int slot, const std::vector<cv::Mat>& images) {
              std::vector<CameraView> views;
              const int i = chosen[slot];
              PrepareViews(in, in.frames[i], in.V[i], images, r.corrections, split.per_frame,
                           &views);
              CollectCorrespondences(*in.map, in.F, views, o.colour.weights, stride,
                                     &per_frame[slot]);
            },
            nullptr, error, &decoded))
      return false;
    std::vector<Correspondence> points;
    for (std::vector<Correspondence>& p : per_frame)
      points.insert(points.end(), std::make_move_iterator(p.begin()),
                    std::make_move_iterator(p.end()));
    r.corrections = EstimateColourCorrection(points, nc, o.correction, &r.correction_summary);
    r.timings_s["colour_correction"] = Seconds(t);
  }

  if (o.correction_only) {
    *result = std::move(r);
    return true;
  }

  StaticFusion fusion(in.map->size());
  if (o.given_chunks) {
    std::vector<int> frames;
    for (const FusionChunk& c : *o.given_chunks) {
      for (const std::vector<cv::Vec4b>& f : c.colours) fusion.AddQuantised(f, c.seen);
      frames.insert(frames.end(), c.frames.begin(), c.frames.end());
    }
    if (frames != in.frames) {
      *error = "the chunks' colours cover other frames than the " + std::to_string(nfr) +
               " meshes given";
      return false;
    }
  }
  if (!o.given_chunks && !ColourAllFrames(in, o, r.corrections, reader.get(), &decoded, chunk_only,
                                          &fusion, &r, error))
    return false;
  if (chunk_only) {
    r.chunk.seen = fusion.seen();
    for (int k = 0; k < fusion.frames(); ++k) r.chunk.colours.push_back(fusion.quantised_frame(k));
    r.frames = fusion.frames();
    *result = std::move(r);
    return true;
  }

  auto t = Clock::now();
  fusion.Fuse(o.fusion, &r.static_bgr, &r.static_weight, o.threads);
  r.timings_s["static_fusion"] = Seconds(t);
  int seen = 0, textured = 0;
  for (int i = 0; i < in.map->num_interior; ++i) {
    seen += fusion.seen()[i] != 0;
    textured += fusion.seen()[i] != 0 && r.static_weight[i] > 0;
  }
  r.coverage = seen > 0 ? double(textured) / seen : 0;
  r.filled_texels = FillUntextured(*in.map, r.static_weight, &r.static_bgr);
  r.seen_fraction = in.map->num_interior > 0 ? double(seen) / in.map->num_interior : 0;
  std::unique_ptr<SeamLeveller> leveller;
  if (o.seam_levelling && in.atlas) {
    t = Clock::now();
    leveller = std::make_unique<SeamLeveller>(in.F, *in.atlas, *in.map, o.levelling);
    r.levelling = leveller->Level(&r.static_bgr, r.static_weight, o.threads);
    r.timings_s["seam_levelling"] = Seconds(t);
  }

  if (o.dynamic && sink) {
    t = Clock::now();
    DynamicFramesSummary dynamic;
    if (!MakeDynamicFrames(fusion, r.static_bgr, o.dynamic_static_prior, leveller.get(), in.frames,
                           o.threads, sink, &dynamic, error))
      return false;
    r.dynamic_levelling = dynamic.levelling;
    r.timings_s["dynamic_frames"] = Seconds(t);
    r.timings_s["dynamic_make"] = dynamic.make_s;
    r.timings_s["dynamic_sink"] = dynamic.sink_s;
  }
  r.frames = nfr;
  r.timings_s["total"] = Seconds(t_all);
  *result = std::move(r);
  return true;
}

}  // namespace mvcap
