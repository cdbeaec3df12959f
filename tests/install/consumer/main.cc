// A program built against the installed package (find_package(mvcap)): projects a point with
// mvcap::calibration's camera model and times it with mvcap::core's clock.
#include <cmath>
#include <cstdio>

#include "calibration/camera.h"
#include "core/clock.h"

int main() {
  const mvcap::SteadyClock::time_point start = mvcap::SteadyClock::now();
  mvcap::Camera camera;
  camera.K << 500, 0, 320, 0, 500, 240, 0, 0, 1;
  const auto px = camera.Project(Eigen::Vector3d(0.1, -0.2, 2.0));
  if (!px) return 1;
  std::printf("%.2f %.2f in %.6f s\n", px->x(), px->y(), mvcap::Seconds(start));
  return (std::abs(px->x() - 345.0) < 1e-9 && std::abs(px->y() - 190.0) < 1e-9) ? 0 : 1;
}
