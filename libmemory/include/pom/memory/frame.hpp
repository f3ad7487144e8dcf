#pragma once
// One RGB-D frame with its pose and its 2D detections: the input of the memory update.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pom/memory/camera.hpp"
#include "pom/memory/object_entry.hpp"

namespace pom {

struct Detection {
  std::string category;
  double score = 1.0;
  cv::Rect box;  //!< pixel rectangle [x, x + width) x [y, y + height)
  //! CV_8UC1, non-zero = object, either box-sized (box.size(), pixel (0, 0) is the box's corner;
  //! the box then lies inside the image) or of the image size; empty = none given (the box is
  //! then segmented from depth, see box_segmentation.hpp). The dataset reader and the IDL
  //! conversions keep masks box-sized, so a frame holds the sum of its boxes, not one image per
  //! detection.
  cv::Mat mask;
};

//! The part of `mask` over `box & image` (a view, no copy): a box-sized mask itself, or the box
//! of an image-sized one. Empty for an empty mask. Throws InputError when the mask is neither
//! box- nor image-sized, or box-sized with the box leaving the image.
cv::Mat mask_over_box(const cv::Mat& mask, const cv::Rect& box, cv::Size image);
//! An image-sized copy of a box-sized mask (zero outside the box); an image-sized one as it is.
cv::Mat full_size_mask(const cv::Mat& mask, const cv::Rect& box, cv::Size image);

struct FrameInput {
  FrameId frame_id = -1;
  StampNs stamp = 0;
  Intrinsics intrinsics;
  Pose pose;      //!< camera to world
  cv::Mat rgb;    //!< CV_8UC3 in BGR order (OpenCV's), may be empty when no features are needed
  cv::Mat depth;  //!< CV_32FC1 planar depth in metres; 0 or non-finite = no measurement
  std::vector<Detection> detections;
};

//! Checks a frame before the engine touches it: intrinsics and pose, image sizes and types,
//! detection count, categories, boxes and masks (limits.hpp). Throws InputError naming the field
//! (e.g. "frame 12: detection 3 ('mug'): mask is 320x240, neither the box (40x30) nor the
//! image (640x480)"). Depth values themselves may be 0/NaN (treated as holes).
void validate_frame(const FrameInput& frame);

//! Converts a 16-bit depth image to metres (value / scale; 0 stays 0). Throws InputError on a
//! non-positive scale or a wrong type.
cv::Mat depth_to_metres(const cv::Mat& depth_u16, double scale);

}  // namespace pom
