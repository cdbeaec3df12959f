#pragma once
/// Outputs of the tracker: joints.csv, motion.bvh, report.json and overlay images
/// (docs/conventions.md, "Skeletons and joints").

#include <Eigen/Core>
#include <map>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "deform/skeleton.h"

namespace mvcap {

/// Writes joints.csv: header `frame,joint,x,y,z`, one row per frame and joint (world metres,
/// joint names from `names`). `joints[i]` (#J x 3) belongs to source frame `frames[i]`. Through a
/// temporary file renamed into place; false + one line naming the file on failure. Throws
/// std::invalid_argument on mismatched sizes.
bool WriteJointsCsv(const std::string& path, const std::vector<int>& frames,
                    const std::vector<Eigen::MatrixX3d>& joints,
                    const std::vector<std::string>& names, std::string* error);

/// Reads joints.csv into frame -> (#J x 3, rows in the order of `names`). Joints not listed in
/// `names` are ignored; a missing one is an error. False + one line naming the file and row.
bool ReadJointsCsv(const std::string& path, const std::vector<std::string>& names,
                   std::map<int, Eigen::MatrixX3d>* joints, std::string* error);

/// Writes a BVH motion: root `Hips` (the skeleton's root) with 6 channels (Xposition Yposition
/// Zposition Zrotation Xrotation Yrotation), every other joint 3 channels (Zrotation Xrotation
/// Yrotation, degrees, R = Rz * Rx * Ry), OFFSETs = the skeleton's rest offsets, leaf joints
/// closed by an End Site. BVH is Y-up: world (x, y, z) (z up) is written as (x, z, -y), metres,
/// which importers that convert Y-up to Z-up (Blender's default) map back to the world frame.
/// Rest rotations of the skeleton must be identity (standard skeletons). `frame_time_s` is
/// 1 / fps. Through a temporary file; false + one line naming the file on failure.
bool WriteBvh(const std::string& path, const Skeleton& skeleton, const std::vector<Pose>& poses,
              double frame_time_s, std::string* error);

/// Timings and IoUs of a track, written as report.json:
///   {"format": "mvcap-track-report", "version": 1, "frames": N, "cameras": [names],
///    "iou": {"cam00": [per-frame IoU or null], ...}, "mean_iou": {"cam00": m, ...},
///    "fps": frames per second of the whole pipeline, "timings_s": {"stage": seconds total},
///    "timeline": {"fps": the take's frame rate, "first_frame": frames[0], "frames": N},
///    "notes": ["frame 12: cam03: empty silhouette", ...], ...extra}
struct TrackReport {
  std::vector<std::string> cameras;
  std::vector<int> frames;
  std::vector<std::vector<double>> iou;  ///< [camera][frame], NaN = not measured (skipped)
  std::map<std::string, double> timings_s;
  double fps = 0;           ///< processing speed (frames per second of the pipeline)
  double timeline_fps = 0;  ///< the take's frame rate: source frame k is at k / timeline_fps
  std::vector<std::string> notes;
  std::map<std::string, double> extra;  ///< further figures ("reinitializations", ...)
  /// Per frame (empty or one per frame): how far the fit can be trusted (the weakest fitted
  /// camera's IoU) and how it was obtained ("tracked", "recovered", "backward", ...).
  std::vector<double> confidence;
  std::vector<std::string> states;

  /// Mean finite IoU of a camera (NaN if none).
  double MeanIoU(int camera) const;
};
bool WriteTrackReport(const std::string& path, const TrackReport& report, std::string* error);

/// Reads a mask video as TrackTake and ExtractTakeSilhouettes write it (silhouettes/<camera>.avi):
/// one CV_8U mask per frame, 255 where the decoded grey value is above 127. False when the file
/// does not open or holds no frame.
bool ReadMaskVideo(const std::string& path, std::vector<cv::Mat>* frames);

/// Draws the outline of `model_mask` (CV_8U, nonzero inside) over `image` (BGR, same size) in
/// `colour`, 1 px wide; returns the new image.
cv::Mat DrawOutline(const cv::Mat& image, const cv::Mat& model_mask, const cv::Scalar& colour);

}  // namespace mvcap
