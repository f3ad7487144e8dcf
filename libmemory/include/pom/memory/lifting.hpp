#pragma once
// 2D→3D lifting (Appendix B; docs/algorithms.md, B): mask ∩ valid depth → world points → drop the
// nearest and farthest 10 % along the mean camera ray → axis-aligned box.

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pom/memory/aabb.hpp"
#include "pom/memory/camera.hpp"

namespace pom {

struct LiftingConfig {
  //! B / the authors' implementation: drop a detection whose box starts within this fraction
  //! of the image border (x1 <= f W, y1 <= f H, x2 >= (1 - f) W, y2 >= (1 - f) H). 0 disables
  //! the rule.
  double border_fraction = 0.06;
  //! B: fraction of points dropped at each end of the sorted ray distances.
  double trim_fraction = 0.1;
  //! The authors' implementation (implicit; docs/algorithms.md, B, step 5): fewer valid points
  //! than this drops the detection.
  int min_points = 10;
  //! Depth readings outside [min_depth, max_depth] metres are holes (sensor range).
  double min_depth = 0.05;
  double max_depth = 20.0;
  //! Optional PCL statistical outlier removal before the trim (not in the paper).
  bool outlier_removal = false;
  int outlier_mean_k = 16;
  double outlier_stddev = 2.0;
  //! Subsample mask pixels with this stride in both directions (1 = every pixel).
  int pixel_stride = 1;
};

enum class LiftStatus { kOk, kBorder, kEmptyMask, kTooFewPoints };
const char* to_string(LiftStatus s);

struct LiftResult {
  LiftStatus status = LiftStatus::kEmptyMask;
  Aabb box;
  int mask_pixels = 0;   //!< pixels of the mask inside the box
  int valid_points = 0;  //!< of those, with valid depth (after outlier removal)
  int kept_points = 0;   //!< after the trim
  bool ok() const { return status == LiftStatus::kOk; }
};

//! True when the border rule drops `box` for an image of the given size.
bool touches_border(const cv::Rect& box, int width, int height, double border_fraction);

//! World points of the pixels of `box` (clipped to the image) where `mask` is non-zero (an empty
//! mask means every pixel of the box) and depth is valid. `depth` is CV_32FC1 metres.
void collect_world_points(const cv::Mat& depth, const cv::Mat& mask, const cv::Rect& box,
                          const Intrinsics& K, const Pose& pose, const LiftingConfig& config,
                          std::vector<Eigen::Vector3d>& out);

//! The ray trim of docs/algorithms.md, B, step 4 on `points` (reordered in place): keeps ranks
//! k … n−k−1 of s = (p − t)·d, d = unit direction from the camera centre t to the mean. Returns
//! the kept count (the kept points are the first ones of `points` afterwards).
std::size_t ray_trim(std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& camera_centre,
                     double trim_fraction);

//! Lifts one detection. `mask` is CV_8UC1 of the image size (or empty: the whole box). Throws
//! InputError on a mask or depth of the wrong size/type. Scratch space is reused across calls.
LiftResult lift_detection(const cv::Mat& depth, const cv::Mat& mask, const cv::Rect& box,
                          const Intrinsics& K, const Pose& pose, const LiftingConfig& config,
                          std::vector<Eigen::Vector3d>& scratch);

}  // namespace pom
