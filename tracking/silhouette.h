#pragma once
/// Silhouettes of the performer: background subtraction in a shadow-tolerant colour space,
/// a threshold chosen automatically per camera and frame from the image noise, morphology and
/// connected components that keep the performer.
///
/// Colour model (Horprasert et al. 1999): for a pixel I and its background B (BGR vectors),
/// the brightness ratio a = (I . B) / (B . B) and the chroma distance d = |I - a B| (grey levels).
/// A cast shadow darkens B without changing its chroma: a in [shadow_min_brightness, 1], d small.
/// A pixel is foreground when d > chroma threshold, or a < shadow_min_brightness (darker than any
/// shadow), or a > 1 + (brightness threshold) (brighter than the background beyond the noise).
/// The chroma threshold is k_sigma times the frame's noise sigma, estimated from the median of d
/// over the frame (mostly background; for pure noise d is Rayleigh with median 1.177 sigma).

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>
#include <string>

#include "tracking/background_model.h"

namespace mvcap {

/// The multi-view floor test (floor_shadow.h). A cast shadow lies on the floor (world z = 0) and
/// darkens it by one factor whatever the view (a matte floor), so every camera that sees the
/// floor point where a pixel's ray meets the floor sees it darkened by the same ratio; a body part
/// in front of the floor hides a floor point that the other cameras see in its own light.
/// A vote of another camera counts where its pixel there has the background's hue (relative
/// chroma distance |I - a B| / |B| at most `max_relative_chroma`): it agrees when its ratio is
/// within `ratio_tolerance` (plus both ratio noises, `noise_sigmas` sigmas) of the pixel's, and
/// disagrees otherwise (not below shadow_min_brightness: a dark shoe, it only agrees); another
/// colour (the performer), a pixel brighter than the lit floor or darker than darkest_shadow_ratio
/// does not vote. Re-decided are pixels darker than the background beyond the ratio noise, with
/// its hue, ratio at least darkest_shadow_ratio: a shadow pixel that at least `min_votes` cameras
/// contradict, more than confirm, becomes foreground (a grey limb over a grey floor); a foreground
/// pixel that min_votes cameras confirm and none contradicts becomes shadow. A shadow pixel darker
/// than the lit plate beyond the tolerance whose ray meets the floor nowhere inside the cameras'
/// ring (a wall behind the performer) becomes foreground: cast shadows are taken on the floor.
/// Measured with bench/tracking_suite --silhouettes-only (mean IoU of 8 cameras, Blender hop /
/// walk / our fixture): min_votes 2 gives 0.924 / 0.955 / 0.975, 1 gives 0.932 / 0.958 / 0.975;
/// ratio_tolerance 0.1 and max_relative_chroma 0.25 let skin over a beige floor pass for shadow.
struct FloorShadowOptions {
  bool enabled = true;
  double ratio_tolerance = 0.05;
  double noise_sigmas = 3.0;
  double max_relative_chroma = 0.1;
  int min_votes = 1;
  /// Shadows darker than one camera alone accepts (brightness ratio below
  /// SilhouetteOptions::shadow_min_brightness, as deep as a sun's shadow lit by the sky): the
  /// floor test re-decides pixels and counts votes down to `darkest_shadow_ratio` (the lower of
  /// it and shadow_min_brightness applies). Below shadow_min_brightness the background's hue is
  /// judged relative to the pixel's own colour: a shadow scales the colour vector, so its chroma
  /// distance |I - a B| stays below `max_dark_hue_shift` * a |B|; a dark garment turns it (navy
  /// over a brown floor: 0.3 and more), though its distance relative to the lit |B| stays small.
  /// Measured (bench/tracking_suite --silhouettes-only, synthetic take dance94_short_heavy,
  /// shadow ratio 0.25-0.30): the hue shift of its shadow pixels is below 0.1 for 87-96% of
  /// them, of its dark trousers for 4%; with the range, IoU 0.52-0.80 -> 0.95-0.99.
  double darkest_shadow_ratio = 0.15;
  double max_dark_hue_shift = 0.1;
  /// Floor points farther from a camera than this (m) are not used: grazing rays.
  double max_floor_distance_m = 30.0;
  /// Other cameras' pixels of the floor point are interpolated over a grid of this step, pixels.
  int grid_step_px = 4;

