#pragma once
/// A take's results for the review view: what `mvcap track` (and `mvcap animate`) wrote, read
/// with the library's own readers. `mvcap demo`'s output folder (tracking/, animation/) or a
/// track output folder itself.
///
/// Frame images are the tracker's overlay videos (the model outline drawn over the input by the
/// tracker) with the tracked skeleton projected through the rig on top.

#include <Eigen/Core>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calibration/rig.h"

namespace cv {
class VideoCapture;
}

namespace mvcap {

class ReviewSession {
 public:
  /// Reads `results_dir` (its tracking/ sub-folder when present): report.json, joints.csv,
  /// template_mesh/, overlay/<camera>.avi, and animation/animation.glb when present. `rig_path`
  /// is the rig the take was tracked with ("": results/calibration/rig.yaml, then none: no
  /// skeleton drawn over the images). Returns nullptr with one line naming the file on failure.
  static std::unique_ptr<ReviewSession> Open(const std::string& results_dir,
                                             const std::string& rig_path, std::string* error);
  ~ReviewSession();

  /// {"cameras": [names], "frames": [source frame indices], "fps", "iou": {camera: [per frame]},
  /// "state": [per frame], "reinitialized": [source frames whose state is reinitialized or
  /// recovered], "joints": [[19 x [x, y, z]] per frame], "joint_names", "joint_parents",
  /// "has_template_mesh", "has_scan", "rig": bool}.
  const nlohmann::json& Info() const { return info_; }

  /// Camera `camera`'s overlay frame at list position `index` (into Info().frames) with the
  /// skeleton drawn, as JPEG `width` px wide. False for an index out of range or no overlay video.
  bool FrameJpeg(int camera, int index, int width, std::vector<unsigned char>* jpeg);

  /// Positions (#V x 3, world metres) and faces of the template at list position `index`
  /// (template_mesh/) or of the animated scan (`scan` true). False when absent / out of range.
  bool Mesh(bool scan, int index, Eigen::MatrixX3d* V, Eigen::MatrixX3i* F);

 private:
  ReviewSession() = default;

  std::string track_dir_;
  nlohmann::json info_;
  std::vector<int> frames_;
  std::vector<std::string> cameras_;
  std::vector<Eigen::MatrixX3d> joints_;  ///< per frame, 19 x 3
  Rig rig_;
  bool has_rig_ = false;
  std::vector<std::unique_ptr<cv::VideoCapture>> overlays_;
  std::vector<int> overlay_next_;  ///< next frame position of each overlay reader
  std::mutex mutex_;
  Eigen::MatrixX3i scan_F_;
  std::vector<Eigen::MatrixX3d> scan_frames_;
};

}  // namespace mvcap
