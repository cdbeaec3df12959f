#include "tracking/floor_shadow.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "studio/ring_rig.h"
#include "tracking/background_model.h"
#include "tracking/multi_view_silhouettes.h"
#include "tracking/silhouette.h"

namespace mvcap {
namespace {

// A ray-cast scene seen by a ring of cameras: a tiled floor (world z = 0), lit by a sun, and a
// performer standing on it, a vertical cylinder with legs and a red torso. The sun casts the
// cylinder's shadow on the tiles.
constexpr double kRadiusM = 0.15, kLegTopM = 0.8, kTopM = 1.6;
constexpr double kNoiseSigma = 2.0;  // grey levels per channel, injected

// How the shadow and the legs look.
struct Look {
  float shadow_ratio;  // the shadow's darkening
  cv::Vec3f leg_bgr;   // the legs' colour
};
// The legs have the floor's colour darkened as deep as the cast shadow (camouflage: locally,
// legs and shadow look alike); the shadow 0.7 (within one camera's shadow range).
const Look kCamouflage{0.7f, cv::Vec3f(150, 170, 190) * 0.5f};
// A sun's shadow lit by the sky, 0.28 (darker than one camera's shadow range, 0.4), and navy
// trousers of ratio 0.21 against the lit tiles, whose colour differs from the floor's by 0.07
// of the lit tile's |B| but by 0.35 of their own.
const Look kDarkShadow{0.28f, cv::Vec3f(50, 30, 30)};
const Eigen::Vector3d kToSun = Eigen::Vector3d(1.0, 0.5, 1.1).normalized();

// Smallest t > 0 where origin + t dir meets the cylinder (side or top cap).
std::optional<double> HitCylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  std::optional<double> best;
  const double a = d.x() * d.x() + d.y() * d.y(), b = 2 * (o.x() * d.x() + o.y() * d.y());
  const double c = o.x() * o.x() + o.y() * o.y() - kRadiusM * kRadiusM;
  const double disc = b * b - 4 * a * c;
  if (a > 1e-12 && disc >= 0) {
    for (const double t : {(-b - std::sqrt(disc)) / (2 * a), (-b + std::sqrt(disc)) / (2 * a)}) {
      const double z = o.z() + t * d.z();
      if (t > 1e-6 && z >= 0 && z <= kTopM) {
        best = t;
        break;
      }
    }
  }
  if (std::abs(d.z()) > 1e-12) {
    const double t = (kTopM - o.z()) / d.z();
    const Eigen::Vector3d p = o + t * d;
    if (t > 1e-6 && p.head<2>().norm() <= kRadiusM && (!best || t < *best)) best = t;
  }
  return best;
}

// The lit floor's colour (BGR) at (x, y): 0.3 m tiles with seeded grey shades, 2 cm grout.
cv::Vec3f Floor(double x, double y) {
  const double tile = 0.3, grout = 0.02;
  const double fx = x / tile - std::floor(x / tile), fy = y / tile - std::floor(y / tile);
  if (fx * tile < grout || fy * tile < grout) return {70, 75, 80};
  // Through int64: a negative double converted straight to an unsigned type is undefined
  // (UBSan); int64 -> uint64 wraps, as gcc's conversion did.
  const uint64_t h = static_cast<uint64_t>(
      static_cast<int64_t>(std::floor(x / tile) * 7349 + std::floor(y / tile) * 1913 + 100000));
  const float shade = static_cast<float>((h * 2654435761ull >> 7) % 41) - 20.0f;
  return {150 + shade, 170 + shade, 190 + shade};
}

struct View {
  cv::Mat plate, frame, truth, shadow;  // shadow: floor pixels in the cast shadow
  cv::Mat legs;                         // the truth's pixels of the legs
};

// Renders one camera's plate and frame (seeded noise) and the exact masks.
View Render(const Camera& cam, const Look& look, uint64_t seed) {
  View v;
  const int w = cam.image_width, h = cam.image_height;
  cv::Mat plate(h, w, CV_32FC3), frame(h, w, CV_32FC3);
  v.truth = cv::Mat::zeros(h, w, CV_8U);
  v.shadow = cv::Mat::zeros(h, w, CV_8U);
  v.legs = cv::Mat::zeros(h, w, CV_8U);
  const Eigen::Vector3d o = cam.CenterInWorld();
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const Eigen::Vector3d d = cam.RayInWorld(Eigen::Vector2d(c, r));
      cv::Vec3f lit(200, 200, 200);  // the far wall where the ray misses the floor
      if (d.z() < 0) {
        const Eigen::Vector3d p = o + (-o.z() / d.z()) * d;
        lit = Floor(p.x(), p.y());
      }
      plate.at<cv::Vec3f>(r, c) = lit;
      const auto hit = HitCylinder(o, d);
      if (hit) {
        const double z = o.z() + *hit * d.z();
        frame.at<cv::Vec3f>(r, c) = z < kLegTopM ? look.leg_bgr : cv::Vec3f(40, 70, 200);
        v.truth.at<uchar>(r, c) = 255;
        if (z < kLegTopM) v.legs.at<uchar>(r, c) = 255;
        continue;
      }
      cv::Vec3f seen = lit;
      if (d.z() < 0) {
        const Eigen::Vector3d p = o + (-o.z() / d.z()) * d;
        if (HitCylinder(p, kToSun)) {
          seen *= look.shadow_ratio;
          v.shadow.at<uchar>(r, c) = 255;
        }
      }
      frame.at<cv::Vec3f>(r, c) = seen;
    }
  cv::RNG rng(seed);
  for (cv::Mat* img : {&plate, &frame}) {
    cv::Mat noise(h, w, CV_32FC3);
    rng.fill(noise, cv::RNG::NORMAL, 0, kNoiseSigma);
    *img += noise;
  }
  plate.convertTo(v.plate, CV_8UC3);
  frame.convertTo(v.frame, CV_8UC3);
  return v;
}

