// V4L2 without a device: mode negotiation over enumerated modes, and libv4lconvert conversions
// of synthetic YUYV and MJPEG frames against OpenCV's own conversions.

#include "capture/v4l2_format.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#ifdef MVCAP_WITH_V4L2
#include "capture/v4l2_convert.h"
#endif

namespace mvcap {
namespace {
uint32_t F(const char* s) { return FourccFromString(s); }
}  // namespace

TEST(V4l2Format, FourccRoundTrips) {
  EXPECT_EQ(FourccToString(F("MJPG")), "MJPG");
  EXPECT_EQ(F("YUYV"), 0x56595559u);  // V4L2_PIX_FMT_YUYV
  EXPECT_EQ(F("YUY"), 0u);
}

TEST(V4l2Format, PrefersMjpegThenClosestSizeAndRate) {
  const std::vector<V4l2Mode> modes = {{F("YUYV"), 640, 480, 30},  {F("YUYV"), 1280, 720, 10},
                                       {F("MJPG"), 640, 480, 30},  {F("MJPG"), 1280, 720, 30},
                                       {F("MJPG"), 1280, 720, 60}, {F("H264"), 1920, 1080, 30}};
  V4l2ModeRequest request;
  request.width = 1280;
  request.height = 720;
  request.fps = 50;
  auto mode = ChooseV4l2Mode(modes, request);
  ASSERT_TRUE(mode);
  EXPECT_EQ(FourccToString(mode->fourcc), "MJPG");
  EXPECT_EQ(mode->width, 1280);
  EXPECT_EQ(mode->fps, 60);  // |60-50| < |30-50|

  request.fourcc = "YUYV";
  mode = ChooseV4l2Mode(modes, request);
  ASSERT_TRUE(mode);
  EXPECT_EQ(FourccToString(mode->fourcc), "YUYV");
  EXPECT_EQ(mode->width, 1280);
  EXPECT_EQ(mode->fps, 10);

  request.width = 700;  // not offered: the closest size
  request.height = 500;
  mode = ChooseV4l2Mode(modes, request);
  ASSERT_TRUE(mode);
  EXPECT_EQ(mode->width, 640);
}

TEST(V4l2Format, NoSupportedFormat) {
  const std::vector<V4l2Mode> modes = {{F("H264"), 1920, 1080, 30}};
  EXPECT_FALSE(ChooseV4l2Mode(modes, V4l2ModeRequest{}));
  V4l2ModeRequest request;
  request.fourcc = "MJPG";
  EXPECT_FALSE(ChooseV4l2Mode({{F("YUYV"), 640, 480, 30}}, request));
}

#ifdef MVCAP_WITH_V4L2
namespace {
cv::Mat SmoothBgr(int w, int h) {
  cv::Mat bgr(h, w, CV_8UC3);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      bgr.at<cv::Vec3b>(r, c) =
          cv::Vec3b(uint8_t(c * 255 / w), uint8_t(r * 255 / h), uint8_t((r + c) % 256));
  return bgr;
}
}  // namespace

// V4L2 YUYV is Y0 U Y1 V per pixel pair. With neutral chroma (U = V = 128) every channel of the
// BGR output is Y exactly; with chroma the output follows full-range BT.601 within the error of
// libv4lconvert's integer coefficients (1.5 for 1.402, 2.016 for 1.772, ...: at most 0.25 x the
// chroma amplitude).
TEST(V4l2Converter, YuyvConvertsWithBt601) {
  const int w = 64, h = 48;
  std::string error;
  auto converter = V4l2Converter::CreateDetached(&error);
  ASSERT_TRUE(converter) << error;
  cv::Mat yuyv(h, w, CV_8UC2);
  cv::Mat bgr;
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      yuyv.at<cv::Vec2b>(r, c) = cv::Vec2b(uint8_t((r * w + c) % 256), 128);
  ASSERT_TRUE(converter->ToBgr(F("YUYV"), w, h, yuyv.data, yuyv.total() * 2, &bgr, &error))
      << error;
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      ASSERT_EQ(bgr.at<cv::Vec3b>(r, c), cv::Vec3b::all(uint8_t((r * w + c) % 256)))
          << r << "," << c;

  const int kChroma = 40;  // U - 128 and V - 128 amplitude
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; c += 2) {
      const uint8_t u = uint8_t(128 + ((r / 8) % 2 ? kChroma : -kChroma));
      const uint8_t v = uint8_t(128 + ((c / 8) % 2 ? kChroma : -kChroma));
      yuyv.at<cv::Vec2b>(r, c) = cv::Vec2b(128, u);
      yuyv.at<cv::Vec2b>(r, c + 1) = cv::Vec2b(128, v);
    }
  ASSERT_TRUE(converter->ToBgr(F("YUYV"), w, h, yuyv.data, yuyv.total() * 2, &bgr, &error))
      << error;
  const double kTolerance = 0.25 * kChroma + 1;
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const double du = (r / 8) % 2 ? kChroma : -kChroma,
                   dv = ((c & ~1) / 8) % 2 ? kChroma : -kChroma;
      const double expected_b = 128 + 1.772 * du, expected_g = 128 - 0.344 * du - 0.714 * dv,
                   expected_r = 128 + 1.402 * dv;
      const cv::Vec3b p = bgr.at<cv::Vec3b>(r, c);
      ASSERT_NEAR(p[0], expected_b, kTolerance) << r << "," << c;
      ASSERT_NEAR(p[1], expected_g, kTolerance) << r << "," << c;
      ASSERT_NEAR(p[2], expected_r, kTolerance) << r << "," << c;
    }
}

TEST(V4l2Converter, MjpegMatchesImdecode) {
  const int w = 64, h = 48;
  std::vector<uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", SmoothBgr(w, h), jpeg, {cv::IMWRITE_JPEG_QUALITY, 95}));
  const cv::Mat reference = cv::imdecode(jpeg, cv::IMREAD_COLOR);
  std::string error;
  auto converter = V4l2Converter::CreateDetached(&error);
  ASSERT_TRUE(converter) << error;
  cv::Mat bgr;
  ASSERT_TRUE(converter->ToBgr(F("MJPG"), w, h, jpeg.data(), jpeg.size(), &bgr, &error)) << error;
  const double kMaxMeanAbsDiff = 3.0;  // IDCT / upsampling differences between decoders
  EXPECT_LE(cv::norm(bgr, reference, cv::NORM_L1) / bgr.total() / 3, kMaxMeanAbsDiff);
  // A corrupt frame is an expected failure, not a crash.
  std::vector<uint8_t> broken(jpeg.begin(), jpeg.begin() + 20);
  EXPECT_FALSE(converter->ToBgr(F("MJPG"), w, h, broken.data(), broken.size(), &bgr, &error));
}
#endif

}  // namespace mvcap
