// Texturing a body whose true surface colour is known: the fixture's template body in its rest
// pose, painted by a smooth colour function of the surface point, rendered exactly into the
// fixture's 8 cameras over a saturated red background. Textured from 7 cameras and rendered
// into the 8th, the result must match that camera's image; the background must not bleed onto
// the body; a camera with a wrong gain and offset must be corrected.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calibration/rig.h"
#include "deform/skinned_mesh.h"
#include "render/mesh_normals.h"
#include "render/rasterizer.h"
#include "texture/atlas.h"
#include "texture/colour_correction.h"
#include "texture/frame_colours.h"
#include "texture/static_fusion.h"
#include "texture/texel_map.h"
#include "texture/textured_render.h"
#include "texture/vertex_colour_baseline.h"

namespace mvcap {
namespace {

const std::filesystem::path kFixtures = MVCAP_TESTDATA_DIR;
const cv::Vec3b kBackground(0, 0, 255);  // BGR red: far from every body colour

/// The true colour of a surface point (BGR grey levels in [60, 196]): smooth, wavelengths of
/// 0.3-0.5 m, so neither the 480x360 cameras nor the atlas limit it much.
Eigen::Vector3d TrueColour(const Eigen::Vector3d& x) {
  return Eigen::Vector3d(128 + 68 * std::sin(2 * M_PI * x.z() / 0.5 + 0.3),
                         128 + 60 * std::sin(2 * M_PI * (x.x() + x.y()) / 0.4 + 1.1),
                         128 + 50 * std::cos(2 * M_PI * (x.x() - 0.5 * x.z()) / 0.3));
}

struct Scene {
  TriMesh body;
  Rig rig;
  std::vector<cv::Mat> images;
  Eigen::MatrixX3d N;
};

cv::Mat RenderTruth(const Camera& camera, const TriMesh& body, double gain, double offset) {
  RasterBuffers buffers;
  Rasterize(camera, body.V, body.F, Eigen::VectorXi(), RasterOptions(), &buffers);
  const cv::Mat X = InterpolateVertexAttribute(buffers, body.F, body.V);
  cv::Mat image(camera.image_height, camera.image_width, CV_8UC3);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      if (buffers.triangle_id.at<int>(y, x) < 0) {
        image.at<cv::Vec3b>(y, x) = kBackground;
        continue;
      }
      const cv::Vec3f p = X.at<cv::Vec3f>(y, x);
      const Eigen::Vector3d c =
          gain * TrueColour(Eigen::Vector3d(p[0], p[1], p[2])) + Eigen::Vector3d::Constant(offset);
      image.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uint8_t>(c[0]), cv::saturate_cast<uint8_t>(c[1]),
                    cv::saturate_cast<uint8_t>(c[2]));
    }
  return image;
}

Scene MakeScene(int odd_camera = -1, double gain = 1.0, double offset = 0.0) {
  Scene s;
  SkinnedMesh skinned;
  std::string error;
  EXPECT_TRUE(ReadSkinnedMesh((kFixtures / "bodies" / "template.ply").string(),
                              (kFixtures / "bodies" / "template.json").string(), &skinned, &error))
      << error;
  s.body = skinned.mesh;
  EXPECT_TRUE(ReadRig((kFixtures / "rig.yaml").string(), &s.rig, &error)) << error;
  for (size_t c = 0; c < s.rig.cameras.size(); ++c)
    s.images.push_back(RenderTruth(s.rig.cameras[c], s.body, int(c) == odd_camera ? gain : 1.0,
                                   int(c) == odd_camera ? offset : 0.0));
  s.N = ComputeVertexNormals(s.body.V, s.body.F);
  return s;
}

std::vector<CameraView> Views(const Scene& s, const std::vector<int>& cameras) {
  std::vector<CameraView> views(cameras.size());
  for (size_t k = 0; k < cameras.size(); ++k)
    PrepareView(s.rig.cameras[cameras[k]], s.images[cameras[k]], cv::Mat(), s.body.V, s.body.F, s.N,
                &views[k]);
  return views;
}

struct Textured {
  Atlas atlas;
  TexelMap map;
  FrameColours colours;
  cv::Mat image;
};

Textured TextureFrom(const Scene& s, const std::vector<CameraView>& views, ColourMethod method) {
  Textured t;
  AtlasOptions ao;
  ao.size_texels = 1024;
  t.atlas = BuildAtlas(s.body, {}, ao);
  t.map = BuildTexelMap(t.atlas, s.body.F.rows());
  FrameColourOptions fo;
  fo.method = method;
  ColourFrame(t.map, s.body.F, FaceAdjacency(s.body.F), views, fo, &t.colours);
  std::vector<Eigen::Vector3f> filled = t.colours.bgr;
  FillUntextured(t.map, t.colours.weight, &filled);
  std::vector<cv::Vec3b> bgr(t.map.size());
  for (int i = 0; i < t.map.size(); ++i) bgr[i] = ToBgr8(filled[i]);
  PaintAtlas(t.map, BuildPaddingPlan(t.map, 3.0), bgr, cv::Vec3b(0, 0, 0), &t.image);
  return t;
}