struct Scene {
  std::vector<Camera> cameras;
  std::vector<View> views;
  std::vector<BackgroundModel> backgrounds;
  std::vector<cv::Mat> frames;
};

Scene MakeScene(const Look& look) {
  RingRigOptions ro;
  ro.num_cameras = 6;
  ro.image_width = 320;
  ro.image_height = 240;
  ro.focal_px = 280;
  // Cameras above the performer's waist: the floor points behind the legs lie within a few
  // metres, in the other cameras' views (a camera at leg height sees the floor behind them
  // only at grazing distances, where the test has no votes).
  ro.min_height_m = 1.8;
  ro.max_height_m = 2.4;
  Scene s;
  s.cameras = MakeRingRig(ro).cameras;
  for (size_t i = 0; i < s.cameras.size(); ++i) {
    s.views.push_back(Render(s.cameras[i], look, 100 + i));
    s.backgrounds.push_back(BackgroundFromPlate(s.views.back().plate));
    s.frames.push_back(s.views.back().frame);
  }
  return s;
}

const Scene& TheScene() {
  static const Scene scene = MakeScene(kCamouflage);
  return scene;
}

double Share(const cv::Mat& of, const cv::Mat& in) {
  return cv::countNonZero(of & in) / std::max(1.0, static_cast<double>(cv::countNonZero(in)));
}

// The legs are as dark as the shadow and keep the floor's chroma: each camera alone calls
// most of them shadow. The other cameras see the floor points behind the legs lit, and the
// shadow's floor points darkened by the same ratio: with the floor test every camera finds
// the whole performer and none of the shadow.
TEST(FloorShadowTest, FindsLegsAsDarkAsTheShadowAndDropsTheShadow) {
  const Scene& s = TheScene();
  SilhouetteOptions single;
  single.floor_shadow.enabled = false;
  MultiViewSilhouettes alone(s.backgrounds, {}, single);
  MultiViewSilhouettes together(s.backgrounds, s.cameras, SilhouetteOptions());
  ASSERT_FALSE(alone.uses_floor_test());
  ASSERT_TRUE(together.uses_floor_test());
  std::vector<cv::Mat> masks_alone, masks_together;
  alone.Extract(s.frames, &masks_alone);
  together.Extract(s.frames, &masks_together);
  for (size_t i = 0; i < s.cameras.size(); ++i) {
    const View& v = s.views[i];
    SCOPED_TRACE(s.cameras[i].name);
    // Alone, most of the legs (40% of the mask) go as shadow. With no false positives, losing a
    // share f of the legs leaves IoU 1 - 0.4 f, so IoU < 0.72 means more than 70% of them went.
    // Measured 0.55-0.62, the same to 6 digits with gcc 12 and clang 14 (ASan build). Clang once
    // gave 0.685 on cam03: the ring rig drew its look-at offsets as one call's two arguments,
    // whose order C++ leaves open, so each compiler placed the cameras differently.
    EXPECT_LT(MaskIoU(masks_alone[i], v.truth), 0.72);
    // Together the legs come back but for their lowest 10-15 cm: there the floor point behind
    // a leg is hidden from the other cameras by the leg itself, whose colour votes for the
    // shadow. Measured 0.83-0.92; noise-free edges otherwise.
    const double together_iou = MaskIoU(masks_together[i], v.truth);
    std::printf("  %s: IoU alone %.6f, with the floor test %.6f\n", s.cameras[i].name.c_str(),
                MaskIoU(masks_alone[i], v.truth), together_iou);
    EXPECT_GT(together_iou, 0.80);
    EXPECT_GT(together_iou - MaskIoU(masks_alone[i], v.truth), 0.2);
    // The cast shadow stays out (where the camera sees enough of it to tell; shadow pixels
    // touching the legs may stay in the refinement's band).
    if (cv::countNonZero(v.shadow) > 200) {
      EXPECT_LT(Share(masks_together[i], v.shadow), 0.05);
    }
  }
}

