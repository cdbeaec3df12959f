#include "texture/static_fusion.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/parallel_for.h"

namespace mvcap {

void StaticFusionOptions::Check() const {
  if (!(robust_scale > 0)) throw std::invalid_argument("StaticFusionOptions: robust_scale <= 0");
  if (iterations < 0) throw std::invalid_argument("StaticFusionOptions: iterations < 0");
}

cv::Vec3b ToBgr8(const Eigen::Vector3f& bgr) {
  return cv::Vec3b(cv::saturate_cast<uint8_t>(bgr[0]), cv::saturate_cast<uint8_t>(bgr[1]),
                   cv::saturate_cast<uint8_t>(bgr[2]));
}

void StaticFusion::Quantise(const FrameColours& frame, std::vector<cv::Vec4b>* quantised) {
  const size_t n = frame.bgr.size();
  if (frame.weight.size() != n)
    throw std::invalid_argument("StaticFusion::Quantise: colours and weights differ in size");
  quantised->resize(n);
  constexpr float kLevels = 255.0f / kMaxWeight;
  for (size_t i = 0; i < n; ++i) {
    const cv::Vec3b c = ToBgr8(frame.bgr[i]);
    const float w = frame.weight[i];
    // Rounds half up (w > 0); a texel with any weight keeps at least level 1, so it stays
    // "textured".
    const int level = w > 0 ? std::clamp(static_cast<int>(w * kLevels + 0.5f), 1, 255) : 0;
    (*quantised)[i] = cv::Vec4b(c[0], c[1], c[2], level);
  }
}

void StaticFusion::Add(const FrameColours& frame) {
  if (static_cast<int>(frame.bgr.size()) != n_ || static_cast<int>(frame.weight.size()) != n_)
    throw std::invalid_argument("StaticFusion::Add: frame has the wrong number of texels");
  std::vector<cv::Vec4b> q;
  Quantise(frame, &q);
  MarkSeen(frame.seen);
  frames_.push_back(std::move(q));
}

void StaticFusion::AddQuantised(std::vector<cv::Vec4b> frame) {
  if (static_cast<int>(frame.size()) != n_)
    throw std::invalid_argument("StaticFusion::AddQuantised: frame has the wrong number of texels");
  frames_.push_back(std::move(frame));
}

void StaticFusion::MarkSeen(const std::vector<uint8_t>& seen) {
  if (static_cast<int>(seen.size()) != n_)
    throw std::invalid_argument("StaticFusion::MarkSeen: seen flags of the wrong number of texels");
  for (int i = 0; i < n_; ++i) seen_[i] |= seen[i];
}

void StaticFusion::AddQuantised(const std::vector<cv::Vec4b>& frame,
                                const std::vector<uint8_t>& seen) {
  if (static_cast<int>(frame.size()) != n_ || static_cast<int>(seen.size()) != n_)
    throw std::invalid_argument("StaticFusion::AddQuantised: frame has the wrong number of texels");
  MarkSeen(seen);
  frames_.push_back(frame);
}

namespace {

/// The samples of one texel over the frames, gathered once: colour (B, G, R) and weight level,
/// only those with weight.
struct TexelSamples {
  std::vector<float> b, g, r, w;
  int n = 0;
};

/// Iteratively reweighted mean of a texel's samples (Cauchy weights w / (1 + (r / scale)^2),
/// r the RMS channel difference to the current mean), starting from the weighted mean.
Eigen::Vector3f RobustMean(const TexelSamples& s, int iterations, float inv_scale2) {
  float mb = 0, mg = 0, mr = 0, wsum = 0;
  for (int k = 0; k < s.n; ++k) {
    mb += s.w[k] * s.b[k], mg += s.w[k] * s.g[k], mr += s.w[k] * s.r[k];
    wsum += s.w[k];
  }
  mb /= wsum, mg /= wsum, mr /= wsum;
  const float inv3 = inv_scale2 / 3.0f;
  for (int it = 0; it < iterations; ++it) {
    float sb = 0, sg = 0, sr = 0, sw = 0;
    for (int k = 0; k < s.n; ++k) {
      const float db = s.b[k] - mb, dg = s.g[k] - mg, dr = s.r[k] - mr;
      const float w = s.w[k] / (1.0f + (db * db + dg * dg + dr * dr) * inv3);
      sb += w * s.b[k], sg += w * s.g[k], sr += w * s.r[k];
      sw += w;
    }
    mb = sb / sw, mg = sg / sw, mr = sr / sw;
  }
  return Eigen::Vector3f(mb, mg, mr);
}

}  // namespace

void StaticFusion::Fuse(const StaticFusionOptions& options, std::vector<Eigen::Vector3f>* bgr,
                        std::vector<float>* weight, int threads) const {
  options.Check();
  bgr->assign(n_, Eigen::Vector3f::Zero());
  weight->assign(n_, 0.0f);
  const float inv_scale2 = 1.0f / static_cast<float>(options.robust_scale * options.robust_scale);
  const int nf = frames();
  std::vector<const cv::Vec4b*> rows(nf);
  for (int k = 0; k < nf; ++k) rows[k] = frames_[k].data();
  ParallelForBlocks(n_, threads, [&](int begin, int end) {
    TexelSamples s;
    s.b.resize(nf), s.g.resize(nf), s.r.resize(nf), s.w.resize(nf);
    for (int i = begin; i < end; ++i) {
      s.n = 0;
      int level_sum = 0;
      for (int k = 0; k < nf; ++k) {
        const cv::Vec4b& q = rows[k][i];
        if (q[3] == 0) continue;
        s.b[s.n] = q[0], s.g[s.n] = q[1], s.r[s.n] = q[2], s.w[s.n] = q[3];
        level_sum += q[3];
        ++s.n;
      }
      if (s.n == 0) continue;
      (*weight)[i] = level_sum * kMaxWeight / 255.0f;
      (*bgr)[i] = RobustMean(s, options.iterations, inv_scale2);
    }
  });
}

void StaticFusion::Frame(int k, const std::vector<Eigen::Vector3f>& fallback, float prior,
                         std::vector<cv::Vec3b>* out, int threads) const {
  if (k < 0 || k >= frames()) throw std::invalid_argument("StaticFusion::Frame: no such frame");
  if (static_cast<int>(fallback.size()) != n_)
    throw std::invalid_argument("StaticFusion::Frame: fallback has the wrong number of texels");
  out->resize(n_);
  const std::vector<cv::Vec4b>& f = frames_[k];
  constexpr float kWeightPerLevel = kMaxWeight / 255.0f;
  ParallelForBlocks(n_, threads, [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      const float w = f[i][3] * kWeightPerLevel;
      const Eigen::Vector3f c(f[i][0], f[i][1], f[i][2]);
      (*out)[i] = ToBgr8((w * c + prior * fallback[i]) / (w + prior));
    }
  });
}

}  // namespace mvcap
