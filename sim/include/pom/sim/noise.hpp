#pragma once
// Sensor and detector noise of the simulator, in three presets (none, realistic, hard): pose
// jitter and drift (the pose written to poses.txt is the noisy estimate, as a SLAM front end
// would give; the ground truth keeps the true geometry; this is the noisy-pose ablation of the
// paper's Table 6), depth noise and holes, mask erosion / dilation, missed and spurious
// detections and category confusion. Every draw comes from a stream seeded by (seed, frame,
// kind), so a sequence is reproduced bit for bit and switching one kind of noise on does not
// change the others.

#include <cstdint>
#include <string>
#include <vector>

#include "pom/memory/camera.hpp"
#include "pom/memory/frame.hpp"

namespace pom::sim {

struct NoiseConfig {
  std::string name = "none";
  // Pose (values at 1 s of sequence; drift is a random walk started at frame 0).
  double pose_jitter_m = 0;              //!< white translation noise per frame, sigma per axis
  double pose_jitter_deg = 0;            //!< white rotation noise per frame, sigma per axis
  double drift_m_per_sqrt_s = 0;         //!< horizontal translation drift, sigma after 1 s
  double drift_yaw_deg_per_sqrt_s = 0;   //!< heading drift, sigma after 1 s
  double drift_tilt_deg_per_sqrt_s = 0;  //!< roll / pitch drift, sigma after 1 s
  // Depth, modelled on a structured-light sensor (Kinect v1: focal length x baseline about
  // 580 px x 7.5 cm): the disparity d = fb / z gets Gaussian noise and is quantised to 1/8 px,
  // so the depth error grows with z^2 (about 3 mm per step at 1 m, 26 mm at 3 m) and
  // neighbouring pixels share values as on the real sensor.
  double depth_sigma_m = 0;           //!< extra white noise on z, metres
  double disparity_sigma_px = 0;      //!< disparity noise, pixels
  double disparity_step_px = 0;       //!< disparity quantisation (0 = none)
  double focal_baseline_px_m = 43.5;  //!< f * b of the modelled sensor, pixel metres
  double depth_dropout = 0;           //!< share of pixels set to 0 at random
  int depth_hole_blobs = 0;           //!< elliptic holes per frame
  double depth_hole_radius_px = 0;    //!< largest blob radius at 640 px width
  double depth_edge_dropout = 0;      //!< share of pixels on depth edges (> 10 cm steps) set to 0
  double max_depth_m = 0;             //!< farther readings become 0 (0 = no limit)
  // Detections.
  int mask_morph_px = 0;          //!< largest erosion / dilation radius at 640 px width
  double mask_morph_prob = 0;     //!< share of masks eroded or dilated
  double miss_rate = 0;           //!< share of detections dropped
  double spurious_per_frame = 0;  //!< mean number of spurious detections per frame
  double confusion_rate = 0;      //!< share of detections given another category
  double score_min = 1.0;         //!< true detections get a score in [score_min, 1]

  //! "none", "realistic" or "hard". Throws std::invalid_argument naming the preset otherwise.
  static NoiseConfig preset(const std::string& name);
  static const std::vector<std::string>& preset_names();
};

class NoiseModel {
 public:
  NoiseModel(const NoiseConfig& config, std::uint64_t seed, double hz);

  const NoiseConfig& config() const { return config_; }
  //! The estimated pose of the next frame (call once per frame, in order from frame 0).
  Pose next_pose(const Pose& true_pose);
  //! Adds noise and holes to a metric depth image (CV_32FC1) in place.
  void corrupt_depth(std::int64_t frame, cv::Mat& depth) const;
  //! Drops, relabels, erodes / dilates detections and adds spurious ones (GT id 0). `ids` is
  //! the GT id per detection and is kept in step. `categories` are the labels a spurious or
  //! confused detection may get.
  void corrupt_detections(std::int64_t frame, const cv::Size& image,
                          std::vector<Detection>& detections, std::vector<int>& ids,
                          const std::vector<std::string>& categories) const;

 private:
  NoiseConfig config_;
  std::uint64_t seed_;
  double hz_;
  // Pose drift state.
  std::int64_t pose_frame_ = 0;
  Eigen::Vector3d drift_t_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d drift_r_ = Eigen::Vector3d::Zero();  //!< roll, pitch, yaw (radians)
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
};

}  // namespace pom::sim
