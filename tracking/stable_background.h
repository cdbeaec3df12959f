#pragma once
/// A clean plate for a take that has none, when the performer never leaves the scene: the
/// per-pixel mean of the most stable run of samples.
///
/// The temporal median (background_model.h) keeps the performer wherever they cover a pixel in
/// more than half of the frames (standing still: a "ghost" in every frame where they are
/// elsewhere). Here every `step`-th frame is a sample; for each pixel, among all runs of `window`
/// consecutive samples, the run with the smallest colour variance (sum over B, G, R) gives the
/// background (its mean): the static background is constant while it is visible, a live
/// performer (breathing, swaying, shading changing) is not. Where the performer stood perfectly
/// still for a whole run, or the background itself changes in every run, the plate is wrong there
/// (as with the median). Pass the result to BackgroundFromPlate().

#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

namespace mvcap {

struct StableBackgroundOptions {
  /// Every `step`-th frame (0, step, 2 step, ...) is a sample; >= 1.
  int step = 2;
  /// Samples per run; >= 2. A run spans window * step frames: it must be shorter than the longest
  /// time each background pixel stays visible, longer than the performer keeps a pixel constant.
  int window = 8;

  /// Throws std::invalid_argument on a value out of range.
  void Check() const;
};

/// The plate (CV_8UC3, the frames' size, each channel the run mean rounded to 0..255) from
/// `frames` (BGR CV_8UC3, all the same size; every options.step-th is used). Returns false with
/// "frames: ..." in `error` when fewer than options.window samples result. Throws
/// std::invalid_argument on invalid options, an empty frame, or mismatched sizes/types.
bool StableBackgroundFromFrames(const std::vector<cv::Mat>& frames,
                                const StableBackgroundOptions& options, cv::Mat* plate_bgr,
                                std::string* error);

/// Same, decoding the video at `video_path` (any container/codec FFmpeg decodes; colour frames).
/// Keeps the 8-bit samples in memory (width x height x 3 bytes each). Returns false with a line
/// naming the file when it cannot be opened or yields fewer than options.window samples.
bool StableBackgroundFromVideo(const std::string& video_path,
                               const StableBackgroundOptions& options, cv::Mat* plate_bgr,
                               std::string* error);

}  // namespace mvcap