  /// Throws std::invalid_argument on a value out of range.
  void Check() const;
};

struct SilhouetteOptions {
  /// Chroma threshold = k_sigma * noise sigma (P(false positive) = exp(-k^2 / 2) per pixel).
  double k_sigma = 4.5;
  /// Lower bound of the noise sigma used for thresholds, grey levels (a noise-free render would
  /// otherwise give a zero threshold).
  double min_noise_sigma = 1.5;
  /// Gaussian pre-filter of frame and background (sigma, pixels; 0 = none): lowers the noise
  /// (and JPEG blocking) the thresholds must clear, at the cost of a softer edge.
  double prefilter_sigma_px = 0.0;
  /// Brightness ratio below which a pixel is foreground even with the background's chroma
  /// (cast shadows of the studio stay above it).
  double shadow_min_brightness = 0.4;
  /// Background pixels darker than this (|B|, grey levels) use the plain colour distance
  /// |I - B| against the chroma threshold: their chroma is undefined.
  double dark_background = 30.0;
  /// Radius of the opening (removes specks) and closing (bridges gaps), pixels; 0 disables.
  int open_radius_px = 1;
  int close_radius_px = 1;
  /// Pixels darker than the background (brightness ratio < 1, shadow candidates) are foreground
  /// already when their chroma distance exceeds this fraction of the chroma threshold: a
  /// shadow keeps the chroma exactly, a dark limb over a similar-coloured floor does not quite.
  double shadow_chroma_factor = 0.6;
  /// Texture test of shadow candidates (pixels darker than the background that passed the
  /// colour test): a cast shadow scales the background by a smooth factor, texture and all, so
  /// the luminance ratio q = Y / Y_background is smooth there; skin over a wooden floor has the
  /// floor's chroma but not its grain, and q carries the grain. A candidate is foreground when
  /// the mean of (q - smoothed q)^2 over a (2 r + 1)^2 window, times Y_background^2, exceeds
  /// `shadow_texture_factor` * sigma^2 (sigma the frame's noise). Pixels already foreground are
  /// left out of the filters. Over a flat background the test cannot fire. 0 = off.
  /// Default measured on the fixture (tests/tracking/fixture_error_sources_test.cc): factor 3
  /// lets MJPEG noise on the strong floor grain through (false positives), 6 misses more skin.
  int shadow_texture_radius_px = 2;
  double shadow_texture_factor = 4.0;
  /// Shadows over a textured background: a cast shadow darkens the background but keeps its
  /// texture, and a shadow lit by the sky or by light bounced off coloured walls shifts its
  /// chroma a little too, so the colour test alone calls it foreground. Where the background's
  /// luminance varies over the texture window by more than `shadow_plate_texture_factor` *
  /// sigma^2 (variance, sigma the frame's noise) and the normalized cross-correlation of frame
  /// and background luminance over that window is at least `shadow_ncc_min`, a shadow candidate
  /// is a shadow: this overrules the luminance-ratio test above (which compressed video's
  /// texture noise fails), and it clears tinted candidates, pixels darker than the background
  /// (ratio in [shadow_min_brightness, 1)) whose chroma distance exceeds the threshold but stays
  /// below `shadow_max_tint` * |B|; a tinted candidate without that evidence is foreground.
  /// A limb's edge pixels, whose windows straddle a textured floor, can pass for shadow: about
  /// one pixel along such edges is lost.
  /// Where the background is textured and the correlation is below `shadow_ncc_covered`, its
  /// texture is gone: a candidate there is foreground (a dark limb over a tiled floor); -1 = off.
  /// Measured (bench/tracking_suite): 0.2 raises the Blender hop take's silhouette IoU from
  /// 0.867 to 0.878 (mean of 8 cameras) but lowers our fixture's from 0.973 to 0.971 (its
  /// rendered shadows over fine grain correlate weakly), so it is off by default.
  /// shadow_ncc_min = 1 turns both tests off.
  double shadow_max_tint = 0.25;
  double shadow_plate_texture_factor = 8.0;
  double shadow_ncc_min = 0.5;
  double shadow_ncc_covered = -1;
  /// Erosion after the closing, pixels: a crude fix for the bleed of chroma-subsampled video
  /// (JPEG/MJPEG 4:2:0) at every edge; `refine_band_px` replaces it.
  int final_erode_px = 0;
  /// Boundary refinement after the components are kept: every pixel within this many pixels of
  /// the mask's boundary is re-decided by a two-colour model, I = alpha F + (1 - alpha) B', with
  /// F the local foreground colour (of the nearest pixel well inside the mask, smoothed) and B'
  /// the background scaled by the shadow ratio of the nearest pixel well outside it; the pixel
  /// is foreground when alpha > 0.5. The colour distances weigh chroma by
  /// `refine_chroma_weight` against luminance: subsampled video (4:2:0) smears chroma over
  /// two pixels at edges while luminance stays sharp. Pixels where |F - B'| (weighted) is below
  /// `refine_min_contrast_sigma` noise sigmas keep the first decision. 0 = off.
  int refine_band_px = 2;
  double refine_chroma_weight = 0.25;
  double refine_min_contrast_sigma = 4.0;
  /// Components kept: the largest, plus any other whose area is at least this fraction of it
  /// and whose bounding box touches the largest one's box grown by `attach_margin_px`.
  double min_component_fraction = 0.05;
  int attach_margin_px = 20;
  /// Holes (background regions enclosed by the kept mask) smaller than this fraction of the kept
  /// area are filled; larger ones (the gap between an arm and the body) stay.
  double max_hole_fraction = 0.01;
  /// Components smaller than this many pixels never count as the performer.
  int min_performer_px = 200;
  /// The multi-view floor test of shadow decisions (floor_shadow.h); used when the cameras'
  /// calibration is known (MultiViewSilhouettes), ignored by a lone SilhouetteExtractor.
  FloorShadowOptions floor_shadow;

