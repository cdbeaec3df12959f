#include "tracking/rig_video_fit.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace mvcap {

void RigVideoFitOptions::Check() const {
  if (!(max_relative_change >= 0 && max_relative_change <= 0.5))
    throw std::invalid_argument("RigVideoFitOptions: max_relative_change must be in [0, 0.5]");
}

bool FitRigToTake(const Take& take, const RigVideoFitOptions& options, Rig* rig,
                  std::vector<std::string>* notes, std::string* error) {
  options.Check();
  if (!rig) throw std::invalid_argument("FitRigToTake: rig is null");
  Rig out = *rig;
  std::vector<std::string> lines;
  for (const TakeCamera& tc : take.cameras) {
    const int r = out.Find(tc.name);
    if (r < 0) continue;
    Camera& cam = out.cameras[static_cast<size_t>(r)];
    if (cam.image_width == tc.width && cam.image_height == tc.height) continue;
    const double sx = static_cast<double>(tc.width) / cam.image_width;
    const double sy = static_cast<double>(tc.height) / cam.image_height;
    if (std::abs(sx - 1) > options.max_relative_change ||
        std::abs(sy - 1) > options.max_relative_change) {
      if (error)
        *error = "camera '" + tc.name + "': the rig says " + std::to_string(cam.image_width) + "x" +
                 std::to_string(cam.image_height) + ", the video " + tc.video + " is " +
                 std::to_string(tc.width) + "x" + std::to_string(tc.height) +
                 ": too different to be a resampling";
      return false;
    }
    char line[256];
    std::snprintf(line, sizeof line,
                  "%s: rig %dx%d, video %dx%d: fx %.2f -> %.2f, cx %.2f -> %.2f, fy %.2f -> %.2f, "
                  "cy %.2f -> %.2f",
                  tc.name.c_str(), cam.image_width, cam.image_height, tc.width, tc.height,
                  cam.K(0, 0), cam.K(0, 0) * sx, cam.K(0, 2), (cam.K(0, 2) + 0.5) * sx - 0.5,
                  cam.K(1, 1), cam.K(1, 1) * sy, cam.K(1, 2), (cam.K(1, 2) + 0.5) * sy - 0.5);
    cam.K(0, 0) *= sx;
    cam.K(0, 2) = (cam.K(0, 2) + 0.5) * sx - 0.5;
    cam.K(1, 1) *= sy;
    cam.K(1, 2) = (cam.K(1, 2) + 0.5) * sy - 0.5;
    cam.image_width = tc.width;
    cam.image_height = tc.height;
    lines.push_back(line);
  }
  *rig = std::move(out);
  if (notes) notes->insert(notes->end(), lines.begin(), lines.end());
  return true;
}

}  // namespace mvcap
