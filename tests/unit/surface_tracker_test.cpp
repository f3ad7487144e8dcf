// The pose refinement against the room's surfaces (SurfaceTracker): frames of a box-shaped room
// with furniture, ray cast here, seen from poses that drift.

#include "pom/memory/surface_tracker.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

constexpr double kDeg = M_PI / 180.0;

struct Box {
  Eigen::Vector3d min, max;
  bool inside = false;  //!< the room: seen from within
};

// A 5 x 4 x 2.6 m room with a table, a cabinet and a shelf (z up).
std::vector<Box> room() {
  return {{{0, 0, 0}, {5, 4, 2.6}, true},
          {{1.5, 1.2, 0}, {2.7, 2.0, 0.75}},
          {{4.4, 0.3, 0}, {5.0, 1.1, 1.1}},
          {{0.0, 2.8, 0}, {0.4, 3.9, 1.8}}};
}

// Distance along the ray to the first surface.
double cast(const std::vector<Box>& boxes, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double best = std::numeric_limits<double>::infinity();
  for (const Box& b : boxes) {
    double lo = -std::numeric_limits<double>::infinity(), hi = -lo;
    for (int i = 0; i < 3; ++i) {
      const double t1 = (b.min[i] - o[i]) / d[i], t2 = (b.max[i] - o[i]) / d[i];
      lo = std::max(lo, std::min(t1, t2));
      hi = std::min(hi, std::max(t1, t2));
    }
    if (lo > hi) continue;
    const double t = b.inside ? hi : lo;
    if (t > 1e-6 && t < best) best = t;
  }
  return best;
}

const Intrinsics kCamera = Intrinsics::from_hfov(640, 480, 70 * kDeg);

// Planar depth of the scene seen from `pose` (camera to world). `carried`: a 30 cm cube held
// 0.6 m in front of the camera, moving with it.
cv::Mat render(const std::vector<Box>& scene, const Pose& pose, bool carried = false) {
  std::vector<Box> boxes = scene;
  if (carried) {
    const Eigen::Vector3d c = pose.to_world({0.0, 0.0, 0.6});
    boxes.push_back({c - Eigen::Vector3d::Constant(0.15), c + Eigen::Vector3d::Constant(0.15)});
  }
  cv::Mat depth(kCamera.height, kCamera.width, CV_32FC1);
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const Eigen::Vector3d ray_cam((u - kCamera.cx) / kCamera.fx, (v - kCamera.cy) / kCamera.fy,
                                    1.0);
      const double t = cast(boxes, pose.t, (pose.R * ray_cam).normalized());
      depth.at<float>(v, u) = float(t / ray_cam.norm());  // planar depth
    }
  }
  return depth;
}

