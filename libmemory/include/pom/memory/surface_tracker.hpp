#pragma once
// Pose refinement against a surface map of the scene (ours, not in the paper or the authors'
// implementation; docs/algorithms.md, Drift). The poses that come with the frames are a SLAM or
// odometry estimate that drifts; the depth images themselves say where the camera is, because
// the room does not move. `SurfaceTracker` keeps a sparse voxel map of the surfaces seen so far
// (walls, floor, furniture: per voxel a mean point and a mean normal) and aligns each frame's
// depth with it by point-to-plane ICP (as in KinectFusion, with the map as the model), starting
// from the last correction. The frame's pose is corrected before anything is lifted or matched,
// and the frame's surfaces are then added to the map at the corrected pose: the memory stays in
// the world of the first frame however far the pose source has drifted by the time a place is
// seen again.
//
// Robust by construction rather than by tuning: point-to-plane residuals with Huber weights and
// a gate that shrinks over the iterations (a moved object or a person is an outlier), a prior
// that holds the directions the view does not constrain (a flat wall says nothing about sliding
// along it) at the pose source's estimate, and a check of the result (enough inliers) that keeps
// the last correction when the alignment is not trustworthy. A correction smaller than
// `deadband` is not applied: poses that do not drift are used exactly as given.

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "pom/memory/camera.hpp"

namespace pom {

struct SurfaceTrackerConfig {
  double voxel_m = 0.04;  //!< map resolution (edge of a voxel), m
  int stride_px = 8;      //!< aligned: depth samples every stride_px pixels both ways
  int map_stride_px = 4;  //!< added to the map: every map_stride_px pixels (denser, so
                          //!< that the voxels of a surface have no holes between samples)
  //! A frame is added to the map when the camera has moved this far or turned this much since
  //! the last frame added (a still camera adds nothing new), m and degrees.
  double map_min_move_m = 0.05;
  double map_min_turn_deg = 3.0;
  double min_depth_m = 0.2;  //!< depth samples outside [min, max] are not used
  double max_depth_m = 5.0;
  int iterations = 10;           //!< Gauss-Newton steps per frame at most
  double gate_m = 0.15;          //!< association gate of the first step, m
  double min_gate_m = 0.03;      //!< ... shrinking to this by the last step
  double max_normal_deg = 35.0;  //!< a frame normal and a map normal this far apart: no pair
  double huber_m = 0.01;         //!< residuals beyond this are down-weighted
  double point_sigma_m = 0.01;   //!< noise of one point-to-plane residual (data weight)
  double prior_sigma_m = 0.02;   //!< prior on the change per frame: holds unconstrained directions
  double prior_sigma_deg = 1.0;
  //! A direction of the correction (an eigenvector of the data's information) is measured when
  //! the samples constrain it as much as this many samples facing it would; the others keep the
  //! pose source's estimate (a floor alone says nothing about sliding over it).
  double min_constraint = 50;
  //! Lifted objects smaller than this (box diagonal, m) are left out of the alignment: things
  //! that can be carried are the things that move, the room's surfaces are what stays.
  double max_movable_m = 0.8;
  int min_inliers = 200;             //!< fewer pairs within min_gate_m: the alignment is not used
  double min_inlier_fraction = 0.3;  //!< ... or fewer than this share of the samples
  double deadband_m = 0.002;         //!< a smaller change of the correction is not applied
  double deadband_deg = 0.05;
  int max_voxels = 1 << 20;  //!< map size limit (about 60 MB); new surfaces beyond it are not kept
  void validate() const;     //!< throws InputError naming the bad key
};

//! What one frame's alignment did.
struct SurfaceAlignment {
  int samples = 0;  //!< depth samples with a normal
  int inliers = 0;  //!< of those, paired with the map within min_gate_m at the end
  int iterations = 0;
  int degenerate = 0;     //!< directions the view did not constrain (kept as given)
  bool used = false;      //!< the alignment changed the correction
  double change_m = 0;    //!< translation of the correction change at the camera, m
  double change_deg = 0;  //!< rotation of the correction change, degrees
};

class SurfaceTracker {
 public:
  explicit SurfaceTracker(SurfaceTrackerConfig config);

