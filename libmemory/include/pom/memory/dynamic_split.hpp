#pragma once
// Splitting the memory into static and dynamic objects for the current frame (Appendix C.3,
// docs/algorithms.md, C.3), with the depth test of the authors' implementation fixed and the
// paper's visual test.

#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "pom/memory/aabb.hpp"
#include "pom/memory/camera.hpp"
#include "pom/memory/up_axis.hpp"

namespace pom {

struct SplitConfig {
  //! "depth": the authors' implementation's depth test, fixed; "visual": the paper's test (crop
  //! where the object should be vs. stored feature); "depth_and_visual": dynamic only when both
  //! agree; "off".
  std::string method = "depth";
  //! Metres of margin for depth noise (the authors' implementation has none).
  double depth_tolerance = 0.05;
  //! Depth samples per object: 1 = the box centre only (the authors' implementation); 9 = the
  //! centre and the eight points half-way to the corners, so that one see-through pixel (a
  //! chair's legs, a hole in the depth) does not flip an object.
  int depth_samples = 9;
  //! Dynamic when at least this share of the valid samples see past the object and none sees
  //! its surface.
  double see_through_fraction = 0.5;
  double min_depth = 0.1;          //!< the object's centre must be this far in front of the camera
  double max_depth = 8.0;          //!< objects farther than this are not tested (sensor range)
  double visual_threshold = 0.45;  //!< C.3: Visual(crop, stored) < 0.45 ⇒ dynamic
  int min_crop_pixels = 256;       //!< visual test: smaller crops are not tested
  //! Ours: where the depth test is undecided (it sees only the support where a thin object
  //! should be), the visual test decides, whatever `method` is. False: such places count as
  //! occupied.
  bool visual_when_undecided = true;
  //! Dynamic objects whose old place is in view and seen again (depth on its surface and, when
  //! features exist, Visual >= the threshold) return to the static list: D is re-validated.
  bool revalidate = true;
  //! World up axis. A surface point in the bottom band of the box (min(depth_tolerance, 20 % of
  //! its height)) is the support the object stood on, not the object: without this an object
  //! taken off a table looks present, because the table top is on the box's bottom face.
  std::string up_axis = "z";
  void validate() const;
};

//! kUndecided: the sensor sees the support where the object should stand, which is what a thin
//! object (a plate, a phone) also looks like from above: only a visual test can tell.
enum class SplitVerdict { kStatic, kDynamic, kNotTestable, kUndecided };
const char* to_string(SplitVerdict v);

struct DepthEvidence {
  int samples = 0;      //!< in front of the camera and inside the image
  int valid = 0;        //!< of those, with a depth reading
  int see_through = 0;  //!< the sensor sees past the sample and the surface is not the box's
  int on_surface =
      0;  //!< the surface seen lies in the box (within the tolerance), above its support band
  int occluded = 0;  //!< something is in front of the sample
  //! The surface seen is the support, inside the box's footprint and behind the sample: the
  //! ray went through where the object should be, or the object is too thin to tell.
  int on_support = 0;
};

//! Depth evidence for `box` in this frame (depth CV_32FC1 metres).
DepthEvidence depth_evidence(const Aabb& box, const cv::Mat& depth, const Intrinsics& K,
                             const Pose& pose, const SplitConfig& config);

//! The fixed depth test: kNotTestable when the box centre is behind the camera, beyond
//! max_depth, out of the image or without a depth reading; kDynamic when the evidence says
//! the sensor sees through the place the object should be; kUndecided when it does so only
//! counting the samples that reach the support (a thin object or its absence); else kStatic
//! (occluders keep it).
SplitVerdict depth_test(const Aabb& box, const cv::Mat& depth, const Intrinsics& K,
                        const Pose& pose, const SplitConfig& config);

//! The paper's visibility precondition: all 8 corners project inside the image in front of the
//! camera and the box is not occluded at its samples. Returns the 2D crop of the projected box.
std::optional<cv::Rect> visible_crop(const Aabb& box, const cv::Mat& depth, const Intrinsics& K,
                                     const Pose& pose, const SplitConfig& config);

}  // namespace pom
