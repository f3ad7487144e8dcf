#pragma once
// Internal to libmemory: the depth segmentation shared by box_segmentation.cpp (one box, the
// cluster it is about) and geometry_detector.cpp (the whole frame, every cluster). PCL stays in
// box_segmentation.cpp; this header is PCL-free. The rules are box_segmentation.hpp's 1-3 and 5.

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "pom/memory/box_segmentation.hpp"

namespace pom::detail {

//! Samples of a region of a depth image, with the support planes removed and the rest
//! clustered (rules 1-3 of box_segmentation.hpp).
struct DepthClusters {
  cv::Rect roi;  //!< the region, clipped to the image
  int stride = 1, grid_w = 0, grid_h = 0;
  std::vector<Eigen::Vector3f> points;     //!< camera frame, one per valid-depth sample
  std::vector<cv::Point> pixel_of;         //!< sample → pixel
  std::vector<int> grid;                   //!< stride cell (row-major) → sample, or -1
  std::vector<std::vector<int>> clusters;  //!< sample indices, largest first
  int support_planes_removed = 0;
  int object_faces_kept = 0;
  int removed_points = 0;  //!< samples removed with the support planes
};

//! Rules 1-3 over `roi` of `depth` (CV_32FC1 metres, the intrinsics' size; checked by the
//! caller). Clusters smaller than config.min_cluster_points are dropped. `up` is the world's up
//! direction in the camera frame (unit), for config.support_max_tilt_deg; nullptr = unknown.
DepthClusters cluster_depth(const cv::Mat& depth, const cv::Rect& roi, const Intrinsics& K,
                            const BoxSegmentationConfig& config,
                            const Eigen::Vector3d* up = nullptr);

//! Rule 5: a CV_16UC1 image of the depth's size, 0 outside `c.roi`; every pixel of the region
//! with valid depth takes label_of_sample[i] of the nearest (in 3D, within
//! config.cluster_tolerance) of the up to four samples at its stride cell's corners, 0 when none
//! is near. `label_of_sample` has one entry per sample (0 = none). With `regions`, only the
//! pixels inside them (within c.roi) are labelled, the rest stay 0.
cv::Mat label_pixels(const DepthClusters& c, const std::vector<std::uint16_t>& label_of_sample,
                     const cv::Mat& depth, const Intrinsics& K, const BoxSegmentationConfig& config,
                     const std::vector<cv::Rect>* regions = nullptr);
//! label_pixels() for the pixels of `region` (inside c.roi) into `labels`.
void label_region(const DepthClusters& c, const std::vector<std::uint16_t>& label_of_sample,
                  const cv::Mat& depth, const Intrinsics& K, const BoxSegmentationConfig& config,
                  const cv::Rect& region, cv::Mat& labels);

}  // namespace pom::detail