  //! World of the memory <- world of the poses (identity until an alignment moves it).
  const Pose& correction() const { return correction_; }
  //! Aligns the frame (camera-to-world `pose` from the pose source, CV_32FC1 depth in metres,
  //! 0 or non-finite = no measurement) with the map, updates the correction and adds the
  //! frame's surfaces to the map at the corrected pose. The first frame only builds the map.
  //! `movable`: image rectangles of the frame's objects small enough to move (max_movable_m),
  //! whose pixels are not used.
  SurfaceAlignment track(const Pose& pose, const cv::Mat& depth, const Intrinsics& k,
                         const std::vector<cv::Rect>& movable = {});
  //! `pose` (camera to the poses' world) in the memory's world.
  Pose correct(const Pose& pose) const;
  std::size_t voxels() const { return map_.size(); }
  std::uint64_t voxels_refused() const { return refused_; }  //!< not kept: max_voxels reached

 private:
  struct Sample {
    Eigen::Vector3f p;  //!< camera frame
    Eigen::Vector3f n;  //!< camera frame, towards the camera
  };
  struct Voxel {
    Eigen::Vector3f point = Eigen::Vector3f::Zero();   //!< mean point
    Eigen::Vector3f normal = Eigen::Vector3f::Zero();  //!< sum of unit normals (mean direction)
    std::uint32_t count = 0;
  };
  //! Voxels by key, open addressing with linear probing in a power-of-two table kept at most
  //! half full. std::unordered_map allocates a node per voxel, and the alignment looks up
  //! thousands of voxels per step: a cache miss each (measured: 26 % of pom_offline's time).
  class VoxelTable {
   public:
    const Voxel* find(std::uint64_t key) const;
    //! The voxel of `key`, made if new; nullptr when new and the table holds `limit` voxels.
    Voxel* find_or_add(std::uint64_t key, std::size_t limit);
    std::size_t size() const { return size_; }
    bool empty() const { return size_ == 0; }

   private:
    void grow();
    struct Slot {
      std::uint64_t key;  //!< kEmpty = free
      Voxel voxel;
    };
    std::vector<Slot> slots_;  //!< key and voxel side by side: one cache line per probe
    std::size_t size_ = 0;
  };
  //! Points with normals every `stride` pixels, outside `movable`.
  void sample(const cv::Mat& depth, const Intrinsics& k, const std::vector<cv::Rect>& movable,
              int stride, std::vector<Sample>& out) const;
  std::uint64_t key(const Eigen::Vector3f& w) const;
  //! The map voxel a world point at `w` with normal `n` pairs with, or nullptr.
  const Voxel* pair(const Eigen::Vector3f& w, const Eigen::Vector3f& n, float gate) const;
  bool pairs_with(const Voxel& x, const Eigen::Vector3f& w, const Eigen::Vector3f& n,
                  float gate) const;
  //! pair() for sample i, reusing the last step's result while the sample stays in its voxel.
  const Voxel* pair_cached(std::size_t i, const Eigen::Vector3f& w, const Eigen::Vector3f& n,
                           float gate);
  //! Adds the frame's surfaces (every map_stride_px pixels) at `pose`, when the camera has moved
  //! enough since the last frame added.
  void integrate(const Pose& pose, const cv::Mat& depth, const Intrinsics& k,
                 const std::vector<cv::Rect>& movable);

  SurfaceTrackerConfig config_;
  Pose correction_;
  std::optional<Pose> last_added_;   //!< corrected pose of the last frame added to the map
  std::vector<Sample> samples_;      //!< of the frame, for the alignment
  std::vector<Sample> map_samples_;  //!< of the frame, for the map
  struct Cached {
    std::uint64_t key;  //!< voxel of the sample's world point at the last search
    const Voxel* voxel;
  };
  std::vector<Cached> cache_;  //!< per alignment sample, within one frame
  VoxelTable map_;
  std::uint64_t refused_ = 0;
  float cos_normal_ = 0;
  float inverse_voxel_ = 0;
};

}  // namespace pom
