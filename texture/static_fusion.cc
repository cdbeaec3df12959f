#include "texture/static_fusion.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mvcap {

void StaticFusionOptions::Check() const {
  if (!(robust_scale > 0)) throw std::invalid_argument("StaticFusionOptions: robust_scale <= 0");
  if (iterations < 0) throw std::invalid_argument("StaticFusionOptions: iterations < 0");
}

cv::Vec3b ToBgr8(const Eigen::Vector3f& bgr) {
  return cv::Vec3b(cv::saturate_cast<uint8_t>(bgr[0]), cv::saturate_cast<uint8_t>(bgr[1]),
                   cv::saturate_cast<uint8_t>(bgr[2]));
}

void StaticFusion::Add(const FrameColours& frame) {
  if (static_cast<int>(frame.bgr.size()) != n_ || static_cast<int>(frame.weight.size()) != n_)
    throw std::invalid_argument("StaticFusion::Add: frame has the wrong number of texels");
  std::vector<cv::Vec4b> q(n_);
  for (int i = 0; i < n_; ++i) {
    const cv::Vec3b c = ToBgr8(frame.bgr[i]);
    const float w = frame.weight[i];
    // A texel with any weight keeps at least level 1, so it stays "textured".
    const int level = w > 0 ? std::clamp(static_cast<int>(std::lround(w / kMaxWeight * 255)), 1, 255) : 0;
    q[i] = cv::Vec4b(c[0], c[1], c[2], level);
    seen_[i] |= frame.seen[i];
  }
  frames_.push_back(std::move(q));
}

void StaticFusion::AddQuantised(const std::vector<cv::Vec4b>& frame, const std::vector<uint8_t>& seen) {
  if (static_cast<int>(frame.size()) != n_ || static_cast<int>(seen.size()) != n_)
    throw std::invalid_argument("StaticFusion::AddQuantised: frame has the wrong number of texels");
  for (int i = 0; i < n_; ++i) seen_[i] |= seen[i];
  frames_.push_back(frame);
}

void StaticFusion::Fuse(const StaticFusionOptions& options, std::vector<Eigen::Vector3f>* bgr,
                        std::vector<float>* weight, int threads) const {
  options.Check();
  bgr->assign(n_, Eigen::Vector3f::Zero());
  weight->assign(n_, 0.0f);
  const float inv_scale2 = 1.0f / static_cast<float>(options.robust_scale * options.robust_scale);
  ParallelFor(n_, threads, [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      Eigen::Vector3f m = Eigen::Vector3f::Zero();
      float wsum = 0;
      for (const auto& f : frames_) {
        const cv::Vec4b& s = f[i];
        if (s[3] == 0) continue;
        m += s[3] * Eigen::Vector3f(s[0], s[1], s[2]);
        wsum += s[3];
      }
      if (wsum == 0) continue;
      m /= wsum;
      (*weight)[i] = wsum * kMaxWeight / 255.0f;
      for (int it = 0; it < options.iterations; ++it) {
        Eigen::Vector3f m2 = Eigen::Vector3f::Zero();
        float w2 = 0;
        for (const auto& f : frames_) {
          const cv::Vec4b& s = f[i];
          if (s[3] == 0) continue;
          const Eigen::Vector3f c(s[0], s[1], s[2]);
          const float w = s[3] / (1.0f + (c - m).squaredNorm() / 3.0f * inv_scale2);
          m2 += w * c;
          w2 += w;
        }
        m = m2 / w2;
      }
      (*bgr)[i] = m;
    }
  });
}

void StaticFusion::Frame(int k, const std::vector<Eigen::Vector3f>& fallback, float prior,
                         std::vector<cv::Vec3b>* out) const {
  if (k < 0 || k >= frames()) throw std::invalid_argument("StaticFusion::Frame: no such frame");
  if (static_cast<int>(fallback.size()) != n_)
    throw std::invalid_argument("StaticFusion::Frame: fallback has the wrong number of texels");
  out->resize(n_);
  const std::vector<cv::Vec4b>& f = frames_[k];
  for (int i = 0; i < n_; ++i) {
    const float w = f[i][3] * kMaxWeight / 255.0f;
    const Eigen::Vector3f c(f[i][0], f[i][1], f[i][2]);
    (*out)[i] = ToBgr8((w * c + prior * fallback[i]) / (w + prior));
  }
}

}  // namespace mvcap
