#include "pom/memory/dynamic_split.hpp"

#include <gtest/gtest.h>

#include "box_scene.hpp"
#include "pom/memory/errors.hpp"

namespace pom {
namespace {

const Intrinsics K = Intrinsics::from_hfov(320, 240, 70 * M_PI / 180);
const Aabb kMug{Eigen::Vector3d(1.0, -0.05, 0.75), Eigen::Vector3d(1.1, 0.05, 0.87)};
const Pose kView = look_at(Eigen::Vector3d(-0.5, 0, 1.5), Eigen::Vector3d(1.05, 0, 0.8));

std::vector<test::SceneBox> scene(bool with_mug, const Aabb& mug_box = kMug) {
  auto s = test::room(-2, -2, 3, 2);
  test::SceneBox table;
  table.box = {Eigen::Vector3d(0.6, -0.5, 0.0), Eigen::Vector3d(1.6, 0.5, 0.75)};
  s.push_back(table);
  if (with_mug) {
    test::SceneBox mug;
    mug.instance = 1;
    mug.box = mug_box;
    s.push_back(mug);
  }
  return s;
}

TEST(DynamicSplit, ObjectInPlaceIsStatic) {
  const auto r = test::render(scene(true), K, kView);
  EXPECT_EQ(depth_test(kMug, r.depth, K, kView, {}), SplitVerdict::kStatic);
  const DepthEvidence ev = depth_evidence(kMug, r.depth, K, kView, {});
  EXPECT_GT(ev.on_surface, 0);
  EXPECT_EQ(ev.see_through, 0);
}

TEST(DynamicSplit, ObjectTakenAwayIsDynamic) {
  const auto r = test::render(scene(false), K, kView);
  EXPECT_EQ(depth_test(kMug, r.depth, K, kView, {}), SplitVerdict::kDynamic);
  SplitConfig code;  // the authors' single centre sample
  code.depth_samples = 1;
  code.depth_tolerance = 0;
  EXPECT_EQ(depth_test(kMug, r.depth, K, kView, code), SplitVerdict::kDynamic);
}

TEST(DynamicSplit, AThinObjectTakenAwayIsLeftToTheVisualTest) {
  // A plate 1.5 cm high: without it, the rays through its place reach the table top within the
  // depth tolerance, as they would reach a plate: depth alone cannot tell.
  const Aabb plate{Eigen::Vector3d(0.95, -0.1, 0.75), Eigen::Vector3d(1.15, 0.1, 0.765)};
  const auto with = test::render(scene(true, plate), K, kView);
  const auto without = test::render(scene(false, plate), K, kView);
  EXPECT_EQ(depth_test(plate, with.depth, K, kView, {}), SplitVerdict::kStatic);
  EXPECT_EQ(depth_test(plate, without.depth, K, kView, {}), SplitVerdict::kUndecided);
  const DepthEvidence ev = depth_evidence(plate, without.depth, K, kView, {});
  EXPECT_EQ(ev.on_surface, 0);
  EXPECT_GT(ev.on_support, 0);
}

TEST(DynamicSplit, OccludedObjectStaysStatic) {
  auto s = scene(true);
  test::SceneBox box_in_front;
  box_in_front.box = {Eigen::Vector3d(0.3, -0.3, 0.0), Eigen::Vector3d(0.5, 0.3, 1.4)};
  s.push_back(box_in_front);
  const auto r = test::render(s, K, kView);
  // Even with the mug gone behind the occluder, nothing says it left.
  auto s2 = s;
  s2.erase(s2.begin() + 6);  // the mug (room 5 + table, then the mug)
  const auto r2 = test::render(s2, K, kView);
  EXPECT_EQ(depth_test(kMug, r.depth, K, kView, {}), SplitVerdict::kStatic);
  EXPECT_EQ(depth_test(kMug, r2.depth, K, kView, {}), SplitVerdict::kStatic);
  EXPECT_GT(depth_evidence(kMug, r2.depth, K, kView, {}).occluded, 0);
}

TEST(DynamicSplit, ObjectBehindTheCameraIsNotMarkedDynamic) {
  // Turn around: the mug is 1.5 m behind the camera. The authors' |z| projection puts its
  // mirror image inside the frame, where the sensor sees the far wall: "dynamic" in the
  // authors' implementation.
  const Pose away = look_at(Eigen::Vector3d(-0.5, 0, 1.5), Eigen::Vector3d(-2.05, 0, 2.2));
  const auto r = test::render(scene(true), K, away);
  const Eigen::Vector3d pc = away.to_camera(kMug.center());
  ASSERT_LT(pc.z(), 0);
  const double u = K.cx + K.fx * pc.x() / std::abs(pc.z()),
               v = K.cy + K.fy * pc.y() / std::abs(pc.z());
  ASSERT_TRUE(in_image(K, u, v));  // the mirror lands in the image
  EXPECT_EQ(depth_test(kMug, r.depth, K, away, {}), SplitVerdict::kNotTestable);
}

TEST(DynamicSplit, OutOfViewAndHolesAreNotTestable) {
  const auto r = test::render(scene(false), K, kView);
  const Pose aside = look_at(Eigen::Vector3d(-0.5, 0, 1.5), Eigen::Vector3d(-0.5, 2, 1.5));
  EXPECT_EQ(depth_test(kMug, r.depth, K, aside, {}), SplitVerdict::kNotTestable);
  const cv::Mat no_depth = cv::Mat::zeros(r.depth.size(), CV_32FC1);
  EXPECT_EQ(depth_test(kMug, no_depth, K, kView, {}), SplitVerdict::kNotTestable);
}

TEST(DynamicSplit, SeeThroughCentreDoesNotFlipAnObjectWithLegs) {
  // A stool: a thick seat on four legs. Its box centre is empty space, so the authors'
  // implementation's single-sample test sees the wall through it and calls it dynamic; the
  // 9-sample test sees the seat.
  auto s = test::room(-2, -2, 3, 2);
  const Aabb stool{Eigen::Vector3d(1.0, -0.25, 0.0), Eigen::Vector3d(1.5, 0.25, 0.8)};
  test::SceneBox seat;
  seat.box = {Eigen::Vector3d(1.0, -0.25, 0.55), Eigen::Vector3d(1.5, 0.25, 0.8)};
  s.push_back(seat);
  for (double x : {1.0, 1.45})
    for (double y : {-0.25, 0.2}) {
      test::SceneBox leg;
      leg.box = {Eigen::Vector3d(x, y, 0.0), Eigen::Vector3d(x + 0.05, y + 0.05, 0.55)};
      s.push_back(leg);
    }
  const Pose low = look_at(Eigen::Vector3d(-0.5, 0.1, 0.55), Eigen::Vector3d(1.25, 0.0, 0.45));
  const auto r = test::render(s, K, low);
  SplitConfig code;
  code.depth_samples = 1;
  EXPECT_EQ(depth_test(stool, r.depth, K, low, code), SplitVerdict::kDynamic);
  EXPECT_EQ(depth_test(stool, r.depth, K, low, {}), SplitVerdict::kStatic);
}

TEST(DynamicSplit, VisibleCropNeedsTheWholeBoxInViewAndUnoccluded) {
  const auto r = test::render(scene(true), K, kView);
  const auto crop = visible_crop(kMug, r.depth, K, kView, {});
  ASSERT_TRUE(crop.has_value());
  const cv::Mat inst = r.instance(*crop) == 1;
  EXPECT_GT(cv::countNonZero(inst), crop->area() / 2);
  const Pose close = look_at(Eigen::Vector3d(0.9, 0, 0.95), Eigen::Vector3d(1.3, 0, 0.8));
  const auto r2 = test::render(scene(true), K, close);
  EXPECT_FALSE(visible_crop(kMug, r2.depth, K, close, {}).has_value());  // corners out of view
}

TEST(DynamicSplit, ConfigIsChecked) {
  SplitConfig c;
  c.method = "magic";
  EXPECT_THROW(c.validate(), InputError);
  c = {};
  c.depth_samples = 4;
  EXPECT_THROW(c.validate(), InputError);
}

}  // namespace
}  // namespace pom