// A camera at `at` looking along heading `yaw_deg` (about z), tilted down by `down_deg`.
Pose looking(const Eigen::Vector3d& at, double yaw_deg, double down_deg) {
  const Eigen::Matrix3d level = (Eigen::Matrix3d() << 0, 0, 1, -1, 0, 0, 0, -1, 0).finished();
  Pose p;
  p.R = Eigen::AngleAxisd(yaw_deg * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix() * level *
        Eigen::AngleAxisd(-down_deg * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  p.t = at;
  return p;
}

// The pose source's estimate of `truth` when its world has drifted by `drift` (world of the
// estimate <- true world).
Pose estimate(const Pose& drift, const Pose& truth) {
  return {drift.R * truth.R, drift.R * truth.t + drift.t};
}

// The walk: along the room and back, turning, 1.4 m up, 20 degrees down.
Pose walk(int i, int n) {
  const double s = double(i) / (n - 1);
  const double x = 1.0 + 2.5 * std::sin(M_PI * s);
  return looking({x, 3.0 - 1.2 * s, 1.4}, -40 + 300 * s, 20);
}

double position_error(const Pose& a, const Pose& b) { return (a.t - b.t).norm(); }
double angle_error_deg(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd(a.R * b.R.transpose()).angle() / kDeg;
}

TEST(SurfaceTracker, PosesThatDoNotDriftAreUsedExactly) {
  SurfaceTracker tracker({});
  const std::vector<Box> scene = room();
  constexpr int kFrames = 40;
  for (int i = 0; i < kFrames; ++i) {
    const Pose truth = walk(i, kFrames);
    const SurfaceAlignment a = tracker.track(truth, render(scene, truth), kCamera);
    if (i > 0) {
      EXPECT_GT(a.inliers, 500) << "frame " << i;
      EXPECT_FALSE(a.used) << "frame " << i << ": " << 1e3 * a.change_m << " mm";
    }
    const Pose c = tracker.correct(truth);
    ASSERT_EQ(c.t, truth.t) << "frame " << i;
    ASSERT_EQ(c.R, truth.R) << "frame " << i;
  }
  EXPECT_GT(tracker.voxels(), 1000u);
}

TEST(SurfaceTracker, ADriftingPoseIsHeldToTheRoomItFirstSaw) {
  SurfaceTracker tracker({});
  const std::vector<Box> scene = room();
  constexpr int kFrames = 60;
  double worst = 0, worst_deg = 0, worst_given = 0;
  for (int i = 0; i < kFrames; ++i) {
    // The pose source drifts 15 cm and 3 degrees of heading by the end, steadily.
    const double s = double(i) / (kFrames - 1);
    Pose drift;
    drift.R = Eigen::AngleAxisd(3.0 * s * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    drift.t = Eigen::Vector3d(0.08 * s, 0.06 * s, 0.02 * s);
    const Pose truth = walk(i, kFrames);
    const Pose given = estimate(drift, truth);
    tracker.track(given, render(scene, truth), kCamera);
    const Pose corrected = tracker.correct(given);
    worst = std::max(worst, position_error(corrected, truth));
    worst_deg = std::max(worst_deg, angle_error_deg(corrected, truth));
    worst_given = std::max(worst_given, position_error(given, truth));
  }
  std::cout << "worst camera error: given " << 100 * worst_given << " cm, corrected " << 100 * worst
            << " cm, " << worst_deg << " deg\n";
  EXPECT_GT(worst_given, 0.14);
  EXPECT_LT(worst, 0.01);
  EXPECT_LT(worst_deg, 0.3);
}

TEST(SurfaceTracker, AJumpOfTheGivenPoseIsPulledBackToTheMap) {
  // A revisit after drift: the given pose is 8 cm and 1.5 degrees off at once.
  SurfaceTracker tracker({});
  const std::vector<Box> scene = room();
  for (int i = 0; i < 10; ++i) {
    const Pose truth = looking({2.5, 3.2, 1.4}, -90 + 4 * i, 20);
    tracker.track(truth, render(scene, truth), kCamera);
  }
  const Pose truth = looking({2.5, 3.2, 1.4}, -50, 20);
  Pose given = truth;  // 1.5 degrees of heading and 8 cm off
  given.R = Eigen::AngleAxisd(1.5 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix() * truth.R;
  given.t += Eigen::Vector3d(0.06, -0.05, 0.01);
  const SurfaceAlignment a = tracker.track(given, render(scene, truth), kCamera);
  EXPECT_TRUE(a.used);
  EXPECT_LT(position_error(tracker.correct(given), truth), 0.01);
  EXPECT_LT(angle_error_deg(tracker.correct(given), truth), 0.2);
}

TEST(SurfaceTracker, AFloorAloneLeavesTheSlideOverItToThePoseSource) {
  // Looking straight down at the empty floor: height, roll and pitch are measured; sliding
  // over the floor and turning about the vertical are not, and keep the given pose.
  SurfaceTracker tracker({});
  const std::vector<Box> scene = {{{-50, -50, 0}, {50, 50, 10}, true}};
  Pose truth = looking({0, 0, 1.2}, 0, 90);
  tracker.track(truth, render(scene, truth), kCamera);
  for (int i = 1; i <= 5; ++i) {
    truth.t.x() += 0.1;  // the camera moves 10 cm per frame; the given pose also says 3 cm up
    Pose given = truth;
    given.t.z() += 0.03;
    const SurfaceAlignment a = tracker.track(given, render(scene, truth), kCamera);
    EXPECT_GE(a.degenerate, 3) << "frame " << i;
    const Pose c = tracker.correct(given);
    EXPECT_NEAR(c.t.z(), truth.t.z(), 0.003) << "frame " << i;
    EXPECT_NEAR(c.t.x(), truth.t.x(), 1e-9) << "frame " << i;
    EXPECT_NEAR(c.t.y(), truth.t.y(), 1e-9) << "frame " << i;
  }
}

TEST(SurfaceTracker, AnObjectCarriedWithTheCameraDoesNotHoldThePoseBack) {
  // Over a bare floor with a box held in front of the camera: the box is the only thing that
  // measures the slide, and it moves with the camera. Left in, it pins the camera to where
  // the box was; given as movable (what the memory updater does for small lifted objects) it
  // is ignored and the slide is the pose source's.
  const std::vector<Box> scene = {{{-50, -50, 0}, {50, 50, 10}, true}};
  const cv::Rect held(60, 0, 520, 480);  // the box's pixels (and some floor)
  for (const bool masked : {false, true}) {
    SurfaceTracker tracker({});
    Pose truth = looking({0, 0, 1.2}, 0, 60);
    tracker.track(truth, render(scene, truth, true), kCamera,
                  masked ? std::vector{held} : std::vector<cv::Rect>{});
    double slide = 0;
    for (int i = 1; i <= 5; ++i) {
      truth.t.x() += 0.05;
      tracker.track(truth, render(scene, truth, true), kCamera,
                    masked ? std::vector{held} : std::vector<cv::Rect>{});

      slide = std::max(slide, position_error(tracker.correct(truth), truth));
    }
    if (masked) {
      EXPECT_LT(slide, 0.003);
    } else {
      EXPECT_GT(slide, 0.02) << "the carried box should drag the unmasked tracker";
    }
  }
}

TEST(SurfaceTracker, FramesWithoutDepthChangeNothing) {
  SurfaceTracker tracker({});
  const std::vector<Box> scene = room();
  const Pose truth = walk(0, 10);
  tracker.track(truth, render(scene, truth), kCamera);
  const std::size_t voxels = tracker.voxels();
  cv::Mat holes(kCamera.height, kCamera.width, CV_32FC1,
                cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  Pose off = truth;
  off.t.x() += 0.05;
  const SurfaceAlignment a = tracker.track(off, holes, kCamera);
  EXPECT_EQ(a.samples, 0);
  EXPECT_FALSE(a.used);
  EXPECT_EQ(tracker.correct(off).t, off.t);
  EXPECT_EQ(tracker.voxels(), voxels);
  EXPECT_EQ(tracker.track(off, cv::Mat(), kCamera).samples, 0);
}

TEST(SurfaceTracker, TheMapStopsGrowingAtItsLimit) {
  SurfaceTrackerConfig config;
  config.max_voxels = 300;
  SurfaceTracker tracker(config);
  const std::vector<Box> scene = room();
  for (int i = 0; i < 10; ++i) {
    const Pose truth = walk(i, 10);
    tracker.track(truth, render(scene, truth), kCamera);
  }
  EXPECT_EQ(tracker.voxels(), 300u);
  EXPECT_GT(tracker.voxels_refused(), 0u);
}

TEST(SurfaceTracker, BadSettingsAreNamed) {
  auto refused = [](auto change) {
    SurfaceTrackerConfig c;
    change(c);
    try {
      c.validate();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(refused([](auto& c) { c.voxel_m = 0; }).find("surface.voxel_m"), std::string::npos);
  EXPECT_NE(refused([](auto& c) { c.gate_m = std::nan(""); }).find("gate_m"), std::string::npos);
  EXPECT_NE(refused([](auto& c) { c.max_depth_m = 0.1; }).find("max_depth_m"), std::string::npos);
  EXPECT_NE(refused([](auto& c) { c.stride_px = 0; }).find("stride_px"), std::string::npos);
  EXPECT_NE(refused([](auto& c) { c.min_constraint = -1; }).find("min_constraint"),
            std::string::npos);
  EXPECT_EQ(refused([](auto&) {}), "");
}

}  // namespace
}  // namespace pom
