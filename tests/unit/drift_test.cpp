// The drift correction (DriftCorrector): a Kalman filter on translation and heading that
// aligns each frame's view of well-observed objects with the memory's boxes.

#include "pom/memory/drift.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr StampNs kFrame = 66'666'667;  // 15 Hz

const Eigen::Vector3d kCamera(2, 5, 1.5);

UpAxis z_up() { return UpAxis::parse("z"); }

// Objects around a room, about 1-2 m from a camera at kCamera.
std::vector<Eigen::Vector3d> room_objects(int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.5, 1.5), h(0.0, 1.2);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < n; ++i) out.push_back({2.0 + u(rng), 5.0 + u(rng), h(rng)});
  return out;
}

// The pose source's world is the memory's world moved by `drift` (rotation about the camera
// at `camera`, then translation): an object at p is seen at drift(p).
Pose drift_about(const Eigen::Vector3d& camera, double yaw_deg, const Eigen::Vector3d& shift) {
  Pose d;
  d.R = Eigen::AngleAxisd(yaw_deg * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  d.t = camera - d.R * camera + shift;
  return d;
}

Eigen::Vector3d apply(const Pose& p, const Eigen::Vector3d& x) { return p.R * x + p.t; }

// Anchors of one frame: the objects seen through `drift` and then `corrector`'s correction,
// with Gaussian centre noise.
std::vector<DriftAnchor> anchors_of(const std::vector<Eigen::Vector3d>& objects, const Pose& drift,
                                    const DriftCorrector& corrector, double noise,
                                    std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, noise);
  std::vector<DriftAnchor> out;
  for (const auto& p : objects) {
    const Eigen::Vector3d seen = apply(drift, p) + Eigen::Vector3d(n(rng), n(rng), n(rng));
    out.push_back({apply(corrector.correction(), seen), p});
  }
  return out;
}

// How far the corrected view of `p` is from p.
double error_at(const DriftCorrector& c, const Pose& drift, const Eigen::Vector3d& p) {
  return (apply(c.correction(), apply(drift, p)) - p).norm();
}

Pose camera_at(const Eigen::Vector3d& t) {
  Pose p;
  p.t = t;
  return p;
}

