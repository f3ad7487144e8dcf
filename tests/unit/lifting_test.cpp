#include "pom/memory/lifting.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "box_scene.hpp"
#include "pom/memory/errors.hpp"

namespace pom {
namespace {

struct Scene {
  Intrinsics K = Intrinsics::from_hfov(640, 480, 70 * M_PI / 180);
  Aabb truth{Eigen::Vector3d(0.8, -0.2, 0.7), Eigen::Vector3d(1.1, 0.15, 0.95)};
  Pose pose = look_at(Eigen::Vector3d(0, -1.0, 1.6), Eigen::Vector3d(0.95, 0, 0.8));
  test::Render r;
  cv::Mat mask;
  cv::Rect box;
  Scene() {
    auto scene = test::room(-1, -2, 3, 2);
    test::SceneBox table;
    table.box = {Eigen::Vector3d(0.5, -0.6, 0.0), Eigen::Vector3d(1.5, 0.6, 0.7)};
    scene.push_back(table);
    test::SceneBox obj;
    obj.instance = 7;
    obj.box = truth;
    scene.push_back(obj);
    r = test::render(scene, K, pose);
    mask = r.instance == 7;
    box = cv::boundingRect(mask);
  }
};

TEST(Lifting, RecoversARenderedBoxWithinOneCentimetre) {
  Scene s;
  ASSERT_GT(cv::countNonZero(s.mask), 1000);
  LiftingConfig c;
  c.trim_fraction = 0.0;  // the trim deliberately eats 10 % at each end; checked below
  std::vector<Eigen::Vector3d> scratch;
  const LiftResult r = lift_detection(s.r.depth, s.mask, s.box, s.K, s.pose, c, scratch);
  ASSERT_TRUE(r.ok()) << to_string(r.status);
  // Seen from above a corner, the top and two sides span the whole box.
  EXPECT_LT((r.box.min - s.truth.min).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_LT((r.box.max - s.truth.max).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_EQ(r.valid_points, cv::countNonZero(s.mask));
}

TEST(Lifting, DefaultTrimKeepsTheBoxInsideTheTruth) {
  Scene s;
  std::vector<Eigen::Vector3d> scratch;
  const LiftResult r = lift_detection(s.r.depth, s.mask, s.box, s.K, s.pose, {}, scratch);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.kept_points, r.valid_points - 2 * (r.valid_points / 10));
  EXPECT_TRUE(s.truth.grown(0.005).contains(r.box.min));
  EXPECT_TRUE(s.truth.grown(0.005).contains(r.box.max));
  EXPECT_GT(r.box.volume(), 0.3 * s.truth.volume());
}

TEST(Lifting, RayTrimDropsTheNearestAndFarthestTenPercent) {
  // 20 points on the ray x: s = 1..20. k = 2: ranks 2..17 survive, i.e. s in [3, 18].
  std::vector<Eigen::Vector3d> pts;
  for (int i = 20; i >= 1; --i) pts.emplace_back(i, 0.0, 0.0);
  const std::size_t kept = ray_trim(pts, Eigen::Vector3d::Zero(), 0.1);
  ASSERT_EQ(kept, 16u);
  double lo = 1e9, hi = -1e9;
  for (std::size_t i = 0; i < kept; ++i) {
    lo = std::min(lo, pts[i].x());
    hi = std::max(hi, pts[i].x());
  }
  EXPECT_EQ(lo, 3.0);
  EXPECT_EQ(hi, 18.0);
}

TEST(Lifting, TrimProjectsOnTheMeanRayNotTheEuclideanDistance) {
  // Points far off to the side but at the same projection along the mean ray tie; an outlier
  // behind the object is the one dropped.
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 9; ++i) pts.emplace_back(2.0, (i - 4) * 0.5, 0.0);
  pts.emplace_back(5.0, 0.0, 0.0);              // background pixel leaking through the mask
  ray_trim(pts, Eigen::Vector3d::Zero(), 0.1);  // n = 10, k = 1
  for (int i = 0; i < 8; ++i) EXPECT_LT(pts[i].x(), 4.0);
}

TEST(Lifting, BorderRule) {
  // 640x480: 0.06 W = 38.4, 0.06 H = 28.8; x2 >= 601.6, y2 >= 451.2 drops.
  EXPECT_TRUE(touches_border(cv::Rect(38, 100, 50, 50), 640, 480, 0.06));
  EXPECT_FALSE(touches_border(cv::Rect(39, 100, 50, 50), 640, 480, 0.06));
  EXPECT_TRUE(touches_border(cv::Rect(100, 28, 50, 50), 640, 480, 0.06));
  EXPECT_FALSE(touches_border(cv::Rect(100, 29, 50, 50), 640, 480, 0.06));
  EXPECT_TRUE(touches_border(cv::Rect(500, 100, 102, 50), 640, 480, 0.06));  // x2 = 601
  EXPECT_FALSE(touches_border(cv::Rect(500, 100, 101, 50), 640, 480, 0.06));
  EXPECT_FALSE(touches_border(cv::Rect(0, 0, 640, 480), 640, 480, 0.0));
  Scene s;
  std::vector<Eigen::Vector3d> scratch;
  const LiftResult r =
      lift_detection(s.r.depth, s.mask, cv::Rect(0, 0, 200, 200), s.K, s.pose, {}, scratch);
  EXPECT_EQ(r.status, LiftStatus::kBorder);
}

TEST(Lifting, MinimumPointsAndHoles) {
  Scene s;
  std::vector<Eigen::Vector3d> scratch;
  cv::Mat tiny = cv::Mat::zeros(s.mask.size(), CV_8UC1);
  const cv::Point c(s.box.x + s.box.width / 2, s.box.y + s.box.height / 2);
  tiny(cv::Rect(c.x, c.y, 3, 3)) = 255;  // 9 pixels < 10
  EXPECT_EQ(lift_detection(s.r.depth, tiny, s.box, s.K, s.pose, {}, scratch).status,
            LiftStatus::kTooFewPoints);
  tiny(cv::Rect(c.x, c.y, 5, 2)) = 255;  // 9 + 2 new = 11 >= 10
  EXPECT_EQ(lift_detection(s.r.depth, tiny, s.box, s.K, s.pose, {}, scratch).status,
            LiftStatus::kOk);
  // Zero and NaN depth are holes, never points at the camera centre.
  cv::Mat holes = s.r.depth.clone();
  holes.setTo(0.0f, s.mask);
  EXPECT_EQ(lift_detection(holes, s.mask, s.box, s.K, s.pose, {}, scratch).status,
            LiftStatus::kTooFewPoints);
  holes.setTo(std::numeric_limits<float>::quiet_NaN(), s.mask);
  EXPECT_EQ(lift_detection(holes, s.mask, s.box, s.K, s.pose, {}, scratch).status,
            LiftStatus::kTooFewPoints);
  const cv::Mat empty = cv::Mat::zeros(s.mask.size(), CV_8UC1);
  EXPECT_EQ(lift_detection(s.r.depth, empty, s.box, s.K, s.pose, {}, scratch).status,
            LiftStatus::kEmptyMask);
}

TEST(Lifting, MaskOfTheWrongSizeIsAnError) {
  Scene s;
  std::vector<Eigen::Vector3d> scratch;
  const cv::Mat small = cv::Mat::ones(240, 320, CV_8UC1);
  try {
    lift_detection(s.r.depth, small, s.box, s.K, s.pose, {}, scratch);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("320x240"), std::string::npos) << e.what();
  }
}

TEST(Lifting, OutlierRemovalDropsStrayPoints) {
  Scene s;
  cv::Mat depth = s.r.depth.clone();
  // A few mask pixels read far behind the object (mixed pixels at the silhouette).
  int n = 0;
  for (int v = s.box.y; v < s.box.y + s.box.height && n < 12; v += 7)
    for (int u = s.box.x; u < s.box.x + s.box.width && n < 12; u += 9)
      if (s.mask.at<std::uint8_t>(v, u)) {
        depth.at<float>(v, u) += 0.6f + 0.05f * n;
        ++n;
      }
  LiftingConfig c;
  c.trim_fraction = 0.0;
  std::vector<Eigen::Vector3d> scratch;
  const LiftResult raw = lift_detection(depth, s.mask, s.box, s.K, s.pose, c, scratch);
  c.outlier_removal = true;
  const LiftResult clean = lift_detection(depth, s.mask, s.box, s.K, s.pose, c, scratch);
  ASSERT_TRUE(raw.ok() && clean.ok());
  EXPECT_GT(raw.box.volume(), 1.5 * s.truth.volume());
  EXPECT_LT((clean.box.max - s.truth.max).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_LT((clean.box.min - s.truth.min).cwiseAbs().maxCoeff(), 0.02);
}

}  // namespace
}  // namespace pom
