#pragma once
// A built-in stand-in for SAM-2 (Appendix B) when a detector gives only a 2D box: segment the
// object inside the box from depth alone, with PCL: drop the dominant support plane (RANSAC),
// cluster the rest (Euclidean clustering) and keep the cluster the box is about.

#include <opencv2/core.hpp>

#include "pom/memory/camera.hpp"

namespace pom {

struct BoxSegmentationConfig {
  int pixel_stride = 2;             //!< sample every n-th pixel of the box in both directions
  double min_depth = 0.05, max_depth = 20.0;  //!< metres; other readings are holes
  double plane_distance = 0.02;     //!< RANSAC inlier distance, metres
  int plane_max_iterations = 200;
  double min_plane_fraction = 0.15;  //!< remove the plane only if it holds this share of points
  double cluster_tolerance = 0.04;  //!< Euclidean clustering distance, metres
  int min_cluster_points = 30;
};

//! Returns a CV_8UC1 mask of the image size with the chosen cluster's pixels set (with the
//! stride's gaps filled), or an empty Mat when no cluster is found. `depth` is CV_32FC1 metres.
//! Throws InputError on a bad depth image.
cv::Mat segment_box_from_depth(const cv::Mat& depth, const cv::Rect& box, const Intrinsics& K,
                               const BoxSegmentationConfig& config);

}  // namespace pom