/// Per-texel error against the true colour of the texel's surface point (grey levels, mean over
/// channels), for textured texels.
std::vector<double> TexelErrors(const Scene& s, const Textured& t) {
  std::vector<double> err;
  for (int i = 0; i < t.map.size(); ++i) {
    if (!(t.colours.weight[i] > 0)) continue;
    const int f = t.map.face[i];
    const double b1 = t.map.b1[i], b2 = t.map.b2[i];
    const Eigen::Vector3d x = (1 - b1 - b2) * s.body.V.row(s.body.F(f, 0)) +
                              b1 * s.body.V.row(s.body.F(f, 1)) + b2 * s.body.V.row(s.body.F(f, 2));
    err.push_back((t.colours.bgr[i].cast<double>() - TrueColour(x)).cwiseAbs().mean());
  }
  return err;
}

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
}

/// The whole image's CameraView::boundary_px, computed as PrepareView documents it: the
/// distance transform (L2, 3x3) of mesh coverage ∩ silhouette minus occlusion edges (a depth
/// step over 5 cm between 4-neighbours, both pixels).
cv::Mat WholeImageBoundary(const RasterBuffers& raster, const cv::Mat& silhouette) {
  const cv::Mat& depth = raster.depth;
  cv::Mat inside = (raster.triangle_id >= 0) & (silhouette > 0);
  auto edge = [&](int y0, int x0, int y1, int x1) {
    const float a = depth.at<float>(y0, x0), b = depth.at<float>(y1, x1);
    if (std::isfinite(a) && std::isfinite(b) && std::abs(a - b) > 0.05f)
      inside.at<uint8_t>(y0, x0) = inside.at<uint8_t>(y1, x1) = 0;
  };
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      if (x + 1 < depth.cols) edge(y, x, y, x + 1);
      if (y + 1 < depth.rows) edge(y, x, y + 1, x);
    }
  cv::Mat distance;
  cv::distanceTransform(inside, distance, cv::DIST_L2, cv::DIST_MASK_3);
  return distance;
}

TEST(CameraView, BoundaryDistanceIsTheWholeImagesBitForBit) {
  const Scene s = MakeScene();
  cv::RNG rng(17);
  for (int shift_px : {0, 200, -200}) {  // the body whole, and cut by the right / left edge
    for (size_t c = 0; c < s.rig.cameras.size(); c += 3) {
      Camera camera = s.rig.cameras[c];
      camera.K(0, 2) += shift_px;
      // A silhouette with holes: coverage-independent blobs, so it cuts the body inside too.
      cv::Mat silhouette(camera.image_height, camera.image_width, CV_8U, cv::Scalar(255));
      for (int k = 0; k < 20; ++k) {
        // One draw per statement, in the order gcc evaluated them as arguments (radius, then y,
        // then x), so every compiler cuts the same holes.
        const int radius = rng.uniform(3, 15);
        const int y = rng.uniform(0, camera.image_height);
        const int x = rng.uniform(0, camera.image_width);
        cv::circle(silhouette, cv::Point(x, y), radius, cv::Scalar(0), cv::FILLED);
      }
      const cv::Mat image = RenderTruth(camera, s.body, 1.0, 0.0);
      CameraView view;
      PrepareView(camera, image, silhouette, s.body.V, s.body.F, s.N, &view);
      const cv::Mat expected = WholeImageBoundary(view.raster, silhouette);
      ASSERT_GT(cv::countNonZero(expected > 0), 100) << camera.name << " shift " << shift_px;
      EXPECT_EQ(cv::countNonZero(view.boundary_px != expected), 0)
          << camera.name << " shift " << shift_px;
    }
  }
}

TEST(Texturing, HeldOutCameraMatchesItsImage) {
  const Scene s = MakeScene();
  const std::vector<CameraView> views = Views(s, {0, 1, 2, 3, 4, 5, 6});
  for (ColourMethod method : {ColourMethod::kBlend, ColourMethod::kViewSelection}) {
    const Textured t = TextureFrom(s, views, method);
    cv::Mat rendered, mask;
    RenderTextured(s.rig.cameras[7], s.body.V, s.body.F, t.atlas, t.image, &rendered, &mask);
    const ImageComparison c = CompareInMask(rendered, s.images[7], mask);
    if (std::getenv("MVCAP_TEXTURE_TEST_DUMP")) {
      cv::Mat side;
      const cv::Rect box = cv::boundingRect(mask);
      cv::hconcat(rendered(box), s.images[7](box), side);
      cv::resize(side, side, cv::Size(), 3, 3, cv::INTER_NEAREST);
      cv::imwrite(std::string("/tmp/texture_test_") + ColourMethodName(method) + ".png", side);
      cv::imwrite("/tmp/texture_test_atlas.png", t.image);
    }
    // Noise-free images: the error is resampling (camera pixel -> texel -> cam07 pixel, two
    // bilinear steps at about 1 texel per pixel) of a colour field with gradients up to
    // 2 pi 68 / 0.5 m = 850 grey levels/m, about 6 grey levels per 7 mm pixel; plus rounding.
    constexpr double kMinPsnrDb = 30.0;
    EXPECT_GT(c.psnr_db, kMinPsnrDb) << ColourMethodName(method);
    EXPECT_GT(c.ssim, 0.9) << ColourMethodName(method);
    EXPECT_GT(c.pixels, 4000);  // the body covers about 5300 px of cam07
  }
}

