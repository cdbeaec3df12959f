#include "tracking/stable_background.h"

#include <deque>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <stdexcept>

namespace mvcap {

void StableBackgroundOptions::Check() const {
  if (step < 1) throw std::invalid_argument("StableBackgroundOptions: step must be >= 1");
  if (window < 2) throw std::invalid_argument("StableBackgroundOptions: window must be >= 2");
}

namespace {

// The core on the samples themselves (8-bit, already subsampled, at least `window`). Running
// sums over the window in float, as the bench program had them (results unchanged).
cv::Mat StablePlate(const std::vector<cv::Mat>& samples, int window) {
  const cv::Size size = samples[0].size();
  cv::Mat sum = cv::Mat::zeros(size, CV_32FC3), sq = cv::Mat::zeros(size, CV_32FC3);
  cv::Mat best_var(size, CV_32F, cv::Scalar(1e30)), best_mean(size, CV_32FC3, cv::Scalar::all(0));
  std::deque<cv::Mat> in_window;  // the float samples of the current run, oldest first
  for (size_t i = 0; i < samples.size(); ++i) {
    cv::Mat g;
    samples[i].convertTo(g, CV_32FC3);
    sum += g;
    sq += g.mul(g);
    in_window.push_back(g);
    if (static_cast<int>(in_window.size()) > window) {
      const cv::Mat& old = in_window.front();
      sum -= old;
      sq -= old.mul(old);
      in_window.pop_front();
    }
    if (static_cast<int>(in_window.size()) < window) continue;
    const cv::Mat mean = sum / window;
    cv::Mat var3 = sq / window - mean.mul(mean);
    std::vector<cv::Mat> ch;
    cv::split(var3, ch);
    const cv::Mat var = ch[0] + ch[1] + ch[2];
    const cv::Mat better = var < best_var;
    var.copyTo(best_var, better);
    mean.copyTo(best_mean, better);
  }
  cv::Mat out;
  best_mean.convertTo(out, CV_8UC3);
  return out;
}

}  // namespace

bool StableBackgroundFromFrames(const std::vector<cv::Mat>& frames,
                                const StableBackgroundOptions& options, cv::Mat* plate_bgr,
                                std::string* error) {
  options.Check();
  if (plate_bgr == nullptr || error == nullptr)
    throw std::invalid_argument("StableBackgroundFromFrames: null output");
  std::vector<cv::Mat> samples;
  for (size_t i = 0; i < frames.size(); i += static_cast<size_t>(options.step)) {
    const cv::Mat& f = frames[i];
    if (f.empty() || f.type() != CV_8UC3)
      throw std::invalid_argument("StableBackgroundFromFrames: frame " + std::to_string(i) +
                                  " is empty or not CV_8UC3");
    if (!samples.empty() && f.size() != samples[0].size())
      throw std::invalid_argument("StableBackgroundFromFrames: frame " + std::to_string(i) +
                                  " differs in size from frame 0");
    samples.push_back(f);
  }
  if (static_cast<int>(samples.size()) < options.window) {
    *error = "frames: " + std::to_string(frames.size()) + " frames give " +
             std::to_string(samples.size()) + " samples at step " + std::to_string(options.step) +
             ", fewer than the window of " + std::to_string(options.window);
    return false;
  }
  *plate_bgr = StablePlate(samples, options.window);
  return true;
}

bool StableBackgroundFromVideo(const std::string& video_path,
                               const StableBackgroundOptions& options, cv::Mat* plate_bgr,
                               std::string* error) {
  options.Check();
  if (plate_bgr == nullptr || error == nullptr)
    throw std::invalid_argument("StableBackgroundFromVideo: null output");
  cv::VideoCapture cap(video_path);
  if (!cap.isOpened()) {
    *error = video_path + ": cannot open";
    return false;
  }
  std::vector<cv::Mat> samples;
  cv::Mat f;
  for (int i = 0; cap.read(f); ++i) {
    if (i % options.step != 0) continue;
    if (f.type() != CV_8UC3 || (!samples.empty() && f.size() != samples[0].size())) {
      *error = video_path + ": frame " + std::to_string(i) + " is not 8-bit BGR of frame 0's size";
      return false;
    }
    samples.push_back(f.clone());
  }
  if (static_cast<int>(samples.size()) < options.window) {
    *error = video_path + ": " + std::to_string(samples.size()) + " samples at step " +
             std::to_string(options.step) + ", fewer than the window of " +
             std::to_string(options.window) + " (needs at least " +
             std::to_string((options.window - 1) * options.step + 1) + " frames)";
    return false;
  }
  *plate_bgr = StablePlate(samples, options.window);
  return true;
}

}  // namespace mvcap