// A shadow darker than one camera's shadow range (0.28 < shadow_min_brightness 0.4) over the
// tiles, and dark navy trousers of a similar ratio (0.21) that keep the floor's chroma relative
// to the lit |B| (0.07) but not relative to their own colour (0.35). The floor test's dark range
// drops the shadow; its hue test, relative to the pixel's own colour, keeps the trousers.
TEST(FloorShadowTest, DropsAShadowDarkerThanOneCameraAcceptsAndKeepsDarkTrousers) {
  const Scene s = MakeScene(kDarkShadow);
  SilhouetteOptions lit_range;  // the floor test limited to one camera's shadow range
  lit_range.floor_shadow.darkest_shadow_ratio = lit_range.shadow_min_brightness;
  SilhouetteOptions no_hue;  // the dark range with a hue test loose enough for navy
  no_hue.floor_shadow.max_dark_hue_shift = 0.5;
  std::vector<cv::Mat> masks_lit, masks_no_hue, masks;
  MultiViewSilhouettes(s.backgrounds, s.cameras, lit_range).Extract(s.frames, &masks_lit);
  MultiViewSilhouettes(s.backgrounds, s.cameras, no_hue).Extract(s.frames, &masks_no_hue);
  MultiViewSilhouettes(s.backgrounds, s.cameras, SilhouetteOptions()).Extract(s.frames, &masks);
  for (size_t i = 0; i < s.cameras.size(); ++i) {
    const View& v = s.views[i];
    SCOPED_TRACE(s.cameras[i].name);
    const bool sees_shadow = cv::countNonZero(v.shadow) > 200;
    // One camera's shadow range keeps the whole shadow (measured share 1.0, IoU 0.62-0.77).
    if (sees_shadow) {
      EXPECT_GT(Share(masks_lit[i], v.shadow), 0.9);
    }
    // The dark range drops it but for the refinement's band along the legs (measured share
    // 0.017-0.038) and keeps the trousers (0.998-1.0; IoU 0.985-0.991, noise-free edges).
    if (sees_shadow) {
      EXPECT_LT(Share(masks[i], v.shadow), 0.06);
    }
    EXPECT_GT(Share(masks[i], v.legs), 0.98);
    EXPECT_GT(MaskIoU(masks[i], v.truth), 0.97);
    // Without the hue test relative to the pixel's own colour the trousers go as shadow where
    // another camera sees their floor point in the shadow or hidden by the other leg (measured
    // share of the legs kept 0.40-0.92).
    EXPECT_LT(Share(masks_no_hue[i], v.legs), 0.95);
  }
}

// A camera without a frame neither votes nor gets a mask; the others still find the performer.
TEST(FloorShadowTest, MissingFrameGivesNoVoteAndAnEmptyMask) {
  const Scene& s = TheScene();
  MultiViewSilhouettes together(s.backgrounds, s.cameras, SilhouetteOptions());
  std::vector<cv::Mat> frames = s.frames;
  frames[2] = cv::Mat();
  std::vector<cv::Mat> masks;
  std::vector<int> found;
  together.Extract(frames, &masks, &found);
  EXPECT_TRUE(masks[2].empty());
  EXPECT_FALSE(found[2]);
  for (size_t i = 0; i < s.cameras.size(); ++i)
    if (i != 2) {
      EXPECT_GT(MaskIoU(masks[i], s.views[i].truth), 0.75) << s.cameras[i].name;  // 5 votes
    }
}

TEST(FloorShadowTest, RejectsMismatchedInputs) {
  const Scene& s = TheScene();
  EXPECT_THROW(FloorShadowTest({s.cameras[0]}, FloorShadowOptions(), 0.4), std::invalid_argument);
  FloorShadowOptions bad;
  bad.min_votes = 0;
  EXPECT_THROW(FloorShadowTest(s.cameras, bad, 0.4), std::invalid_argument);
  std::vector<Camera> fewer(s.cameras.begin(), s.cameras.end() - 1);
  EXPECT_THROW(MultiViewSilhouettes(s.backgrounds, fewer, SilhouetteOptions()),
               std::invalid_argument);
  MultiViewSilhouettes together(s.backgrounds, s.cameras, SilhouetteOptions());
  std::vector<cv::Mat> masks;
  EXPECT_THROW(together.Extract({s.frames[0]}, &masks), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
