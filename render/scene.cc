#include "render/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <stdexcept>

#include "render/floor_shadow.h"
#include "render/internal/pixel_rays.h"
#include "render/mesh_normals.h"
#include "render/procedural.h"
#include "render/sensor_noise.h"

namespace mvcap {
namespace {

constexpr uint64_t kFrameStream = 0xF4A3E5EED0000001ull;
constexpr uint64_t kPlateStream = 0xC1EA4B1A7E000002ull;

}  // namespace

void SceneRenderer::Options::Check() const {
  room.Check();
  lighting.Check();
  body.Check();
  raster.Check();
  if (!(noise_sigma >= 0) || !std::isfinite(noise_sigma))
    throw std::invalid_argument("SceneRenderer::Options: noise_sigma must be >= 0");
  if (room_supersampling < 1 || room_supersampling > 8)
    throw std::invalid_argument("SceneRenderer::Options: room_supersampling must lie in 1..8");
}

SceneRenderer::SceneRenderer(const Camera& camera, const Options& options)
    : camera_(camera), options_(options) {
  options_.Check();
  camera_.Check();
  const Eigen::Vector3d centre = camera_.CenterInWorld();
  if (!options_.room.Contains(centre))
    throw std::invalid_argument("SceneRenderer: camera '" + camera_.name +
                                "' is not inside the room");
  const int W = camera_.image_width, H = camera_.image_height;
  room_radiance_.create(H, W, CV_32FC3);
  floor_xy_.create(H, W, CV_32FC2);
  const Eigen::Matrix3d world_from_cam_R =
      camera_.cam_from_world.rotation.conjugate().toRotationMatrix();
  const PixelUndistorter undistort(camera_);
  const int ns = options_.room_supersampling;
  const Lighting& light = options_.lighting;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int y = 0; y < H; ++y) {
    Eigen::Vector2d guess = undistort.Guess(Eigen::Vector2d(0, y));
    Eigen::Vector2d centre_guess = guess;
    cv::Vec3f* rad = room_radiance_.ptr<cv::Vec3f>(y);
    cv::Vec2f* fxy = floor_xy_.ptr<cv::Vec2f>(y);
    for (int x = 0; x < W; ++x) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int j = 0; j < ns; ++j) {
        for (int i = 0; i < ns; ++i) {
          const Eigen::Vector2d px(x + (i + 0.5) / ns - 0.5, y + (j + 0.5) / ns - 0.5);
          guess = undistort.Normalized(px, guess);
          const Eigen::Vector3d dir =
              (world_from_cam_R * Eigen::Vector3d(guess.x(), guess.y(), 1.0)).normalized();
          const RoomHit hit = IntersectRoom(options_.room, centre, dir);
          if (hit.surface == RoomSurface::kNone) continue;
          sum += RoomAlbedoBgr(options_.room, hit) * light.Irradiance(hit.normal_in_world);
        }
      }
      const Eigen::Vector3d r = sum * (light.exposure / (ns * ns));
      rad[x] =
          cv::Vec3f(static_cast<float>(r[0]), static_cast<float>(r[1]), static_cast<float>(r[2]));
      // Floor point of the pixel-centre ray (for the shadow).
      centre_guess = undistort.Normalized(Eigen::Vector2d(x, y), centre_guess);
      const Eigen::Vector3d dir =
          (world_from_cam_R * Eigen::Vector3d(centre_guess.x(), centre_guess.y(), 1.0))
              .normalized();
      const RoomHit hit = IntersectRoom(options_.room, centre, dir);
      if (hit.surface == RoomSurface::kFloor)
        fxy[x] = cv::Vec2f(static_cast<float>(hit.x_in_world.x()),
                           static_cast<float>(hit.x_in_world.y()));
      else
        fxy[x] = cv::Vec2f(nan, nan);
    }
  }
}