TEST(Drift, ConvergesToAConstantDriftOfTranslationAndHeading) {
  const Eigen::Vector3d camera = kCamera;
  const Pose drift = drift_about(camera, 1.5, {0.08, -0.05, 0.01});
  const auto objects = room_objects(8, 1);
  DriftConfig config;
  DriftCorrector c(config, z_up());
  std::mt19937 rng(7);
  // The drift grows in 30 s unseen (no anchors), then the memory's objects are seen again.
  c.predict(0, camera_at(camera), true);
  c.predict(30'000'000'000, camera_at(apply(drift, camera)), false);
  EXPECT_GT(error_at(c, drift, objects[0]) + error_at(c, drift, objects[1]), 0.1);
  for (int f = 1; f <= 60; ++f) {
    c.predict(30'000'000'000 + f * kFrame, camera_at(apply(drift, camera)), false);
    EXPECT_EQ(c.update(anchors_of(objects, drift, c, 0.02, rng)), 8);
  }
  for (const auto& p : objects) EXPECT_LT(error_at(c, drift, p), 0.015);
  const Eigen::AngleAxisd turn(c.correction().R);
  EXPECT_NEAR(turn.angle() * turn.axis().z() / kDeg, -1.5, 0.3);
}

TEST(Drift, StaysPutWithoutDrift) {
  const Eigen::Vector3d camera = kCamera;
  const Pose none = drift_about(camera, 0, Eigen::Vector3d::Zero());
  const auto objects = room_objects(5, 2);
  DriftCorrector c(DriftConfig{}, z_up());
  std::mt19937 rng(3);
  c.predict(0, camera_at(camera), true);
  // A minute at 15 Hz with anchors as noisy as the filter assumes (3 cm): the correction
  // wanders within what the assumed drift rate allows (steady-state sigma about 8 mm per axis).
  double worst = 0;
  for (int f = 1; f <= 900; ++f) {
    c.predict(f * kFrame, camera_at(camera), false);
    c.update(anchors_of(objects, none, c, 0.03, rng));
    for (const auto& p : objects) worst = std::max(worst, error_at(c, none, p));
  }
  EXPECT_LT(worst, 0.045);
  EXPECT_LT(c.sigma_m(), 0.012);
}

TEST(Drift, TheFirstFrameDefinesTheMemoryWorld) {
  const Eigen::Vector3d camera = kCamera;
  const Pose drift = drift_about(camera, 0, {0.1, 0, 0});
  DriftCorrector c(DriftConfig{}, z_up());
  std::mt19937 rng(1);
  c.predict(0, camera_at(camera), true);
  EXPECT_EQ(c.update(anchors_of(room_objects(6, 4), drift, c, 0.0, rng)), 6);
  EXPECT_NEAR(c.correction().t.norm(), 0.0, 1e-9);  // no time has passed: no drift possible
}

TEST(Drift, ARestartAgainstAFullMemoryFindsTheMemoryWorldAtOnce) {
  const Eigen::Vector3d camera = kCamera;
  const Pose drift = drift_about(camera, 2.0, {-0.15, 0.1, 0});
  const auto objects = room_objects(8, 5);
  DriftCorrector c(DriftConfig{}, z_up());
  std::mt19937 rng(2);
  c.predict(0, camera_at(apply(drift, camera)), false);
  for (int f = 1; f <= 3; ++f) {
    c.predict(f * kFrame, camera_at(apply(drift, camera)), false);
    c.update(anchors_of(objects, drift, c, 0.02, rng));
  }
  for (const auto& p : objects) EXPECT_LT(error_at(c, drift, p), 0.03);
}

TEST(Drift, AMovedObjectOrAWrongMatchDoesNotPullTheCorrection) {
  const Eigen::Vector3d camera = kCamera;
  const Pose none = drift_about(camera, 0, Eigen::Vector3d::Zero());
  const auto objects = room_objects(6, 6);
  DriftCorrector c(DriftConfig{}, z_up());
  std::mt19937 rng(4);
  c.predict(0, camera_at(camera), true);
  for (int f = 1; f <= 100; ++f) {
    c.predict(f * kFrame, camera_at(camera), false);
    auto anchors = anchors_of(objects, none, c, 0.01, rng);
    anchors[0].observed += Eigen::Vector3d(0.25, 0, 0);  // within max_residual: left out by the fit
    anchors[1].observed += Eigen::Vector3d(0, 1.0, 0);   // beyond it: left out by the gate
    EXPECT_EQ(c.update(anchors), 4);
  }
  for (std::size_t i = 2; i < objects.size(); ++i) EXPECT_LT(error_at(c, none, objects[i]), 0.02);
}

TEST(Drift, TooFewAnchorsChangeNothing) {
  DriftConfig config;
  config.min_anchors = 3;
  DriftCorrector c(config, z_up());
  c.predict(0, Pose{}, true);
  c.predict(10'000'000'000, Pose{}, false);
  const std::vector<DriftAnchor> two = {{{0, 0, 0}, {0.05, 0, 0}}, {{1, 0, 0}, {1.05, 0, 0}}};
  EXPECT_EQ(c.update(two), 0);
  EXPECT_EQ(c.correction().t, Eigen::Vector3d::Zero());
}

TEST(Drift, CorrectBoxMovesTheCentreAndKeepsTheExtents) {
  Pose c;
  c.R = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  c.t = {1, 0, 0};
  const Aabb b = correct_box(c, Aabb{{1, 0, 0}, {3, 1, 1}});
  EXPECT_TRUE(b.center().isApprox(Eigen::Vector3d(0.5, 2, 0.5)));
  EXPECT_TRUE(b.extent().isApprox(Eigen::Vector3d(2, 1, 1)));
}

TEST(Drift, BadConfigIsRefusedByName) {
  DriftConfig c;
  c.anchor_sigma_m = 0;
  EXPECT_THROW(
      {
        try {
          c.validate();
        } catch (const InputError& e) {
          EXPECT_NE(std::string(e.what()).find("anchor_sigma_m"), std::string::npos);
          throw;
        }
      },
      InputError);
  c = DriftConfig{};
  c.drift_deg_per_sqrt_s = std::nan("");
  EXPECT_THROW(c.validate(), InputError);
}

}  // namespace
}  // namespace pom