  /// Throws std::invalid_argument on a value out of range.
  void Check() const;
};

/// What one extraction saw (per camera and frame).
struct SilhouetteStats {
  double noise_sigma = 0;       ///< estimated in this frame, grey levels
  double chroma_threshold = 0;  ///< grey levels
  int raw_foreground_px = 0;    ///< before morphology
  int shadow_px = 0;            ///< darker pixels classified as shadow (background)
  int num_components = 0;       ///< after morphology
  int kept_components = 0;
  int silhouette_px = 0;  ///< final mask area
  cv::Rect bbox;          ///< of the final mask; empty when silhouette_px == 0
};

/// One camera's per-pixel classification of one frame, before morphology
/// (SilhouetteExtractor::ClassifyPixels), all of the frame's size.
struct PixelClasses {
  static constexpr uint8_t kForeground = 255;
  static constexpr uint8_t kShadow = 128;  ///< darker than the background, judged a cast shadow
  cv::Mat labels;                          ///< CV_8U: kForeground, kShadow or 0 (background)
  cv::Mat ratio;        ///< CV_32F brightness ratio a = (I . B) / (B . B); 1 on dark background
  cv::Mat chroma;       ///< CV_32F relative chroma distance |I - a B| / |B|; 1e3 on dark background
  cv::Mat ratio_noise;  ///< CV_32F, noise sigma of the ratio, sigma / |B|; 1e3 on dark background
  SilhouetteStats stats;  ///< noise, threshold and the raw counts
  /// Near the performer: the box of the 8 x 8 blocks that are mostly foreground, grown by half
  /// its larger side (empty when there are none; the whole frame when the texture test is off).
  /// Pixels outside it are left to the component selection, never re-decided.
  cv::Rect region;
};

/// Extracts silhouettes against one camera's background model. Thread-compatible: Extract() is
/// const and may run concurrently for different cameras.
class SilhouetteExtractor {
 public:
  /// Throws std::invalid_argument if the background is empty or the options are invalid.
  SilhouetteExtractor(const BackgroundModel& background, const SilhouetteOptions& options);

  /// Computes the performer's silhouette of `frame_bgr` (CV_8UC3, the background's size):
  /// `mask` becomes CV_8U, 255 inside the silhouette, 0 outside. When no component is large
  /// enough (min_performer_px) the mask is all zero and the function returns false: an empty
  /// silhouette, which the tracker skips. Throws std::invalid_argument on a size/type mismatch.
  bool Extract(const cv::Mat& frame_bgr, cv::Mat* mask, SilhouetteStats* stats = nullptr) const;

  /// The raw foreground classification (before morphology), CV_8U 0/255; for inspection/tests.
  void Classify(const cv::Mat& frame_bgr, cv::Mat* raw, SilhouetteStats* stats = nullptr) const;

