#pragma once
// Helpers shared by the capture tests: deterministic synthetic frames and temporary folders.

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

#include "capture/frame.h"

namespace mvcap::testing {

/// Frame `index` of camera `camera`: seeded noise plus a moving bar, so any shuffled, repeated
/// or damaged frame differs. CV_8UC1 for mono8, CV_8UC3 for bgr8.
inline cv::Mat SyntheticImage(int camera, int64_t index, int width, int height, bool color) {
  cv::Mat image(height, width, color ? CV_8UC3 : CV_8UC1);
  cv::RNG rng(static_cast<uint64_t>(1000003 * camera + index + 1));
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  const int x = static_cast<int>(index % width);
  image.col(x).setTo(cv::Scalar::all(255));
  return image;
}

/// A frame with timestamp t0 + index * period_ns and frame_id = trigger_index = index.
inline Frame SyntheticFrame(int camera, int64_t index, int width, int height, bool color,
                            int64_t period_ns = 40000000, int64_t t0_ns = 1000000000) {
  Frame f;
  f.image = SyntheticImage(camera, index, width, height, color);
  f.timestamp_ns = t0_ns + index * period_ns;
  f.host_timestamp_ns = f.timestamp_ns;
  f.frame_id = index;
  f.trigger_index = index;
  f.pixel_format = color ? "bgr8" : "mono8";
  return f;
}

/// A fresh empty folder under the system temp dir, removed by the destructor.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    path_ =
        (std::filesystem::temp_directory_path() /
         ("mvcap_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter()++)))
            .string();
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  static int& counter() {
    static int n = 0;
    return n;
  }
  std::string path_;
};

}  // namespace mvcap::testing