TEST(Texturing, BackgroundDoesNotBleedOntoTheBody) {
  const Scene s = MakeScene();
  const Textured t = TextureFrom(s, Views(s, {0, 1, 2, 3, 4, 5, 6, 7}), ColourMethod::kBlend);
  const std::vector<double> err = TexelErrors(s, t);
  ASSERT_GT(err.size(), 100000u);
  // The red background is >= 60 grey levels from every body colour in R and >= 60 in B: a texel
  // that took even a quarter of a background pixel would be off by >= 15 grey levels.
  EXPECT_LT(Percentile(err, 0.5), 3.0);
  EXPECT_LT(Percentile(err, 0.999), 15.0);
  // Most texels the cameras see get colour: the rest pose has the arms away from the body.
  int seen = 0, textured = 0;
  for (int i = 0; i < t.map.num_interior; ++i)
    seen += t.colours.seen[i], textured += t.colours.seen[i] && t.colours.weight[i] > 0;
  // Rims seen only within 1.5 px of a silhouette (grazing) stay untextured in one frame.
  EXPECT_GT(double(textured) / seen, 0.9);
}

/// Corrections estimated from all 8 views of a scene.
std::vector<ColourCorrection> Correct(const Scene& s, ColourCorrectionSummary* summary) {
  const std::vector<CameraView> views = Views(s, {0, 1, 2, 3, 4, 5, 6, 7});
  AtlasOptions ao;
  ao.size_texels = 512;
  const TexelMap map = BuildTexelMap(BuildAtlas(s.body, {}, ao), s.body.F.rows());
  std::vector<Correspondence> points;
  CollectCorrespondences(map, s.body.F, views, ViewWeightOptions(), 3, &points);
  EXPECT_GT(points.size(), 1000u);
  return EstimateColourCorrection(points, 8, ColourCorrectionOptions(), summary);
}

TEST(ColourCorrection, RecoversAnInjectedGainAndOffset) {
  constexpr double kGain = 1.15, kOffset = -12.0;
  constexpr int kOdd = 2;
  ColourCorrectionSummary clean, summary;
  Correct(MakeScene(), &clean);  // the floor: resampling differences between equal cameras
  const std::vector<ColourCorrection> corr = Correct(MakeScene(kOdd, kGain, kOffset), &summary);
  // The odd camera's corrected colour g * (kGain x + kOffset) + o must equal the others' g' x + o'.
  double other_gain = 0;
  for (int c = 0; c < 8; ++c)
    if (c != kOdd) other_gain += corr[c].gain.mean() / 7;
  // Tolerance: 8-bit rounding and resampling differences between views (about 2 grey levels
  // over a 130 grey level range) bias the gain by about 2%.
  constexpr double kGainTolerance = 0.03;
  EXPECT_NEAR(corr[kOdd].gain.mean() * kGain / other_gain, 1.0, kGainTolerance);
  // After correction the cameras disagree no more than equal cameras do (within 25%).
  EXPECT_GT(summary.rms_before, 1.5 * clean.rms_before) << summary.BriefReport();
  EXPECT_LT(summary.rms_after, 1.25 * clean.rms_before)
      << summary.BriefReport() << " clean " << clean.BriefReport();
}

TEST(Baseline, VertexColoursComeFromAVisibleCamera) {
  const Scene s = MakeScene();
  const Eigen::MatrixX3d vc = BestCameraVertexColours(Views(s, {0, 1, 2, 3, 4, 5, 6, 7}),
                                                      s.body.V.rows(), ViewWeightOptions());
  int coloured = 0;
  double err = 0;
  for (int i = 0; i < vc.rows(); ++i) {
    if (vc.row(i).isZero()) continue;
    ++coloured;
    err += (vc.row(i).transpose() - TrueColour(s.body.V.row(i).transpose())).cwiseAbs().mean();
  }
  EXPECT_GT(coloured, 0.85 * vc.rows());  // soles, crown, armpits: only grazing views
  EXPECT_LT(err / coloured, 5.0);         // bilinear at the vertex, away from the background
}

}  // namespace
}  // namespace mvcap
