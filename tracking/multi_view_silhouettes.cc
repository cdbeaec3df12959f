#include "tracking/multi_view_silhouettes.h"

#include <opencv2/core.hpp>
#include <stdexcept>

#include "core/parallel_for.h"

namespace mvcap {

MultiViewSilhouettes::MultiViewSilhouettes(const std::vector<BackgroundModel>& backgrounds,
                                           const std::vector<Camera>& cameras,
                                           const SilhouetteOptions& options) {
  options.Check();
  if (!cameras.empty() && cameras.size() != backgrounds.size())
    throw std::invalid_argument("MultiViewSilhouettes: one camera per background needed");
  for (size_t i = 0; i < cameras.size(); ++i)
    if (cameras[i].image_width != backgrounds[i].mean_bgr.cols ||
        cameras[i].image_height != backgrounds[i].mean_bgr.rows)
      throw std::invalid_argument("MultiViewSilhouettes: " + cameras[i].name +
                                  ": image size differs from its background's");
  for (const BackgroundModel& b : backgrounds)
    extractors_.push_back(std::make_unique<SilhouetteExtractor>(b, options));
  classes_.resize(backgrounds.size());
  if (options.floor_shadow.enabled && cameras.size() >= 2)
    floor_.emplace(cameras, options.floor_shadow, options.shadow_min_brightness);
}

void MultiViewSilhouettes::Extract(const std::vector<cv::Mat>& frames, std::vector<cv::Mat>* masks,
                                   std::vector<int>* found, std::vector<SilhouetteStats>* stats,
                                   std::vector<FloorShadowStats>* floor) {
  const int n = num_cameras();
  if (static_cast<int>(frames.size()) != n)
    throw std::invalid_argument("MultiViewSilhouettes::Extract: one frame per camera needed");
  masks->assign(n, cv::Mat());
  std::vector<int> ok(n, 0);
  std::vector<SilhouetteStats> st(n);
  if (!floor_) {
    ParallelForPooled(n, n, [&](int c) {
      if (!frames[c].empty()) ok[c] = extractors_[c]->Extract(frames[c], &(*masks)[c], &st[c]);
    });
    if (floor) floor->assign(n, FloorShadowStats());
  } else {
    ParallelForPooled(n, n, [&](int c) {
      if (frames[c].empty())
        classes_[c].labels.release();
      else
        extractors_[c]->ClassifyPixels(frames[c], &classes_[c]);
    });
    floor_->Apply(&classes_, floor);
    ParallelForPooled(n, n, [&](int c) {
      if (!frames[c].empty())
        ok[c] = extractors_[c]->Segment(frames[c], classes_[c], &(*masks)[c], &st[c]);
    });
  }
  if (found) *found = std::move(ok);
  if (stats) *stats = std::move(st);
}

}  // namespace mvcap
