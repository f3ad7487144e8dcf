#pragma once
// Camera trajectories through an apartment: an occupancy grid of the floor with A* paths
// between free points, and a camera path built from walking, turning, looking at things and
// looking around, sampled at 15 Hz. The camera is the eye of a person ~1.5 m tall (the sensor
// height of the authors' habitat setup) who walks at up to 1.1 m/s and turns smoothly.

#include <optional>
#include <string>
#include <vector>

#include "pom/memory/camera.hpp"
#include "pom/sim/apartment.hpp"

namespace pom::sim {

//! Free floor: cells not within `radius` of a wall or of furniture (closed doors included).
class NavGrid {
 public:
  explicit NavGrid(const Apartment& apt, double cell = 0.05, double radius = 0.25);
  bool free(const Eigen::Vector2d& p) const;
  //! The free cell centre nearest to p (breadth-first), or nullopt when none within 1.5 m.
  std::optional<Eigen::Vector2d> nearest_free(const Eigen::Vector2d& p) const;
  //! A* path (8-connected), shortcut where the straight line stays free. Empty if none.
  std::vector<Eigen::Vector2d> plan(const Eigen::Vector2d& from, const Eigen::Vector2d& to) const;
  //! True when the straight segment stays on free cells.
  bool line_free(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const;
  //! Label of the connected free region holding p (-1 when p is not free): two points are
  //! mutually reachable exactly when their labels are equal.
  int component(const Eigen::Vector2d& p) const;
  //! Free cells of the largest connected region, as a share of all free cells.
  double largest_component_share() const;

 private:
  int index(int ix, int iy) const { return iy * nx_ + ix; }
  bool cell_free(int ix, int iy) const {
    return ix >= 0 && iy >= 0 && ix < nx_ && iy < ny_ && free_[index(ix, iy)];
  }
  Eigen::Vector2d centre(int ix, int iy) const {
    return origin_ + cell_ * Eigen::Vector2d(ix + 0.5, iy + 0.5);
  }
  double cell_;
  Eigen::Vector2d origin_;
  int nx_ = 0, ny_ = 0;
  std::vector<char> free_;
  std::vector<int> label_;
  std::vector<int> label_size_;
};

//! What the camera wearer does at a frame (for the filler narrations).
enum class Activity { kWalk, kTurn, kLook, kLookAround };

struct CameraSample {
  Pose pose;  //!< true camera-to-world pose
  Activity activity = Activity::kLook;
  int target = 0;  //!< object looked at (kLook), 0 when none
  int room = -1;   //!< room the camera is in
};

struct CameraPathConfig {
  double hz = 15.0;                //!< frame rate
  double eye_height = 1.5;         //!< metres
  double walk_speed = 1.1;         //!< m/s, top speed (a brisk indoor walk)
  double walk_accel = 1.5;         //!< m/s^2
  double turn_rate_deg = 90;       //!< deg/s, top rate while walking
  double turn_in_place_deg = 120;  //!< deg/s, average rate of a turn in place
  double walk_pitch_deg = -14;     //!< looking slightly down while walking
};

class CameraPath {
 public:
  CameraPath(const Apartment& apt, const NavGrid& nav, const CameraPathConfig& config = {});

  //! Places the camera (no frames emitted).
  void start(const Eigen::Vector2d& position, const Eigen::Vector3d& look_target);
  //! Walks along a planned path to `goal`, ending turned towards `look_target`. Throws
  //! std::runtime_error when no path exists.
  void walk_to(const Eigen::Vector2d& goal, const Eigen::Vector3d& look_target, int target = 0);
  //! Turns in place (smoothstep) to look at `target_point` over at least `seconds`.
  void turn_to(const Eigen::Vector3d& target_point, double seconds, int target = 0);
  //! Keeps looking at the current point with a slight head sway.
  void hold(int frames, int target = 0);
  //! Sweeps the gaze from the current point to `b` and back to where it started.
  void pan(const Eigen::Vector3d& b, double seconds, int target = 0);
  //! Turns a full circle in place (or `turns` of one), looking slightly down.
  void look_around(double seconds, double turns = 1.0);

  int frames() const { return int(samples_.size()); }
  const std::vector<CameraSample>& samples() const { return samples_; }
  std::vector<CameraSample>&& take() { return std::move(samples_); }
  const Eigen::Vector2d& position() const { return pos_; }
  const Eigen::Vector3d& gaze_point() const { return gaze_; }
  const CameraPathConfig& config() const { return config_; }

 private:
  void emit(Activity a, int target, double bob = 0.0);
  void look_angles(const Eigen::Vector3d& p, double& yaw, double& pitch) const;
  const Apartment& apt_;
  const NavGrid& nav_;
  CameraPathConfig config_;
  Eigen::Vector2d pos_ = Eigen::Vector2d::Zero();
  double yaw_ = 0, pitch_ = 0;
  Eigen::Vector3d gaze_ = Eigen::Vector3d::Zero();  //!< point currently looked at
  std::vector<CameraSample> samples_;
};

//! Camera pose from eye position, yaw (from +x, counter-clockwise) and pitch (up positive).
Pose pose_from_angles(const Eigen::Vector3d& eye, double yaw, double pitch);

}  // namespace pom::sim
