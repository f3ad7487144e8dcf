#include "pom/memory/camera.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

TEST(Camera, FromHfovFollowsTheAuthorsConvention) {
  const Intrinsics K = Intrinsics::from_hfov(512, 512, M_PI / 2);
  EXPECT_NEAR(K.fx, 256.0, 1e-9);
  EXPECT_NEAR(K.fy, 256.0, 1e-9);
  EXPECT_EQ(K.cx, 256.0);
  EXPECT_EQ(K.cy, 256.0);
  EXPECT_THROW(Intrinsics::from_hfov(512, 512, 0.0), InputError);
  EXPECT_THROW(Intrinsics::from_hfov(0, 512, 1.0), InputError);
}

TEST(Camera, ProjectionRoundTripsWithBackProjection) {
  const Intrinsics K{525, 520, 319.5, 239.5, 640, 480};
  const Pose pose = Pose::from_tum(1, 2, 3, 0.1, -0.2, 0.3, 0.9);
  const Eigen::Vector3d pc = back_project(K, 100.25, 300.5, 2.5);
  const Eigen::Vector3d pw = pose.to_world(pc);
  const auto px = project(K, pose, pw);
  ASSERT_TRUE(px.has_value());
  EXPECT_NEAR(px->u, 100.25, 1e-9);
  EXPECT_NEAR(px->v, 300.5, 1e-9);
  EXPECT_NEAR(px->depth, 2.5, 1e-9);
  EXPECT_NEAR((pose.to_camera(pw) - pc).norm(), 0.0, 1e-12);
}

TEST(Camera, PointsBehindTheCameraHaveNoPixel) {
  // The authors project with |z|: a point behind the camera lands where its mirror would.
  const Intrinsics K{500, 500, 320, 240, 640, 480};
  const Pose identity;
  EXPECT_FALSE(project(K, identity, Eigen::Vector3d(0.1, 0.1, -2.0)).has_value());
  EXPECT_FALSE(project(K, identity, Eigen::Vector3d(0.1, 0.1, 0.0)).has_value());
  EXPECT_TRUE(project(K, identity, Eigen::Vector3d(0.1, 0.1, 2.0)).has_value());
}

TEST(Camera, TumPoseIsCameraToWorldWithScalarLast) {
  // 90 degrees about z: camera x maps to world y.
  const double s = std::sqrt(0.5);
  const Pose p = Pose::from_tum(1, 0, 0, 0, 0, s, s);
  EXPECT_NEAR((p.to_world(Eigen::Vector3d::UnitX()) - Eigen::Vector3d(1, 1, 0)).norm(), 0, 1e-12);
}

TEST(Camera, BadPosesAndIntrinsicsAreRejectedWithTheField) {
  EXPECT_THROW(Pose::from_tum(NAN, 0, 0, 0, 0, 0, 1), InputError);
  EXPECT_THROW(Pose::from_tum(0, 0, 0, 0, 0, 0, 0), InputError);
  EXPECT_THROW(Pose::from_tum(0, 0, INFINITY, 0, 0, 0, 1), InputError);
  Pose scaled;
  scaled.R *= 2.0;
  try {
    scaled.validate();
    FAIL() << "a scaled rotation was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("rotation"), std::string::npos);
  }
  Intrinsics K{NAN, 500, 320, 240, 640, 480};
  try {
    K.validate();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fx"), std::string::npos);
  }
}

TEST(Camera, InImageUsesPixelCentres) {
  const Intrinsics K{500, 500, 320, 240, 640, 480};
  EXPECT_TRUE(in_image(K, 0, 0));
  EXPECT_TRUE(in_image(K, 639.4, 479.4));
  EXPECT_FALSE(in_image(K, 639.6, 10));
  EXPECT_FALSE(in_image(K, -0.6, 10));
}

}  // namespace
}  // namespace pom
