#pragma once
// The "geometry" detector (detector.hpp): class-agnostic objects from depth alone, for RGB-D
// streams that carry no detections and no model file.
//  1. Samples of the whole depth image (every pixel_stride-th pixel), back-projected.
//  2. Support planes (floor, walls, table tops, shelves) fitted with RANSAC and removed, as in
//     box_segmentation.hpp rule 2, with the frame's extra rules: a plane is a support when it
//     is horizontal below the camera (the world's up known from the pose), or wider than any
//     object (support_min_extent), or when what is clearly off it and near it lies on the
//     camera's side; its inliers are only the large connected pieces of the plane. Faces of
//     objects are set aside and kept.
//  3. Euclidean clustering of the rest (rule 3): what stands on a support or in front of a wall.
//  4. Each cluster whose median depth is within max_range, whose largest 3D extent is within
//     [min_size, max_size] and whose mask has at least min_mask_pixels pixels and covers at
//     least min_fill of its box is a detection:
//     the pixels labelled with it by rule 5 are its mask, their bounding rectangle its box,
//     `category` its category and the share of its box its mask covers its score.

#include <optional>
#include <vector>

#include "pom/memory/detector.hpp"

namespace pom {

//! What one call did (tests and benchmarks).
struct GeometryDetectionStats {
  int samples = 0;
  int support_planes = 0;
  int clusters = 0;  //!< before the gates
  int too_far = 0, too_small = 0, too_large = 0;
  int too_few_pixels = 0;  //!< fewer than min_mask_pixels, or a fill under min_fill
};

//! The detections of one frame. `depth` is CV_32FC1 metres of the intrinsics' size; `up` is the
//! world's up direction in the camera frame (nullopt: unknown; config.up_axis is not read here).
//! Throws InputError on a depth image of the wrong size or type, or a bad config.
std::vector<Detection> detect_geometry(const cv::Mat& depth, const Intrinsics& K,
                                       const GeometryDetectorConfig& config,
                                       const std::optional<Eigen::Vector3d>& up = std::nullopt,
                                       GeometryDetectionStats* stats = nullptr);

//! detect_geometry() on a frame, with the up direction from config.up_axis and the frame's pose.
std::vector<Detection> detect_geometry(const FrameInput& frame,
                                       const GeometryDetectorConfig& config,
                                       GeometryDetectionStats* stats = nullptr);

}  // namespace pom