void SceneRenderer::RenderRadiance(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                                   const Eigen::VectorXi& face_labels,
                                   const Eigen::MatrixX3d& texture_coords, cv::Mat* radiance,
                                   cv::Mat* silhouette, RasterBuffers* buffers) const {
  if (radiance == nullptr)
    throw std::invalid_argument("SceneRenderer::RenderRadiance: radiance is null");
  if (texture_coords.rows() != 0 && texture_coords.rows() != V.rows())
    throw std::invalid_argument(
        "SceneRenderer::RenderRadiance: texture_coords must be empty or #V x 3");
  const Lighting& light = options_.lighting;
  *radiance = room_radiance_.clone();  // never write into a caller-held view of the cache

  // Soft floor shadow.
  const FloorShadow shadow(V, F, light.shadow_lamp_in_world, light.shadow_blur_m);
  const Eigen::Vector4d bounds = shadow.BoundsM();
  const int W = camera_.image_width, H = camera_.image_height;
  if (bounds[0] <= bounds[2] && light.shadow_strength > 0) {
    for (int y = 0; y < H; ++y) {
      const cv::Vec2f* fxy = floor_xy_.ptr<cv::Vec2f>(y);
      cv::Vec3f* rad = radiance->ptr<cv::Vec3f>(y);
      for (int x = 0; x < W; ++x) {
        const float fx = fxy[x][0], fy = fxy[x][1];
        if (!(fx >= bounds[0] && fx <= bounds[2] && fy >= bounds[1] && fy <= bounds[3])) continue;
        const double s = shadow.At(fx, fy);
        if (s <= 0) continue;
        rad[x] *= static_cast<float>(1.0 - light.shadow_strength * s);
      }
    }
  }

  // The body.
  RasterBuffers local;
  RasterBuffers* rb = buffers ? buffers : &local;
  Rasterize(camera_, V, F, face_labels, options_.raster, rb);
  const Eigen::MatrixX3d N = ComputeVertexNormals(V, F);
  const Eigen::MatrixX3d& TC = texture_coords.rows() ? texture_coords : V;
  const Eigen::Vector3d centre = camera_.CenterInWorld();
  const bool with_labels = face_labels.size() > 0;
  const BodyAppearance& body = options_.body;
  for (int y = 0; y < H; ++y) {
    const int32_t* tri = rb->triangle_id.ptr<int32_t>(y);
    const cv::Vec2f* bary = rb->barycentric.ptr<cv::Vec2f>(y);
    cv::Vec3f* rad = radiance->ptr<cv::Vec3f>(y);
    for (int x = 0; x < W; ++x) {
      const int f = tri[x];
      if (f < 0) continue;
      const double b1 = bary[x][0], b2 = bary[x][1], b0 = 1.0 - b1 - b2;
      const int i0 = F(f, 0), i1 = F(f, 1), i2 = F(f, 2);
      Eigen::Vector3d n = b0 * N.row(i0) + b1 * N.row(i1) + b2 * N.row(i2);
      const Eigen::Vector3d p = b0 * V.row(i0) + b1 * V.row(i1) + b2 * V.row(i2);
      const Eigen::Vector3d tc = b0 * TC.row(i0) + b1 * TC.row(i1) + b2 * TC.row(i2);
      const double len = n.norm();
      if (len > 0) n /= len;
      if (n.dot(p - centre) > 0) n = -n;  // seen from behind (e.g. through a gap): light that side
      const Eigen::Vector3d albedo = body.AlbedoBgr(with_labels ? face_labels[f] : -1, tc);
      const Eigen::Vector3d r = albedo * (light.exposure * light.Irradiance(n));
      rad[x] =
          cv::Vec3f(static_cast<float>(r[0]), static_cast<float>(r[1]), static_cast<float>(r[2]));
    }
  }
  if (silhouette) cv::compare(rb->triangle_id, 0, *silhouette, cv::CMP_GE);
}

void SceneRenderer::RenderFrame(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                                const Eigen::VectorXi& face_labels,
                                const Eigen::MatrixX3d& texture_coords, uint64_t seed, cv::Mat* bgr,
                                cv::Mat* silhouette) const {
  if (bgr == nullptr) throw std::invalid_argument("SceneRenderer::RenderFrame: bgr is null");
  cv::Mat radiance;
  RenderRadiance(V, F, face_labels, texture_coords, &radiance, silhouette);
  *bgr = Expose(radiance, seed);
}

cv::Mat SceneRenderer::Expose(const cv::Mat& radiance, uint64_t seed) const {
  if (radiance.type() != CV_32FC3 || radiance.rows != camera_.image_height ||
      radiance.cols != camera_.image_width)
    throw std::invalid_argument(
        "SceneRenderer::Expose: radiance must be CV_32FC3 of the camera size");
  return ApplySensorNoise(radiance, options_.noise_sigma, HashMix64(seed ^ kFrameStream));
}

cv::Mat SceneRenderer::RenderCleanPlate(uint64_t seed) const {
  return ApplySensorNoise(room_radiance_, options_.noise_sigma, HashMix64(seed ^ kPlateStream));
}

}  // namespace mvcap
