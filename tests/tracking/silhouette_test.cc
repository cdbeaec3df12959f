#include "tracking/silhouette.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "tracking/background_model.h"

namespace mvcap {
namespace {

constexpr int kW = 320, kH = 240;
constexpr double kNoiseSigma = 3.0;  // grey levels, injected per channel

// A textured room: colour gradient plus seeded blobs. Each draw is its own statement: the
// order in which a call's arguments are evaluated is unspecified (gcc goes right to left, clang
// left to right), and drawing inside one call gave each compiler a different room.
cv::Mat MakeBackground(uint64_t seed) {
  std::mt19937_64 rng(seed);
  cv::Mat bg(kH, kW, CV_8UC3);
  for (int r = 0; r < kH; ++r)
    for (int c = 0; c < kW; ++c)
      bg.at<cv::Vec3b>(r, c) = cv::Vec3b(60 + c / 4, 90 + r / 4, 120 + (r + c) / 8);
  std::uniform_int_distribution<int> x(0, kW - 1), y(0, kH - 1), col(40, 220), rad(5, 25);
  for (int i = 0; i < 40; ++i) {
    const cv::Point centre{x(rng), y(rng)};  // a braced list is evaluated left to right
    const int radius = rad(rng);
    const int b = col(rng), g = col(rng), r = col(rng);
    cv::circle(bg, centre, radius, cv::Scalar(b, g, r), -1);
  }
  return bg;
}

// The performer: a torso, head and limbs in a colour unlike the room.
cv::Mat PerformerMask(int dx) {
  cv::Mat m = cv::Mat::zeros(kH, kW, CV_8U);
  cv::ellipse(m, {160 + dx, 110}, {22, 45}, 0, 0, 360, 255, -1);
  cv::circle(m, {160 + dx, 52}, 14, 255, -1);
  cv::line(m, {145 + dx, 150}, {135 + dx, 220}, 255, 12);
  cv::line(m, {175 + dx, 150}, {185 + dx, 220}, 255, 12);
  cv::line(m, {140 + dx, 80}, {110 + dx, 140}, 255, 9);
  cv::line(m, {180 + dx, 80}, {210 + dx, 140}, 255, 9);
  return m;
}

cv::Mat Compose(const cv::Mat& bg, const cv::Mat& performer, const cv::Mat& shadow, uint64_t seed) {
  cv::Mat img;
  bg.convertTo(img, CV_32FC3);
  for (int r = 0; r < kH; ++r)
    for (int c = 0; c < kW; ++c) {
      cv::Vec3f& p = img.at<cv::Vec3f>(r, c);
      if (!shadow.empty() && shadow.at<uchar>(r, c)) p *= 0.55f;
      if (performer.at<uchar>(r, c)) p = cv::Vec3f(200, 70 + r / 8, 40);  // lit clothing
    }
  cv::Mat noise(kH, kW, CV_32FC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, kNoiseSigma);
  img += noise;
  cv::Mat out;
  img.convertTo(out, CV_8UC3);
  return out;
}

cv::Mat ShadowMask(int dx) {
  cv::Mat s = cv::Mat::zeros(kH, kW, CV_8U);
  cv::ellipse(s, {200 + dx, 225}, {60, 12}, 0, 0, 360, 255, -1);
  return s;
}

// A tiled floor (bright tiles with dark grout every 16 px and seeded per-tile shades), the
// texture a cast shadow keeps.
cv::Mat TiledFloor(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> shade(-25, 25);
  cv::Mat bg(kH, kW, CV_8UC3);
  for (int ty = 0; ty < kH; ty += 16)
    for (int tx = 0; tx < kW; tx += 16) {
      const int s = shade(rng);
      bg(cv::Rect(tx, ty, 16, 16)).setTo(cv::Scalar(150 + s, 170 + s, 190 + s));
    }
  for (int y = 0; y < kH; y += 16) bg.row(y).setTo(cv::Scalar(70, 75, 80));
  for (int x = 0; x < kW; x += 16) bg.col(x).setTo(cv::Scalar(70, 75, 80));
  return bg;
}

// A shadow lit by a bluish sky: each channel darkened by its own factor (a chroma shift the
// colour test alone calls foreground), over a tiled floor; the performer's clothes are as
// dark as the shadow. The correlation test removes the shadow and keeps the legs; with it off,
// the shadow stays foreground.
TEST(SilhouetteExtractor, RemovesTintedShadowsOverTexturedFloors) {
  const cv::Mat floor = TiledFloor(5);
  const auto compose = [&](bool with_performer, uint64_t seed) {
    cv::Mat img;
    floor.convertTo(img, CV_32FC3);
    const cv::Mat legs = PerformerMask(0), shadow = ShadowMask(0);
    for (int r = 0; r < kH; ++r)
      for (int c = 0; c < kW; ++c) {
        cv::Vec3f& p = img.at<cv::Vec3f>(r, c);
        if (!with_performer) continue;
        if (shadow.at<uchar>(r, c))
          p = cv::Vec3f(p[0] * 0.80f, p[1] * 0.62f, p[2] * 0.50f);  // BGR: blue kept most
        if (legs.at<uchar>(r, c)) p = cv::Vec3f(90, 100, 140);      // brown clothes, shadow-dark
      }
    cv::Mat noise(kH, kW, CV_32FC3);
    cv::RNG rng(seed);
    rng.fill(noise, cv::RNG::NORMAL, 0, kNoiseSigma);
    img += noise;
    cv::Mat out;
    img.convertTo(out, CV_8UC3);
    return out;
  };
  const BackgroundModel bg = BackgroundFromPlate(compose(false, 21));
  const cv::Mat frame = compose(true, 22);
  const cv::Mat truth = PerformerMask(0);
  const cv::Mat shadow_only = ShadowMask(0) & ~truth;
  SilhouetteOptions on;
  SilhouetteOptions off;
  off.shadow_ncc_min = 1;
  cv::Mat mask_on, mask_off;
  SilhouetteExtractor(bg, on).Extract(frame, &mask_on);
  SilhouetteExtractor(bg, off).Extract(frame, &mask_off);
  const double shadow_px = cv::countNonZero(shadow_only);
  const double kept_on = cv::countNonZero(mask_on & shadow_only) / shadow_px;
  const double kept_off = cv::countNonZero(mask_off & shadow_only) / shadow_px;
  // Where the 5x5 window lies inside one tile it sees no grout: the background is flat there and
  // the colour test decides by design. Such pixels mostly go as specks in the opening; those
  // touching the legs stay (measured: 5.7% of the shadow; without the correlation test > 50%).
  constexpr double kMaxShadowKept = 0.10;
  EXPECT_LT(kept_on, kMaxShadowKept);
  EXPECT_GT(kept_off, 0.5) << "the colour test alone must call this shadow foreground";
  // The legs and body are found as well as without the shadow: IoU at the test's usual bound.
  EXPECT_GT(MaskIoU(mask_on, truth), 0.95);
}

TEST(BackgroundModel, PlateNoiseEstimateMatchesInjectedNoise) {
  // A flat plate with known noise: the estimate is within 15% of sigma.
  cv::Mat flat(kH, kW, CV_8UC3, cv::Scalar(100, 120, 140));
  const cv::Mat plate = Compose(flat, cv::Mat::zeros(kH, kW, CV_8U), cv::Mat(), 3);
  const BackgroundModel bg = BackgroundFromPlate(plate);
  EXPECT_EQ(bg.source, "plate");
  EXPECT_NEAR(bg.noise_sigma, kNoiseSigma, 0.15 * kNoiseSigma);
}

TEST(SilhouetteExtractor, SeparatesPerformerFromShadowAndNoise) {
  const cv::Mat room = MakeBackground(7);
  const cv::Mat plate = Compose(room, cv::Mat::zeros(kH, kW, CV_8U), cv::Mat(), 11);
  const cv::Mat truth = PerformerMask(0);
  const cv::Mat shadow = ShadowMask(0);
  const cv::Mat frame = Compose(room, truth, shadow, 12);
  SilhouetteExtractor extractor(BackgroundFromPlate(plate), SilhouetteOptions());
  cv::Mat mask;
  SilhouetteStats stats;
  ASSERT_TRUE(extractor.Extract(frame, &mask, &stats));
  // Errors are confined to the one-pixel boundary of the drawn shapes and the opening of
  // thin limbs: 0.95 leaves that margin.
  constexpr double kMinIoU = 0.95;
  EXPECT_GT(MaskIoU(mask, truth), kMinIoU);
  // Shadow pixels outside the performer stay background.
  cv::Mat shadow_only = shadow & ~truth;
  const int shadow_px = cv::countNonZero(shadow_only);
  const int shadow_in_mask = cv::countNonZero(shadow_only & mask);
  EXPECT_LT(shadow_in_mask, 0.02 * shadow_px) << "shadow pixels classified as performer";
  EXPECT_GT(stats.shadow_px, 0.8 * shadow_px);
  // The noise estimated in the frame (plate noise + frame noise: sqrt(2) sigma) is recovered.
  EXPECT_NEAR(stats.noise_sigma, std::sqrt(2.0) * kNoiseSigma, 0.25 * kNoiseSigma);
  EXPECT_EQ(stats.kept_components, 1);
}

TEST(SilhouetteExtractor, TemporalMedianRemovesAMovingPerformer) {
  const cv::Mat room = MakeBackground(8);
  std::vector<cv::Mat> frames;
  for (int i = 0; i < 9; ++i)
    frames.push_back(
        Compose(room, PerformerMask(-120 + 30 * i), ShadowMask(-120 + 30 * i), 100 + i));
  const BackgroundModel bg = BackgroundFromMedian(frames);
  EXPECT_EQ(bg.source, "median");
  SilhouetteExtractor extractor(bg, SilhouetteOptions());
  cv::Mat mask;
  ASSERT_TRUE(extractor.Extract(frames[4], &mask));
  // The median of 9 noisy samples is less noisy than a plate, but the performer overlaps
  // itself in neighbouring frames at its edges: a slightly lower bound than with a plate.
  constexpr double kMinIoU = 0.93;
  EXPECT_GT(MaskIoU(mask, PerformerMask(0)), kMinIoU);
}

TEST(SilhouetteExtractor, EmptySceneGivesEmptySilhouette) {
  const cv::Mat room = MakeBackground(9);
  const cv::Mat plate = Compose(room, cv::Mat::zeros(kH, kW, CV_8U), cv::Mat(), 1);
  const cv::Mat frame = Compose(room, cv::Mat::zeros(kH, kW, CV_8U), ShadowMask(0), 2);
  SilhouetteExtractor extractor(BackgroundFromPlate(plate), SilhouetteOptions());
  cv::Mat mask;
  SilhouetteStats stats;
  EXPECT_FALSE(extractor.Extract(frame, &mask, &stats));
  EXPECT_EQ(cv::countNonZero(mask), 0);
  EXPECT_EQ(stats.silhouette_px, 0);
}

// A wooden floor: the base colour with a fine, strong grain (rows of random tone, 1-2 px).
cv::Mat GrainFloor(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> tone(0.8f, 1.2f);
  cv::Mat bg(kH, kW, CV_8UC3);
  for (int r = 0; r < kH; ++r) {
    const float row_tone = tone(rng);
    for (int c = 0; c < kW; ++c) {
      const float g = row_tone * tone(rng);
      bg.at<cv::Vec3b>(r, c) =
          cv::Vec3b(cv::saturate_cast<uchar>(70 * g), cv::saturate_cast<uchar>(105 * g),
                    cv::saturate_cast<uchar>(145 * g));
    }
  }
  return bg;
}

// Frame over the floor: `skin` pixels take a smooth colour with the floor's chroma at 0.8 of
// its mean brightness (a shadow by colour alone), `shadow` (0..1, soft) darkens the floor.
cv::Mat SkinOverFloor(const cv::Mat& floor, const cv::Mat& skin, const cv::Mat& shadow01,
                      uint64_t seed) {
  cv::Mat img;
  floor.convertTo(img, CV_32FC3);
  for (int r = 0; r < kH; ++r)
    for (int c = 0; c < kW; ++c) {
      cv::Vec3f& p = img.at<cv::Vec3f>(r, c);
      if (!shadow01.empty()) p *= 1.0f - 0.45f * shadow01.at<float>(r, c);
      if (skin.at<uchar>(r, c)) p = cv::Vec3f(0.8f * 70, 0.8f * 105, 0.8f * 145);
    }
  cv::Mat noise(kH, kW, CV_32FC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, kNoiseSigma);
  img += noise;
  cv::Mat out;
  img.convertTo(out, CV_8UC3);
  return out;
}

TEST(SilhouetteExtractor, TextureTestFindsForegroundWithTheBackgroundsChroma) {
  const cv::Mat floor = GrainFloor(21);
  const cv::Mat plate = SkinOverFloor(floor, cv::Mat::zeros(kH, kW, CV_8U), cv::Mat(), 22);
  // The performer: a torso in a colour unlike the floor, and an arm in the floor's chroma.
  cv::Mat clothing = cv::Mat::zeros(kH, kW, CV_8U), arm = clothing.clone();
  cv::ellipse(clothing, {160, 120}, {25, 60}, 0, 0, 360, 255, -1);
  cv::line(arm, {185, 100}, {250, 150}, 255, 9);
  arm &= ~clothing;
  // A soft shadow (Gaussian penumbra of 4 px) away from the performer.
  cv::Mat shadow = cv::Mat::zeros(kH, kW, CV_32F);
  cv::ellipse(shadow, {90, 200}, {45, 15}, 0, 0, 360, 1.0, -1);
  cv::GaussianBlur(shadow, shadow, cv::Size(0, 0), 4.0);
  cv::Mat frame = SkinOverFloor(floor, arm, shadow, 23);
  frame.setTo(cv::Scalar(200, 80, 40), clothing);
  const cv::Mat truth = clothing | arm;

  SilhouetteOptions colour_only;
  colour_only.shadow_texture_radius_px = 0;
  cv::Mat without, with;
  ASSERT_TRUE(
      SilhouetteExtractor(BackgroundFromPlate(plate), colour_only).Extract(frame, &without));
  ASSERT_TRUE(
      SilhouetteExtractor(BackgroundFromPlate(plate), SilhouetteOptions()).Extract(frame, &with));
  const int arm_px = cv::countNonZero(arm);
  // By colour alone the arm is a shadow (its chroma is the floor's, it is darker): most of it
  // is lost. The texture test finds it: the floor's grain is in the ratio to the plate.
  EXPECT_LT(cv::countNonZero(without & arm), 0.5 * arm_px);
  // Less its ends, noise specks and edge pixels whose correlation window straddles the grain
  // (the shadow correlation test calls a few of them shadow: 85.4% kept with it, 86% without).
  EXPECT_GT(cv::countNonZero(with & arm), 0.84 * arm_px);
  // The soft shadow stays background (its ratio is smooth): at most its few noise pixels.
  const cv::Mat in_shadow = (shadow > 0.2f) & ~truth;
  EXPECT_LT(cv::countNonZero(with & in_shadow), 0.01 * cv::countNonZero(in_shadow));
  constexpr double kMinIoU = 0.95;  // the edges of the arm line and the noise, as above
  EXPECT_GT(MaskIoU(with, truth), kMinIoU);
}

// 4:2:0 chroma subsampling as in JPEG/MJPEG: chroma averaged over 2x2 blocks, upsampled back.
cv::Mat SubsampleChroma(const cv::Mat& bgr) {
  cv::Mat ycc, small, up;
  cv::cvtColor(bgr, ycc, cv::COLOR_BGR2YCrCb);
  std::vector<cv::Mat> ch;
  cv::split(ycc, ch);
  for (int k = 1; k < 3; ++k) {
    cv::resize(ch[k], small, cv::Size(kW / 2, kH / 2), 0, 0, cv::INTER_AREA);
    cv::resize(small, ch[k], cv::Size(kW, kH), 0, 0, cv::INTER_LINEAR);
  }
  cv::merge(ch, ycc);
  cv::Mat out;
  cv::cvtColor(ycc, out, cv::COLOR_YCrCb2BGR);
  return out;
}

TEST(SilhouetteExtractor, BoundaryRefinementUndoesChromaSmear) {
  // Measured over rooms 31-51 (one performer, noise seeds 32 and 33; gcc and clang give the
  // same rooms): coarse IoU 0.77-0.86, refined 0.961-0.991 in 20 rooms and 0.920 in room 31,
  // whose refined mask misses 431 of the performer's 7372 pixels (0-1 in the others; which edge
  // of room 31 loses them was not traced). The refinement gained 0.12-0.15 in every room. The
  // test runs five rooms, room 31 the first of them.
  constexpr int kFirstRoom = 31, kRooms = 5;
  constexpr double kMinGain = 0.05;            // measured at least 0.12
  constexpr double kMinRefinedIoU = 0.90;      // every room; measured at least 0.920 (room 31)
  constexpr double kMinMeanRefinedIoU = 0.96;  // measured 0.970 over these five, 0.979 over 21
  const cv::Mat truth = PerformerMask(0);
  double sum_refined = 0;
  for (int room_seed = kFirstRoom; room_seed < kFirstRoom + kRooms; ++room_seed) {
    const cv::Mat room = MakeBackground(room_seed);
    const cv::Mat plate = Compose(room, cv::Mat::zeros(kH, kW, CV_8U), cv::Mat(), 32);
    const cv::Mat frame = SubsampleChroma(Compose(room, truth, cv::Mat(), 33));
    SilhouetteOptions plain;
    plain.refine_band_px = 0;
    cv::Mat coarse, refined;
    ASSERT_TRUE(SilhouetteExtractor(BackgroundFromPlate(plate), plain).Extract(frame, &coarse));
    ASSERT_TRUE(SilhouetteExtractor(BackgroundFromPlate(plate), SilhouetteOptions())
                    .Extract(frame, &refined));
    const double iou_coarse = MaskIoU(coarse, truth), iou_refined = MaskIoU(refined, truth);
    // The smear widens the chroma difference by about a pixel all round; the refinement decides
    // the boundary by luminance, which is not subsampled. Remaining errors: the noise at edges
    // of low luminance contrast and the opening of the thin limbs.
    EXPECT_GT(iou_refined, iou_coarse + kMinGain) << "room " << room_seed;
    EXPECT_GT(iou_refined, kMinRefinedIoU) << "room " << room_seed;
    sum_refined += iou_refined;
  }
  EXPECT_GT(sum_refined / kRooms, kMinMeanRefinedIoU);
}

TEST(SilhouetteExtractor, RejectsWrongFrameSize) {
  const cv::Mat room = MakeBackground(9);
  SilhouetteExtractor extractor(BackgroundFromPlate(room), SilhouetteOptions());
  cv::Mat mask;
  EXPECT_THROW(extractor.Extract(cv::Mat(10, 10, CV_8UC3), &mask), std::invalid_argument);
}

TEST(KeepPerformer, KeepsAttachedPartsDropsDistantSpecksFillsSmallHoles) {
  cv::Mat m = cv::Mat::zeros(kH, kW, CV_8U);
  cv::rectangle(m, cv::Rect(100, 50, 60, 150), 255, -1);  // body
  cv::rectangle(m, cv::Rect(165, 60, 14, 40), 255, -1);   // detached hand near the body
  cv::rectangle(m, cv::Rect(10, 10, 30, 30), 255, -1);    // far blob (someone else)
  cv::rectangle(m, cv::Rect(120, 100, 2, 2), 0, -1);      // small hole
  cv::rectangle(m, cv::Rect(110, 150, 30, 30), 0, -1);    // large hole (arm gap)
  cv::Mat out;
  int num = 0;
  EXPECT_EQ(KeepPerformer(m, SilhouetteOptions(), &out, &num), 2);
  EXPECT_EQ(num, 3);
  EXPECT_EQ(out.at<uchar>(70, 170), 255);
  EXPECT_EQ(out.at<uchar>(15, 15), 0);
  EXPECT_EQ(out.at<uchar>(100, 120), 255);
  EXPECT_EQ(out.at<uchar>(160, 120), 0);
}

TEST(MaskIoU, CountsOverlap) {
  cv::Mat a = cv::Mat::zeros(10, 10, CV_8U), b = a.clone();
  EXPECT_EQ(MaskIoU(a, b), 1.0);
  a(cv::Rect(0, 0, 4, 5)).setTo(255);
  b(cv::Rect(2, 0, 4, 5)).setTo(1);
  EXPECT_DOUBLE_EQ(MaskIoU(a, b), 10.0 / 30.0);
}

}  // namespace
}  // namespace mvcap
