#pragma once
// Stereo matching of rectified image pairs with OpenCV (StereoSGBM by default, StereoBM for
// speed), the matcher's consistency checks, and the check that a pair is rectified. Part of
// depthavoid::stereo (OpenCV calib3d); the image pairs on disk are depthavoid/stereo/image_pair_sequence.hpp. The matcher's CV_16S output is the depth image as it is (d = 16·δ, docs/formats.md).

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/stereo_camera.hpp"
#include "depthavoid/core/stereo_geometry.hpp"

namespace depthavoid {

enum class MatcherAlgorithm { kSGBM, kBM };

/// Every parameter of the OpenCV matchers. Zeros mean "derive from the geometry" (resolved()).
struct StereoMatcherConfig {
  MatcherAlgorithm algorithm = MatcherAlgorithm::kSGBM;
  /// m; the nearest distance that must be seen. numDisparities = b·f / Z_min − doffs, rounded up
  /// to a multiple of 16. 0: numDisparities = width / 8 rounded up to 16 (80 at 640 px).
  double nearest_distance_m = 0.0;
  int num_disparities = 0;  ///< px, multiple of 16; 0: derived as above
  int min_disparity = 0;    ///< px
  int block_size = 0;       ///< px, odd; 0: SGBM 3/5/7, BM 7/11/15 by width (≤200, ≤800, more)
  int p1 = 0;               ///< SGBM smoothness penalty; 0: 8·block²
  int p2 = 0;               ///< SGBM smoothness penalty; 0: 32·block²
  int disp12_max_diff = 1;  ///< px; left–right check (−1: off)
  int pre_filter_cap = 31;
  int uniqueness_ratio = 10;  ///< %
  /// OpenCV's own speckle filter is off by default: the library's remove_specks (§3.3.1) cleans.
  int speckle_window_size = 0;
  int speckle_range = 2;
  bool sgbm_full_dp = false;      ///< SGBM MODE_HH (full two-pass); more memory
  int bm_texture_threshold = 10;  ///< BM only
  /// Gray levels; 0: off (the default: the matcher's output as it is). After matching, a pixel
  /// whose left-image texture is weaker than this becomes invalid: the mean of
  /// |g(x+1, y) − g(x−1, y)| / 2 over the block around it (invalidate_weak_texture). SGBM
  /// otherwise fills textureless regions (a clear sky) with the disparity of their textured
  /// neighbours; invalid, the sky rule can recognise them. Outdoors under a clear sky start from
  /// 1 (outdoor_sky()); indoors leave it off: a smooth bright surface it invalidates (a white
  /// board touching the top of the image) can then be taken for sky (docs/tuning.md).
  double min_texture = 0.0;
  /// px; ≤ 0: off. A real left–right consistency check after matching: the right image's own
  /// disparity map is computed (the pair matched again, mirrored, with the right image as
  /// reference) and a left pixel whose match there disagrees by more than this, or has no
  /// match there, becomes invalid (where the right match falls into the right map's own blind
  /// columns it cannot be checked and stays). Doubles the matching time. OpenCV's
  /// disp12_max_diff is an approximation of this inside the matcher.
  double lr_max_difference_px = 0.0;
  /// px: the matcher's disparity uncertainty σ, given to the avoider by with_matcher() (its
  /// corridor.disparity_sigma_px): a measured d stands for d ± σ. 0 (off) by default: the 68th
  /// percentile of |d − d_true| of this matcher's SGBM on the development pairs with ground truth
  /// is 0.44 px, but 0.5 px closes the false-free corridors at τ only at a cost in free corridors
  /// that the rest of the safe model cannot yet pay back (docs/algorithm.md, "Depth uncertainty").
  double disparity_sigma_px = 0.0;

  void validate() const;
  /// The start for a textureless outdoor scene (a clear sky): the defaults with min_texture 1.
  static StereoMatcherConfig outdoor_sky() {
    StereoMatcherConfig c;
    c.min_texture = 1.0;
    return c;
  }
  /// A copy with every derived (zero) field filled in for `geometry`.
  StereoMatcherConfig resolved(const StereoGeometry& geometry) const;
};

struct AvoiderConfig;  // core/obstacle_avoider.hpp

/// Wraps cv::StereoSGBM / cv::StereoBM. Not shareable between threads.
class StereoMatcher {
 public:
  StereoMatcher(const StereoGeometry& geometry, const StereoMatcherConfig& config = {});
  ~StereoMatcher();
  StereoMatcher(StereoMatcher&&) noexcept;
  StereoMatcher& operator=(StereoMatcher&&) noexcept;

