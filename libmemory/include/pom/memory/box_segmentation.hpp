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
//     faces (counting only points within `support_band` of the plane, when set); or when its
//     inliers spread wider than `support_min_extent` (off by default). With
//     `plane_min_component`, small pieces of the plane apart from its main parts are not inliers.
//     Support planes are removed (at most `max_planes` of them: floor + wall); an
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
  //! RANSAC draws its planes from every n-th point in play and their inliers are then counted
  //! on all of them (1 = RANSAC on all points, the box default; a frame has ~30,000 samples).
  int plane_fit_stride = 1;
  //! remove the plane only if it holds this share of the points in play (see rule 2 above)
  double min_plane_fraction = 0.15;
  //! ... and at least this share of all samples (0 = no such bound, the box default). On a
  //! frame, once the room's planes are out, a "plane" of the few points left is often a line
  //! of objects at one depth.
  double min_plane_share_of_all = 0.0;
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
  //! A plane is also a support when its inliers (the largest connected piece of them, with
  //! plane_min_component) spread at least this far (metres, the 5th to the 95th percentile
  //! along their longest in-plane direction): no object face is that wide,
  //! while a table top seen with its legs and the floor beneath fails the side rule. 0 = off
  //! (one box: its planes are as small as the box); the geometry detector uses it on frames.
  double support_min_extent = 0.0;
  //! Only points within this distance of the plane (metres) count for the side rule; 0 = all.
  //! On a whole frame, the next room seen through a doorway lies behind a wall and would make
  //! it look like an object's face; what stands on a support is near it.
  double support_band = 0.0;
  //! The side rule also needs this many points on the camera side, as a share of the plane's
  //! inliers (0 = none: the box default). A lone face of an object (a screen, a microwave's
  //! front) has nothing near it on either side, which must not make it a support.
  double support_min_evidence = 0.0;
  //! A plane keeps only the connected pieces (8-connected on the stride grid) holding at least
  //! this share of its inliers (0 = every inlier, the box default). RANSAC's plane is infinite:
  //! on a frame it also catches the silhouettes of objects standing at the depth of a wall or a
  //! cabinet front, which would cut them apart.
  double plane_min_component = 0.0;
  //! When the world's up direction is known (the geometry detector, from the pose), a plane
  //! whose normal is within this many degrees of it, with the camera above it, is a support
  //! (floor, table top, counter, shelf) when things stand on it: at least support_min_evidence
  //! of its inliers' count of points above it (within support_band) and seen over its largest
  //! piece in the image; an empty horizontal face (a cabinet's top) stays. 0 = off.
  double support_max_tilt_deg = 0.0;
  //! With the up direction known, a vertical plane (within support_max_tilt_deg) is a wall, a
  //! support, when its inliers rise this far above the camera (metres), else the face of an
  //! object (the side rule is not used for it). 0 = never a wall by this rule.
  double wall_min_rise = 0.0;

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
