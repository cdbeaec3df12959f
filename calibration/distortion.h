#pragma once
/// OpenCV's lens distortion as a template, so Ceres can differentiate it automatically.

namespace mvcap {

/// Applies OpenCV distortion to normalized image coordinates (x, y) = (X/Z, Y/Z).
/// `dist` holds `num_dist` coefficients in OpenCV order k1 k2 p1 p2 [k3 [k4 k5 k6]]; num_dist is
/// 0, 4, 5 or 8 (8 = the rational model). Writes distorted normalized coordinates (xd, yd).
/// Matches cv::projectPoints exactly (same formula, same order of terms).
template <typename T>
void DistortNormalized(const T* dist, int num_dist, const T& x, const T& y, T* xd, T* yd) {
  if (num_dist == 0) {
    *xd = x;
    *yd = y;
    return;
  }
  const T r2 = x * x + y * y;
  const T r4 = r2 * r2;
  const T r6 = r4 * r2;
  const T k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3];
  const T k3 = num_dist >= 5 ? dist[4] : T(0);
  T radial = T(1) + k1 * r2 + k2 * r4 + k3 * r6;
  if (num_dist >= 8) radial = radial / (T(1) + dist[5] * r2 + dist[6] * r4 + dist[7] * r6);
  const T a1 = T(2) * x * y;
  const T a2 = r2 + T(2) * x * x;
  const T a3 = r2 + T(2) * y * y;
  *xd = x * radial + p1 * a1 + p2 * a2;
  *yd = y * radial + p1 * a3 + p2 * a1;
}

/// Pinhole + distortion: a point in the camera frame (z > 0) to pixels.
/// `intrinsics` = fx, fy, cx, cy; `dist` as in DistortNormalized.
template <typename T>
void ProjectInCam(const T* intrinsics, const T* dist, int num_dist, const T* x_in_cam, T* px) {
  const T x = x_in_cam[0] / x_in_cam[2];
  const T y = x_in_cam[1] / x_in_cam[2];
  T xd, yd;
  DistortNormalized(dist, num_dist, x, y, &xd, &yd);
  px[0] = intrinsics[0] * xd + intrinsics[2];
  px[1] = intrinsics[1] * yd + intrinsics[3];
}

}  // namespace mvcap