  /// The depth image of a rectified pair (8-bit gray or BGR, the geometry's size). Throws
  /// Error for empty images, different sizes, or a size other than the geometry's.
  /// With doffs ≠ 0 a matched disparity of exactly 0 is a finite depth b·f/doffs, which the
  /// encoding cannot hold (d = 0 is infinitely far): such pixels become d = 1 (δ = 1/16 px), the
  /// nearest encodable depth beyond it, so they stay obstacles.
  DepthImage compute(const cv::Mat& left, const cv::Mat& right);
  /// What the last compute() removed after matching (pixels).
  struct Removed {
    int weak_texture = 0;  ///< by min_texture
    int left_right = 0;    ///< by the left–right check
  };
  const Removed& last_removed() const { return removed_; }
  const StereoMatcherConfig& config() const { return config_; }

  /// Columns at the image borders that this matcher never matches: SGBM leaves the first
  /// numDisparities + minDisparity columns invalid (their match would lie left of the right
  /// image), BM half a block − 1 more on the left and half a block on the right. Give them to the avoider
  /// (AvoiderConfig::unseen_left_columns / unseen_right_columns), which treats them as unseen.
  struct UnmatchedColumns {
    int left = 0;   ///< px from the left border
    int right = 0;  ///< px from the right border
  };
  UnmatchedColumns unmatched_columns() const;

 private:
  struct Impl;
  StereoGeometry geometry_;
  StereoMatcherConfig config_;
  std::unique_ptr<Impl> impl_;
  Removed removed_;
};

/// `config` for the depth of `matcher`: blind columns that cover the matcher's
/// (StereoMatcher::unmatched_columns), each side the larger of the config's and the matcher's, and
/// a disparity uncertainty (corridor.disparity_sigma_px) at least the matcher's
/// (StereoMatcherConfig::disparity_sigma_px), and the matcher's largest disparity
/// (stages.unmatched.max_disparity_px = min_disparity + num_disparities − 1: unmatched runs
/// nearer than that are an obstacle at its depth). What the command, the simulator and Python
/// give an avoider that flies this matcher's depth.
AvoiderConfig with_matcher(AvoiderConfig config, const StereoMatcher& matcher);

/// The left–right check on its own: invalidates the pixels of `left_depth` whose match in
/// `right_depth` (the disparity map with the right image as reference, same encoding: the right
/// pixel x_R = x − δ) is invalid or differs by more than `max_difference_px`; right pixels at
/// x_R ≥ width − `right_blind_columns` cannot check and leave the left pixel as it is. Returns
/// how many it invalidated. Throws Error for mismatched sizes or types.
int invalidate_left_right_inconsistent(DepthImage& left_depth, const DepthImage& right_depth, double max_difference_px,
                                       int right_blind_columns);

/// Sets invalid every pixel of `depth` whose left-image texture is weaker than `min_texture`
/// gray levels: the mean over a window × window block of |g(x+1, y) − g(x−1, y)| / 2 (the
/// horizontal gradient a matcher aligns). For any matcher's output and its rectified left image
/// (8-bit gray, BGR or BGRA, the depth image's size). Returns how many pixels it invalidated.
/// Throws Error for mismatched sizes, a bad type, an even or non-positive window.
int invalidate_weak_texture(DepthImage& depth, const cv::Mat& left, int window, double min_texture);

/// Median vertical offset (px) between matching features of the left and right image: about 0
/// for a rectified pair. Uses Shi–Tomasi corners tracked by Lucas–Kanade; NaN when fewer than
/// 10 features could be matched.
double vertical_disparity_px(const cv::Mat& left, const cv::Mat& right);

/// Throws Error unless the images are non-empty, of equal size and (by vertical_disparity_px)
/// rectified within `max_vertical_px`.
void check_rectified_pair(const cv::Mat& left, const cv::Mat& right, double max_vertical_px = 1.5);

}  // namespace depthavoid
