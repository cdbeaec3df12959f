#include "tracking/stable_background.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <random>

#include "tracking/background_model.h"

namespace mvcap {
namespace {

constexpr int kW = 96, kH = 72, kFrames = 60;
constexpr double kNoiseSigma = 2.0;  // grey levels, injected per channel and frame
// Where the performer stands still for the first 60% of the take (36 of 60 frames).
const cv::Rect kStill(12, 24, 24, 30);
constexpr int kStillFrames = 36;
// A plate pixel is the mean of a run of 8 samples: its noise is kNoiseSigma / sqrt(8) = 0.71
// (mean |error| 0.56) plus at most 0.5 of rounding; the run chosen is the least varying one, which
// does not bias the mean. 1.5 grey levels of mean |error| leaves a factor 1.4 over that.
constexpr double kMaxMeanError = 1.5;
// The median keeps the performer (a texture of +-60 grey levels about its own colour): its
// mean |error| is tens of grey levels; anything above 15 is "fails".
constexpr double kMedianFails = 15.0;

cv::Mat Background() {
  cv::Mat bg(kH, kW, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(bg, cv::RNG::UNIFORM, cv::Scalar::all(40), cv::Scalar::all(215));
  return bg;
}

// The performer's appearance: a high-contrast texture of 26 x 30 px (two columns more than the
// still region, for the sway).
cv::Mat PerformerTexture() {
  cv::Mat t(kStill.height, kStill.width + 2, CV_8UC3);
  cv::RNG rng(11);
  rng.fill(t, cv::RNG::UNIFORM, cv::Scalar(20, 60, 140), cv::Scalar(140, 180, 255));
  return t;
}

// Frame f: the background with noise; the performer stands at kStill (swaying by 0-2 px, as a
// live person does: not frozen) for f < kStillFrames, then walks along the top rows, 3 px per
// frame, never over kStill again.
std::vector<cv::Mat> SyntheticTake(const cv::Mat& bg) {
  const cv::Mat tex = PerformerTexture();
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, kNoiseSigma);
  std::vector<cv::Mat> frames;
  for (int f = 0; f < kFrames; ++f) {
    cv::Mat img = bg.clone();
    if (f < kStillFrames) {
      tex(cv::Rect(f % 3, 0, kStill.width, kStill.height)).copyTo(img(kStill));
    } else {
      const int x = 3 * (f - kStillFrames);
      const cv::Rect walk(x, 0, 20, 20);
      tex(cv::Rect(0, 0, 20, 20)).copyTo(img(walk));
    }
    cv::Mat n(kH, kW, CV_64FC3);
    for (int r = 0; r < kH; ++r)
      for (int c = 0; c < kW; ++c)
        for (int k = 0; k < 3; ++k) n.at<cv::Vec3d>(r, c)[k] = noise(rng);
    cv::Mat g;
    img.convertTo(g, CV_64FC3);
    g += n;
    g.convertTo(img, CV_8UC3);
    frames.push_back(img);
  }
  return frames;
}

double MeanAbsError(const cv::Mat& a, const cv::Mat& b, const cv::Rect& roi) {
  cv::Mat fa, fb;
  a(roi).convertTo(fa, CV_64FC3);
  b(roi).convertTo(fb, CV_64FC3);
  const cv::Scalar m = cv::mean(cv::abs(fa - fb));
  return (m[0] + m[1] + m[2]) / 3;
}

TEST(StableBackground, RecoversThePlateWhereTheMedianKeepsAStillPerformer) {
  const cv::Mat truth = Background();
  const std::vector<cv::Mat> frames = SyntheticTake(truth);
  // The temporal median: the performer covers kStill in 60% of the frames and stays there.
  const BackgroundModel median = BackgroundFromMedian(frames);
  const double median_error = MeanAbsError(median.mean_bgr, truth, kStill);
  EXPECT_GT(median_error, kMedianFails);

  StableBackgroundOptions options;
  options.step = 1;
  cv::Mat plate;
  std::string error;
  ASSERT_TRUE(StableBackgroundFromFrames(frames, options, &plate, &error)) << error;
  ASSERT_EQ(plate.type(), CV_8UC3);
  ASSERT_EQ(plate.size(), truth.size());
  const double still_error = MeanAbsError(plate, truth, kStill);
  const double all_error = MeanAbsError(plate, truth, cv::Rect(0, 0, kW, kH));
  RecordProperty("median_error_still_region", std::to_string(median_error));
  RecordProperty("stable_error_still_region", std::to_string(still_error));
  EXPECT_LT(still_error, kMaxMeanError) << "median " << median_error;
  EXPECT_LT(all_error, kMaxMeanError);
}

TEST(StableBackground, VideoFileGivesThePlate) {
  const cv::Mat truth = Background();
  const std::vector<cv::Mat> frames = SyntheticTake(truth);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("mvcap_stable_bg_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "cam00.avi").string();
  {
    cv::VideoWriter writer(path, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 25.0,
                           cv::Size(kW, kH), true);
    ASSERT_TRUE(writer.isOpened()) << path;
    for (const cv::Mat& f : frames) writer.write(f);
  }
  StableBackgroundOptions options;  // every 2nd frame: the 24 free frames give 12 samples >= 8
  cv::Mat plate;
  std::string error;
  const bool ok = StableBackgroundFromVideo(path, options, &plate, &error);
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(ok) << error;
  // FFV1 is lossless: the same tolerance as from the frames.
  EXPECT_LT(MeanAbsError(plate, truth, kStill), kMaxMeanError);
  EXPECT_LT(MeanAbsError(plate, truth, cv::Rect(0, 0, kW, kH)), kMaxMeanError);
}

TEST(StableBackground, MissingVideoFailsNamingTheFile) {
  cv::Mat plate;
  std::string error;
  const std::string path = "/nonexistent/mvcap/cam07.avi";
  EXPECT_FALSE(StableBackgroundFromVideo(path, StableBackgroundOptions{}, &plate, &error));
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_TRUE(plate.empty());
}

TEST(StableBackground, TooFewSamplesFail) {
  const std::vector<cv::Mat> frames(14, cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(100)));
  StableBackgroundOptions options;  // step 2: 7 samples < window 8
  cv::Mat plate;
  std::string error;
  EXPECT_FALSE(StableBackgroundFromFrames(frames, options, &plate, &error));
  EXPECT_EQ(error.rfind("frames:", 0), 0u) << error;
  options.window = 7;
  EXPECT_TRUE(StableBackgroundFromFrames(frames, options, &plate, &error)) << error;
  EXPECT_EQ(cv::norm(plate, cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(100)), cv::NORM_INF), 0.0);
}

TEST(StableBackground, BrokenContractsThrow) {
  StableBackgroundOptions bad;
  bad.step = 0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = StableBackgroundOptions{};
  bad.window = 1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  std::vector<cv::Mat> frames(10, cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(1)));
  frames[4] = cv::Mat(8, 9, CV_8UC3, cv::Scalar::all(1));
  StableBackgroundOptions options;
  options.step = 1;
  cv::Mat plate;
  std::string error;
  EXPECT_THROW(StableBackgroundFromFrames(frames, options, &plate, &error), std::invalid_argument);
  frames[4] = cv::Mat(8, 8, CV_8U, cv::Scalar::all(1));
  EXPECT_THROW(StableBackgroundFromFrames(frames, options, &plate, &error), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
