#pragma once
// Pose-drift correction against the memory (ours, not in the paper or the authors'
// implementation; docs/algorithms.md, Drift). The poses that come with the frames are a SLAM or
// odometry estimate that drifts: after a minute an object seen again lies some centimetres from
// where the memory has it, a small object no longer overlaps its own box and becomes a copy.
// The memory itself is the map to localise against: every static match of a whole view of a
// well-observed object is an anchor (where the frame saw it, where the memory has it). A Kalman
// filter on a 4-DoF correction (translation, and a rotation about the up axis: the directions
// odometry drifts in; roll and pitch are held by gravity) takes the anchors of each frame as
// measurements and the drift rate of the pose source as process noise, so a few noisy anchors
// move it little and many consistent ones move it much. The correction is applied to the next
// frames' pose and observations: the memory stays in the frame of its first observations.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "pom/memory/aabb.hpp"
#include "pom/memory/camera.hpp"
#include "pom/memory/frame.hpp"
#include "pom/memory/surface_tracker.hpp"
#include "pom/memory/up_axis.hpp"

namespace pom {

struct DriftConfig {
  //! On by default: the frame poses are refined against the scene (`method`). Off: the paper,
  //! the poses are used as given.
  bool enabled = true;
  //! "surface" (the default): SurfaceTracker aligns each frame's depth with a map of the room's
  //! surfaces and corrects the frame itself; "anchors": DriftCorrector, a Kalman filter on the
  //! memory's objects, corrects the next frames (on clean poses the anchors' own box noise
  //! moves the memory: docs/algorithms.md, Drift, measured).
  std::string method = "surface";
  SurfaceTrackerConfig surface;
  //! Drift of the pose source, sigma after 1 s (a random walk): translation per axis, m, and
  //! heading, degrees. The filter's process noise.
  double drift_m_per_sqrt_s = 0.005;
  double drift_deg_per_sqrt_s = 0.08;
  //! Noise of one anchor's centre (box noise of a whole view against the memory's average), m.
  double anchor_sigma_m = 0.03;
  //! Anchors a frame needs for a correction; fewer leave the correction as it is.
  int min_anchors = 2;
  //! An anchor's object has at least this many observations in its current box.
  int anchor_min_observations = 5;
  //! Anchors whose centres differ by more than this are not used (a wrong match or a move), m.
  double max_residual = 0.3;
  //! Uncertainty of the correction when the memory already holds objects at the first frame
  //! (a restarted process: the pose source may have drifted since), m and degrees.
  double restart_sigma_m = 0.3;
  double restart_sigma_deg = 5.0;
  void validate() const;  //!< throws InputError naming the bad key
};

//! One correspondence: where the frame (with the current correction) saw an object's centre
//! and where the memory has it.
struct DriftAnchor {
  Eigen::Vector3d observed = Eigen::Vector3d::Zero();
  Eigen::Vector3d mapped = Eigen::Vector3d::Zero();
};

//! Applies a rigid correction (world of the memory <- world of the poses) to a box: the centre
//! moves, the extents stay (first order in the small rotation; exact for translations).
Aabb correct_box(const Pose& correction, const Aabb& box);

//! The filtered correction of one stream of frames.
class DriftCorrector {
 public:
  DriftCorrector(DriftConfig config, UpAxis up);

  //! World of the memory <- world of the poses (identity until anchors arrive).
  const Pose& correction() const { return correction_; }
  //! `pose` (camera to the poses' world) in the memory's world.
  Pose correct(const Pose& pose) const;
  //! Starts the frame at `stamp` seen from `pose` (the poses' world): the uncertainty grows by
  //! the drift since the last frame. `memory_empty` on the first frame: the frame defines the
  //! memory's world (no uncertainty); otherwise the restart uncertainty applies.
  void predict(StampNs stamp, const Pose& pose, bool memory_empty);
  //! Folds one frame's anchors (observed with the current correction) into the correction.
  //! Returns the anchors used (0 when fewer than min_anchors were usable: nothing changed).
  int update(const std::vector<DriftAnchor>& anchors);
  //! Standard deviation of the correction's translation (largest axis), m, and heading, deg.
  double sigma_m() const;
  double sigma_deg() const;

 private:
  DriftConfig config_;
  Eigen::Vector3d axis_;
  Pose correction_;
  //! Covariance of the error of (translation, heading) about `pivot_`, the first camera
  //! position (in the memory's world).
  Eigen::Matrix4d P_ = Eigen::Matrix4d::Zero();
  Eigen::Vector3d pivot_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d camera_ = Eigen::Vector3d::Zero();
  StampNs stamp_ = 0;
  bool started_ = false;
};

}  // namespace pom
