#pragma once
// 2D→3D lifting (Appendix B; docs/algorithms.md, B): mask ∩ valid depth → world points → cut at
// the largest depth gap along the mean camera ray (ours) → drop the nearest and farthest 10 % along
// that ray → axis-aligned box, with the faces of the box that the view did not see (ours: a
// detection cut by the image border or by an occluder bounds only part of the object).

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pom/memory/aabb.hpp"
#include "pom/memory/camera.hpp"

namespace pom {

//! "x-min z-max" style names of the faces in `faces`, "" for none.
std::string faces_to_string(BoxFaces faces);

struct LiftingConfig {
  //! B / the authors' implementation: a detection whose box starts within this fraction of the
  //! image border (x1 <= f W, y1 <= f H, x2 >= (1 - f) W, y2 >= (1 - f) H) is cut by the border.
  //! 0 disables the rule.
  double border_fraction = 0.06;
  //! What a border-cut detection does: "drop" (the paper and the authors' implementation) or
  //! "partial" (ours): it is lifted, and the faces of its box that reach the cut are marked
  //! unseen, so that it adds evidence where the object is without bounding it there. Tables,
  //! counters and shelves seen from standing height almost always cross the bottom band.
  std::string border_policy = "partial";
  //! partial: a border-cut detection needs at least this many mask pixels (a sliver at the
  //! edge says little about the object and much about the border).
  int partial_min_pixels = 400;
  //! Ours: the points are split at every gap of at least this many metres along the mean camera
  //! ray, and only the part with the most points is kept. A mask that spills over onto the wall
  //! or floor behind the object (noisy masks, mixed pixels at depth edges) otherwise stretches
  //! the box back to the wall. 0 disables the cut.
  double depth_gap = 0.15;
  //! Ours: a mask pixel next to a pixel outside the mask that is nearer by more than this
  //! (metres) is at an occlusion: the object may continue behind the occluder. 0 disables
  //! occlusion faces.
  double occlusion_margin = 0.05;
  //! Ours: a face of the box is unseen when at least this fraction of the points within
  //! face_tolerance of it are at a cut (the border band or an occlusion).
  double unseen_face_fraction = 0.3;
  double face_tolerance = 0.02;  //!< metres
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

enum class LiftStatus { kOk, kBorder, kBorderSliver, kEmptyMask, kTooFewPoints };
//! True when the config drops border-cut detections (border_policy "drop").
bool border_policy_drops(const LiftingConfig& config);
const char* to_string(LiftStatus s);

struct LiftResult {
  LiftStatus status = LiftStatus::kEmptyMask;
  Aabb box;
  int mask_pixels = 0;               //!< pixels of the mask inside the box
  int valid_points = 0;              //!< of those, with valid depth (after outlier removal)
  int kept_points = 0;               //!< after the trim
  int gap_dropped = 0;               //!< valid points dropped by the depth-gap cut
  bool border_cut = false;           //!< the 2D box reaches the border band (policy: partial)
  BoxFaces unseen_faces = kNoFaces;  //!< faces of `box` the view did not bound
  bool ok() const { return status == LiftStatus::kOk; }
};

//! True when `box` reaches the border band of an image of the given size (the paper's rule).
bool touches_border(const cv::Rect& box, int width, int height, double border_fraction);

//! Sides of the image that `box` reaches within `margin` pixels of the edge (where the object is
//! truncated), as bits: 1 left, 2 top, 4 right, 8 bottom.
unsigned cut_sides(const cv::Rect& box, int width, int height, int margin);

//! World points of the pixels of `box` (clipped to the image) where `mask` is non-zero (an empty
//! mask means every pixel of the box) and depth is valid. `depth` is CV_32FC1 metres; `mask` is
//! box- or image-sized (Detection::mask).
void collect_world_points(const cv::Mat& depth, const cv::Mat& mask, const cv::Rect& box,
                          const Intrinsics& K, const Pose& pose, const LiftingConfig& config,
                          std::vector<Eigen::Vector3d>& out);

//! The ray trim of docs/algorithms.md, B, step 4 on `points` (reordered in place): keeps ranks
//! k … n−k−1 of s = (p − t)·d, d = unit direction from the camera centre t to the mean. Returns
//! the kept count (the kept points are the first ones of `points` afterwards).
std::size_t ray_trim(std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& camera_centre,
                     double trim_fraction);

//! The depth-gap cut on `points` (reordered in place): s = (p − t)·d along the unit direction d
//! from `camera_centre` t to the mean, split wherever consecutive values of s are `gap` or more
//! apart, and the part with the most points kept (the nearer one on a tie). Returns the kept
//! count (the first points afterwards). `gap` <= 0 keeps everything.
std::size_t depth_gap_cut(std::vector<Eigen::Vector3d>& points,
                          const Eigen::Vector3d& camera_centre, double gap);

//! Reused buffers of lift_detection: the world points, and the world points of pixels at a cut.
struct LiftScratch {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> cut;
};

//! Lifts one detection. `mask` is CV_8UC1 of the box's or the image's size (Detection::mask;
//! empty: the whole box). Throws InputError on a mask or depth of the wrong size/type.
LiftResult lift_detection(const cv::Mat& depth, const cv::Mat& mask, const cv::Rect& box,
                          const Intrinsics& K, const Pose& pose, const LiftingConfig& config,
                          LiftScratch& scratch);

}  // namespace pom
