#include "pom/memory/spatial.hpp"

#include <gtest/gtest.h>

namespace pom {
namespace {

Aabb box(double x0, double y0, double z0, double x1, double y1, double z1) {
  return {Eigen::Vector3d(x0, y0, z0), Eigen::Vector3d(x1, y1, z1)};
}

TEST(Spatial, TableInTableFromAppendixC2) {
  // C.2: O2 is 1/10 of O1's volume and inside it: MaxIoS = 1, IoU = 0.1.
  const Aabb o1 = box(0, 0, 0, 2, 1, 1);              // V = 2
  const Aabb o2 = box(0.5, 0.2, 0.2, 0.7, 0.7, 0.6);  // a smaller one inside, V = 0.04
  const Aabb o2b = box(0, 0, 0, 0.2, 1, 1);           // V = 0.2 = V1 / 10, inside
  EXPECT_NEAR(max_ios(o1, o2b), 1.0, 1e-9);
  EXPECT_NEAR(iou(o1, o2b), 0.1, 1e-9);
  EXPECT_NEAR(vol_sim(o1, o2b), 0.1, 1e-9);
  EXPECT_NEAR(max_ios(o1, o2), 1.0, 1e-7);  // 1e-10 epsilon over V = 0.04
}

TEST(Spatial, DisjointAndTouchingBoxesHaveZeroOverlap) {
  const Aabb a = box(0, 0, 0, 1, 1, 1);
  EXPECT_EQ(iou(a, box(2, 2, 2, 3, 3, 3)), 0.0);
  EXPECT_EQ(iou(a, box(1, 0, 0, 2, 1, 1)), 0.0);  // shares a face
  // Per-axis clamp: overlap on two axes, a gap on the third, still 0 (not a negative product).
  EXPECT_EQ(intersection_volume(a, box(0.5, 0.5, 2, 1.5, 1.5, 3)), 0.0);
  EXPECT_EQ(intersection_volume(a, box(2, 2, 0.5, 3, 3, 1.5)), 0.0);
}

TEST(Spatial, HalfOverlapNumbers) {
  const Aabb a = box(0, 0, 0, 1, 1, 1), b = box(0.5, 0, 0, 1.5, 1, 1);
  EXPECT_NEAR(iou(a, b), 0.5 / 1.5, 1e-9);
  EXPECT_NEAR(max_ios(a, b), 0.5, 1e-9);
  EXPECT_NEAR(vol_sim(a, b), 1.0, 1e-9);
  EXPECT_NEAR(iou(a, a), 1.0, 1e-9);
}

TEST(Spatial, DegenerateBoxesUseTheEpsilons) {
  const Aabb flat = box(0, 0, 0, 1, 1, 0);  // zero volume
  EXPECT_EQ(iou(flat, flat), 0.0);
  EXPECT_EQ(max_ios(flat, flat), 0.0);
  EXPECT_EQ(vol_sim(flat, flat), 0.0);
}

}  // namespace
}  // namespace pom
