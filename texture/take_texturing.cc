#include "texture/take_texturing.h"
#include "core/clock.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include "capture/take_reader.h"
#include "render/mesh_normals.h"
#include "texture/face_adjacency.h"

namespace mvcap {
namespace {

using Clock = SteadyClock;

void CheckInput(const TakeTexturingInput& in) {
  if (!in.take || !in.map) throw std::invalid_argument("TextureTake: take and texel map are required");
  if (in.cameras.empty() || in.cameras.size() != in.take_camera.size())
    throw std::invalid_argument("TextureTake: one take camera per camera expected");
  for (int c : in.take_camera)
    if (c < 0 || c >= static_cast<int>(in.take->cameras.size()))
      throw std::invalid_argument("TextureTake: take camera index out of range");
  if (in.frames.empty() || in.frames.size() != in.V.size())
    throw std::invalid_argument("TextureTake: one mesh per frame expected");
  for (size_t i = 1; i < in.frames.size(); ++i)
    if (in.frames[i] <= in.frames[i - 1]) throw std::invalid_argument("TextureTake: frames must increase");
}

/// Reads take frame `frame` (seeking only when the reader is not already there).
bool ReadFrame(TakeReader* reader, int frame, std::vector<cv::Mat>* images, std::string* error) {
  if (reader->next_frame() != frame && !reader->Seek(frame, error)) return false;
  if (!reader->Read(images, error)) {
    if (error->empty()) *error = "frame " + std::to_string(frame) + ": past the end of the take";
    return false;
  }
  return true;
}

}  // namespace

void TakeTexturingOptions::Check() const {
  colour.Check();
  correction.Check();
  fusion.Check();
  if (correction_frames < 1 || correction_points_per_frame < 1)
    throw std::invalid_argument("TakeTexturingOptions: correction_frames and correction_points_per_frame must be >= 1");
  if (!(dynamic_static_prior > 0)) throw std::invalid_argument("TakeTexturingOptions: dynamic_static_prior <= 0");
  if (threads < 1) throw std::invalid_argument("TakeTexturingOptions: threads < 1");
}

void PrepareViews(const TakeTexturingInput& in, int frame, const Eigen::MatrixX3d& V,
                  const std::vector<cv::Mat>& images, const std::vector<ColourCorrection>& corr,
                  int threads, std::vector<CameraView>* views) {
  const Eigen::MatrixX3d N = ComputeVertexNormals(V, in.F);
  views->resize(in.cameras.size());
  ParallelFor(in.cameras.size(), threads, [&](int begin, int end) {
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
  const Eigen::MatrixX3i neighbours = FaceAdjacency(in.F);
  std::vector<cv::Mat> images;
  std::vector<CameraView> views;
  double t_read = 0, t_views = 0, t_colour = 0;

  if (o.given_corrections) {
    if (static_cast<int>(o.given_corrections->size()) != nc)
      throw std::invalid_argument("TextureTake: given_corrections is not one per camera");
    r.corrections = *o.given_corrections;
  } else if (o.colour_correction && nc >= 2) {
    const auto t = Clock::now();
    std::vector<Correspondence> points;
    const int k = std::min(o.correction_frames, nfr);
    const int stride = std::max(1, in.map->num_interior / o.correction_points_per_frame);
    std::vector<char> chosen(nfr, 0);
    for (int j = 0; j < k; ++j) chosen[k == 1 ? 0 : static_cast<int>(int64_t(j) * (nfr - 1) / (k - 1))] = 1;
    // Frames are read in order (a seek re-opens and decodes from the start in most containers).
    for (int i = 0; i < nfr; ++i) {
      if (!chosen[i] && (i + 1 >= nfr || in.frames[i + 1] != in.frames[i] + 1)) continue;
      if (!ReadFrame(reader.get(), in.frames[i], &images, error)) return false;
      if (!chosen[i]) continue;
      PrepareViews(in, in.frames[i], in.V[i], images, r.corrections, o.threads, &views);
      CollectCorrespondences(*in.map, in.F, views, o.colour.weights, stride, &points);
      if (std::find(chosen.begin() + i + 1, chosen.end(), 1) == chosen.end()) break;
    }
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
      *error = "the chunks' colours cover other frames than the " + std::to_string(nfr) + " meshes given";
      return false;
    }
  }
  const bool chunk_only = o.colour_first >= 0 || o.colour_end >= 0;
  FrameColours colours;
  for (int i = 0; i < nfr && !o.given_chunks; ++i) {
    if (chunk_only && (in.frames[i] < o.colour_first || (o.colour_end >= 0 && in.frames[i] >= o.colour_end))) continue;
    auto t = Clock::now();
    if (!ReadFrame(reader.get(), in.frames[i], &images, error)) return false;
    t_read += Seconds(t);
    t = Clock::now();
    PrepareViews(in, in.frames[i], in.V[i], images, r.corrections, o.threads, &views);
    t_views += Seconds(t);
    t = Clock::now();
    ColourFrame(*in.map, in.F, neighbours, views, o.colour, &colours);
    fusion.Add(colours);
    if (chunk_only) r.chunk.frames.push_back(in.frames[i]);
    t_colour += Seconds(t);
  }
  r.timings_s["read_frames"] = t_read;
  r.timings_s["prepare_views"] = t_views;
  r.timings_s["colour_texels"] = t_colour;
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

  if (o.dynamic && sink) {
    t = Clock::now();
    std::vector<cv::Vec3b> frame_bgr;
    for (int i = 0; i < nfr; ++i) {
      fusion.Frame(i, r.static_bgr, o.dynamic_static_prior, &frame_bgr);
      if (!sink(in.frames[i], frame_bgr, error)) return false;
    }
    r.timings_s["dynamic_frames"] = Seconds(t);
  }
  r.frames = nfr;
  r.timings_s["total"] = Seconds(t_all);
  *result = std::move(r);
  return true;
}

}  // namespace mvcap
