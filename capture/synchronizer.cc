#include "capture/synchronizer.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace mvcap {

void SynchronizerOptions::Check() const {
  if (tolerance_ns <= 0) throw std::invalid_argument("SynchronizerOptions: tolerance_ns <= 0");
  if (max_latency_ns < tolerance_ns)
    throw std::invalid_argument("SynchronizerOptions: max_latency_ns < tolerance_ns");
  if (max_trigger_lag < 1) throw std::invalid_argument("SynchronizerOptions: max_trigger_lag < 1");
}

bool FrameSet::complete() const {
  return std::all_of(present.begin(), present.end(), [](bool p) { return p; });
}

std::string SyncStats::BriefReport() const {
  std::ostringstream out;
  char line[256];
  std::snprintf(line, sizeof(line),
                "%lld framesets (%lld complete), skew mean %.3f ms max %.3f ms\n",
                static_cast<long long>(framesets), static_cast<long long>(complete_framesets),
                mean_skew_ns / 1e6, max_skew_ns / 1e6);
  out << line;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const SyncCameraStats& s = cameras[c];
    std::snprintf(
        line, sizeof(line),
        "  camera %zu: %lld frames, %lld matched, %lld dropped, %lld duplicated, %lld late, "
        "offset %.3f ms, drift %.3f ms (%.1f us/s)\n",
        c, static_cast<long long>(s.frames), static_cast<long long>(s.matched),
        static_cast<long long>(s.dropped), static_cast<long long>(s.duplicated),
        static_cast<long long>(s.late), s.offset_ns / 1e6, s.drift_ns / 1e6,
        s.drift_ns_per_s / 1e3);
    out << line;
  }
  return out.str();
}

struct Synchronizer::Pending {
  int64_t key = 0;  // anchor timestamp (first frame's) or trigger index
  std::vector<Frame> frames;
  std::vector<bool> present;
};

Synchronizer::Synchronizer(int num_cameras, const SynchronizerOptions& options)
    : num_cameras_(num_cameras), options_(options) {
  if (num_cameras < 1) throw std::invalid_argument("Synchronizer: num_cameras < 1");
  options_.Check();
  newest_ns_.assign(num_cameras, INT64_MIN);
  fits_.resize(num_cameras);
  stats_.cameras.resize(num_cameras);
}

Synchronizer::~Synchronizer() = default;

void Synchronizer::Push(int camera, const Frame& frame) {
  if (camera < 0 || camera >= num_cameras_)
    throw std::invalid_argument("Synchronizer::Push: camera index " + std::to_string(camera));
  SyncCameraStats& s = stats_.cameras[camera];
  s.frames += 1;
  const bool by_trigger = options_.mode == SynchronizerOptions::Mode::kTrigger;
  const int64_t key = by_trigger ? frame.trigger_index : frame.timestamp_ns;
  newest_ns_[camera] = std::max(newest_ns_[camera], key);
  const int64_t tolerance = by_trigger ? 0 : options_.tolerance_ns;
  // The open frameset closest in time.
  Pending* best = nullptr;
  int64_t best_distance = INT64_MAX;
  for (Pending& p : open_) {
    const int64_t distance = std::llabs(key - p.key);
    if (distance <= tolerance && distance < best_distance) {
      best = &p;
      best_distance = distance;
    }
  }
  if (best) {
    if (best->present[camera]) {
      s.duplicated += 1;
      const int64_t old_key =
          by_trigger ? best->frames[camera].trigger_index : best->frames[camera].timestamp_ns;
      if (std::llabs(key - best->key) < std::llabs(old_key - best->key))
        best->frames[camera] = frame;  // keep the closer of the two
    } else {
      best->frames[camera] = frame;
      best->present[camera] = true;
    }
  } else if (last_emitted_key_ != INT64_MIN && key <= last_emitted_key_ + tolerance) {
    if (key >= last_emitted_key_ - tolerance && last_emitted_present_[camera])
      s.duplicated += 1;
    else
      s.late += 1;
  } else {
    Pending p;
    p.key = key;
    p.frames.resize(num_cameras_);
    p.present.assign(num_cameras_, false);
    p.frames[camera] = frame;
    p.present[camera] = true;
    auto it =
        std::find_if(open_.begin(), open_.end(), [&](const Pending& q) { return q.key > key; });
    open_.insert(it, std::move(p));
  }
  EmitReady(false);
}