  /// The first half of Extract(): the per-pixel classes of `frame_bgr` (reuses `classes`'
  /// images). Throws std::invalid_argument on a size/type mismatch.
  void ClassifyPixels(const cv::Mat& frame_bgr, PixelClasses* classes) const;

  /// The second half: morphology, the performer's components and boundary refinement of the
  /// foreground of `classes` (as ClassifyPixels left it, or as a multi-view test re-labelled
  /// it). Same results as Extract().
  bool Segment(const cv::Mat& frame_bgr, const PixelClasses& classes, cv::Mat* mask,
               SilhouetteStats* stats = nullptr) const;

  /// The background as used (prefiltered), CV_32FC3.
  const cv::Mat& background() const { return background_; }

 private:
  SilhouetteOptions options_;
  cv::Mat background_;  // CV_32FC3
  cv::Mat inv_norm2_;   // CV_32F, 1 / (B . B), 0 for dark background pixels
  cv::Mat luma_;        // CV_32F, background luminance
  cv::Mat inv_luma_;    // CV_32F, 1 / max(1, luminance)
  cv::Mat luma2_;       // CV_32F, luminance^2
  cv::Mat plate_var_;   // CV_32F, variance of the luminance over the texture window
  cv::Mat Prefilter(const cv::Mat& frame) const;
  // Labels 255 / 128 (shadow) / 0 into `raw`, the brightness ratio and chroma distance (grey
  // levels) of every pixel into `ratio` and `chroma` (scratch images of the calling thread).
  // `region` (optional) gets the region near the performer the texture test looked at (the
  // whole frame when that test is off).
  void ClassifyImpl(const cv::Mat& frame, cv::Mat* raw, cv::Mat* ratio, cv::Mat* chroma,
                    SilhouetteStats* stats, cv::Rect* region = nullptr) const;
  // Chroma distance (grey levels) and brightness ratio against the background of every pixel
  // of `frame` (CV_8UC3) into `chroma` and `ratio` (CV_32F); returns the chroma noise sigma
  // (grey levels) from the median of the distances on every second row and column.
  double ChromaAndRatio(const cv::Mat& frame, cv::Mat* chroma, cv::Mat* ratio) const;
  // Labels by colour alone into `raw` (CV_8U): kForeground, kShadow for a pixel darker than
  // the background beyond the noise, 64 for a tinted-shadow candidate, 0 for background.
  void LabelByColour(const cv::Mat& chroma, const cv::Mat& ratio, double sigma, cv::Mat* raw) const;
  // The background-texture level above which a plate pixel counts as textured (grey levels^2).
  float PlateTextureThreshold(double sigma) const;
  // Inside `roi`: the weight (1 for a pixel not yet foreground, CV_32F) and the energy of the
  // luminance ratio's high-pass (the smaller of the Gaussian's and the median's residual^2).
  void RatioHighPass(const cv::Mat& frame, const cv::Rect& roi, const cv::Mat& raw, cv::Mat* weight,
                     cv::Mat* energy) const;
  // The texture test inside `roi`: shadow and tinted candidates whose window carries texture
  // the background does not explain, or covers the background's texture, become foreground;
  // tinted candidates that keep the background's texture become kShadow.
  void RejectTexturedShadows(const cv::Mat& frame, const cv::Mat& ratio, double sigma,
                             const cv::Rect& roi, cv::Mat* raw) const;
  // Morphology, components and refinement of the binary foreground in this thread's scratch
  // `raw` image.
  bool SegmentForeground(const cv::Mat& frame, const cv::Mat& ratio, cv::Mat* mask,
                         SilhouetteStats* stats) const;
  // Re-decides the pixels near the boundary of `mask` (see refine_band_px).
  void RefineBoundary(const cv::Mat& frame, const cv::Mat& ratio, double sigma,
                      cv::Mat* mask) const;
};

/// Keeps the performer's connected components of a binary mask (CV_8U, nonzero = foreground)
/// and fills its small holes, as SilhouetteExtractor::Extract does after classification.
/// Returns the number of kept components (0 gives an all-zero mask).
int KeepPerformer(const cv::Mat& mask, const SilhouetteOptions& options, cv::Mat* out,
                  int* num_components = nullptr);

/// Intersection over union of two binary masks (CV_8U, nonzero = inside, same size). Returns 1
/// when both are empty. Throws std::invalid_argument on a size/type mismatch.
double MaskIoU(const cv::Mat& a, const cv::Mat& b);

}  // namespace mvcap
