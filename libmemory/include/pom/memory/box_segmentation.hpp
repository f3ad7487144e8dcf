#pragma once
// A built-in stand-in for SAM-2 (Appendix B) when a detector gives only a 2D box: segment the
// object inside the box from depth alone, with PCL: drop the dominant support plane (RANSAC),
// cluster the rest (Euclidean clustering) and keep the cluster the box is about.
//
// The rules (not in the paper; the authors always have SAM-2 masks):
//  1. Sample the box's pixels with `pixel_stride`, keep valid depth, back-project into the
//     camera frame.
//  2. Planes. Up to `max_plane_attempts` times: fit a plane (pcl::SACSegmentation, RANSAC,
//     fixed seed, so the result is deterministic) to the points not yet removed or set aside
//     (the points "in play"). Stop when it holds fewer than `min_plane_fraction` of the points
//     in play (or fewer than min_cluster_points). Otherwise it is
//     a *support* plane (floor, wall, table top) when at least `support_side_fraction` of the
//     other points that are clearly off it (> plane_distance) lie on the camera's side: things
//     stand in front of a support, while the rest of a convex object lies behind one of its own
//     faces. Support planes are removed (at most `max_planes` of them: floor + wall); an
//     object face is only set aside from further plane fits and stays for clustering.
//  3. Euclidean clustering (pcl::EuclideanClusterExtraction, KdTree) of what is left: of the
//     centroids of voxels of cluster_leaf_fraction × cluster_tolerance, each sample taking
//     its voxel's cluster (clusters of fewer than min_cluster_points samples are dropped).
//  4. The cluster the box is about maximises count × exp(−d / r), where d is the distance of
//     the cluster's pixel centroid from the box centre and r is the box's half-diagonal: big
//     and central wins, a big background blob at the box's edge loses to a central object.
//  5. Mask: every pixel of the box with valid depth takes the label of the nearest (in 3D) of
//     the up to four samples of its stride cell corners, if that one is within
//     cluster_tolerance; so the gaps are filled without bleeding across depth edges, and only
//     pixels with valid depth are set (lifting then sees valid pixels of that cluster only).
// Known loss: object points within plane_distance of a removed support plane (the bottom
// band of an object standing on the floor) are removed with it.

#include <opencv2/core.hpp>

#include "pom/memory/camera.hpp"

namespace pom {

struct BoxSegmentationConfig {
  int pixel_stride = 2;  //!< sample every n-th pixel of the box in both directions
  double min_depth = 0.05, max_depth = 20.0;  //!< metres; other readings are holes
  double plane_distance = 0.02;               //!< RANSAC inlier distance, metres
  int plane_max_iterations = 200;
  //! remove the plane only if it holds this share of the points in play (see rule 2 above)
  double min_plane_fraction = 0.15;
  //! Euclidean clustering distance, metres. Must exceed the sample spacing on the most oblique
  //! surface of the object (pixel_stride × z / fx / sin(viewing angle)), or its faces split.
  double cluster_tolerance = 0.04;
  int min_cluster_points = 30;  //!< sampled points (after the stride)
  //! Samples are binned into voxels of this × cluster_tolerance before clustering (speed:
  //! ~10x fewer points); 0 clusters every sample.
  double cluster_leaf_fraction = 0.5;
  int max_planes = 2;          //!< support planes removed at most (floor + wall)
  int max_plane_attempts = 4;  //!< plane fits at most (support or object face)
  //! A plane is a support when this share of the clearly-off-plane points is on its camera side.
  double support_side_fraction = 0.8;

  //! Throws InputError naming the bad field.
  void validate() const;
};

//! What segment_box() did, for logs and tests.
struct BoxSegmentationResult {
  cv::Mat mask;            //!< as segment_box_from_depth() returns it
  int sampled_points = 0;  //!< valid-depth samples in the box
  int support_planes_removed = 0;
  int object_faces_kept = 0;  //!< large planes that were not supports (set aside)
  int removed_points = 0;     //!< samples removed with the support planes
  int clusters = 0;
  int chosen_points = 0;  //!< samples of the chosen cluster
  int mask_pixels = 0;    //!< pixels set in the mask
};

//! segment_box_from_depth() with its counters.
BoxSegmentationResult segment_box(const cv::Mat& depth, const cv::Rect& box, const Intrinsics& K,
                                  const BoxSegmentationConfig& config);

//! Returns a CV_8UC1 mask of the image size with the chosen cluster's pixels set (with the
//! stride's gaps filled), or an empty Mat when no cluster is found. `depth` is CV_32FC1 metres.
//! Throws InputError on a bad depth image.
cv::Mat segment_box_from_depth(const cv::Mat& depth, const cv::Rect& box, const Intrinsics& K,
                               const BoxSegmentationConfig& config);

}  // namespace pom