void Synchronizer::EmitReady(bool flush) {
  const bool by_trigger = options_.mode == SynchronizerOptions::Mode::kTrigger;
  const int64_t tolerance = by_trigger ? 0 : options_.tolerance_ns;
  const int64_t latency = by_trigger ? options_.max_trigger_lag : options_.max_latency_ns;
  while (!open_.empty()) {
    Pending& p = open_.front();
    bool ready = flush;
    if (!ready) {
      ready = true;
      int64_t newest = INT64_MIN;
      for (int c = 0; c < num_cameras_; ++c) newest = std::max(newest, newest_ns_[c]);
      for (int c = 0; c < num_cameras_ && ready; ++c)
        if (!p.present[c] && !(newest_ns_[c] != INT64_MIN && newest_ns_[c] > p.key + tolerance))
          ready = false;
      if (!ready && newest > p.key + latency) ready = true;
    }
    if (!ready) break;
    Emit(&p);
    open_.pop_front();
  }
}

void Synchronizer::Emit(Pending* p) {
  FrameSet set;
  set.index = stats_.framesets;
  set.trigger_index = options_.mode == SynchronizerOptions::Mode::kTrigger ? p->key : -1;
  set.present = p->present;
  set.frames = std::move(p->frames);
  int64_t lo = INT64_MAX, hi = INT64_MIN;
  double sum = 0;
  int n = 0;
  for (int c = 0; c < num_cameras_; ++c) {
    if (!set.present[c]) continue;
    const int64_t t = set.frames[c].timestamp_ns;
    lo = std::min(lo, t);
    hi = std::max(hi, t);
    sum += static_cast<double>(t);
    ++n;
  }
  set.timestamp_ns = static_cast<int64_t>(std::llround(sum / n));
  set.skew_ns = n >= 2 ? hi - lo : 0;
  if (first_set_time_ns_ == INT64_MIN) first_set_time_ns_ = set.timestamp_ns;
  const double x_s = (set.timestamp_ns - first_set_time_ns_) / 1e9;
  for (int c = 0; c < num_cameras_; ++c) {
    SyncCameraStats& s = stats_.cameras[c];
    if (!set.present[c]) {
      s.dropped += 1;
      continue;
    }
    s.matched += 1;
    const int64_t offset = set.frames[c].timestamp_ns - set.timestamp_ns;
    if (s.matched == 1) s.first_offset_ns = offset;
    s.offset_ns = offset;
    s.max_abs_offset_ns = std::max<int64_t>(s.max_abs_offset_ns, std::llabs(offset));
    s.drift_ns = offset - s.first_offset_ns;
    Fit& f = fits_[c];
    f.n += 1;
    f.sx += x_s;
    f.sy += offset;
    f.sxx += x_s * x_s;
    f.sxy += x_s * offset;
    const double den = f.n * f.sxx - f.sx * f.sx;
    s.drift_ns_per_s = den > 1e-12 ? (f.n * f.sxy - f.sx * f.sy) / den : 0.0;
  }
  stats_.framesets += 1;
  if (set.complete()) stats_.complete_framesets += 1;
  if (n >= 2) {
    skew_sum_ns_ += set.skew_ns;
    skew_count_ += 1;
    stats_.mean_skew_ns = skew_sum_ns_ / skew_count_;
    stats_.max_skew_ns = std::max(stats_.max_skew_ns, set.skew_ns);
  }
  last_emitted_key_ = p->key;
  last_emitted_present_ = set.present;
  ready_.push_back(std::move(set));
}

bool Synchronizer::Pop(FrameSet* out) {
  if (ready_.empty()) return false;
  *out = std::move(ready_.front());
  ready_.pop_front();
  return true;
}

void Synchronizer::Flush() { EmitReady(true); }

}  // namespace mvcap
