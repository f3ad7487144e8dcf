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
  //! `shift_left`: the principal point moves that many pixels left, and the view with it.
  explicit Scene(double shift_left = 0) {
    K.cx -= shift_left;
    r = test::render(boxes(), K, pose);
    mask = r.instance == 7;
    box = cv::boundingRect(mask);
  }
  //! The room, a table and the object (instance 7).
  std::vector<test::SceneBox> boxes() const {
    auto scene = test::room(-1, -2, 3, 2);
    test::SceneBox table;
    table.box = {Eigen::Vector3d(0.5, -0.6, 0.0), Eigen::Vector3d(1.5, 0.6, 0.7)};
    scene.push_back(table);
    test::SceneBox obj;
    obj.instance = 7;
    obj.box = truth;
    scene.push_back(obj);
    return scene;
  }
};

TEST(Lifting, RecoversARenderedBoxWithinOneCentimetre) {
  Scene s;
  ASSERT_GT(cv::countNonZero(s.mask), 1000);
  LiftingConfig c;
  c.trim_fraction = 0.0;  // the trim deliberately eats 10 % at each end; checked below
  LiftScratch scratch;
  const LiftResult r = lift_detection(s.r.depth, s.mask, s.box, s.K, s.pose, c, scratch);
  ASSERT_TRUE(r.ok()) << to_string(r.status);
  // Seen from above a corner, the top and two sides span the whole box.
  EXPECT_LT((r.box.min - s.truth.min).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_LT((r.box.max - s.truth.max).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_EQ(r.valid_points, cv::countNonZero(s.mask));
}

TEST(Lifting, DefaultTrimKeepsTheBoxInsideTheTruth) {
  Scene s;
  LiftScratch scratch;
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
  EXPECT_EQ(cut_sides(cv::Rect(0, 100, 50, 380), 640, 480, 3), 1u | 8u);
  EXPECT_EQ(cut_sides(cv::Rect(4, 4, 632, 472), 640, 480, 3), 0u);
  Scene s;
  LiftScratch scratch;
  LiftingConfig paper;
  paper.border_policy = "drop";
  const LiftResult r =
      lift_detection(s.r.depth, s.mask, cv::Rect(0, 0, 200, 200), s.K, s.pose, paper, scratch);
  EXPECT_EQ(r.status, LiftStatus::kBorder);
}

TEST(Lifting, ADetectionCutByTheBorderBoundsOnlyWhatItSees) {
  Scene s(360);  // most of the object is beyond the left border
  ASSERT_EQ(s.box.x, 0) << "the object must reach the left border";
  ASSERT_GT(cv::countNonZero(s.mask), 500);
  LiftScratch scratch;
  LiftingConfig c;
  c.trim_fraction = 0.0;
  const LiftResult r = lift_detection(s.r.depth, s.mask, s.box, s.K, s.pose, c, scratch);
  ASSERT_TRUE(r.ok()) << to_string(r.status);
  EXPECT_TRUE(r.border_cut);
  EXPECT_NE(r.unseen_faces, kNoFaces);
  // Every face where the box falls short of the truth is unseen; the top is seen whole.
  for (int a = 0; a < 3; ++a) {
    if (s.truth.max[a] - r.box.max[a] > 0.03) {
      EXPECT_TRUE(r.unseen_faces & face_bit(a, true))
          << a << " " << faces_to_string(r.unseen_faces);
    }
    if (r.box.min[a] - s.truth.min[a] > 0.03) {
      EXPECT_TRUE(r.unseen_faces & face_bit(a, false))
          << a << " " << faces_to_string(r.unseen_faces);
    }
  }
  EXPECT_FALSE(r.unseen_faces & face_bit(2, true)) << faces_to_string(r.unseen_faces);
  EXPECT_NEAR(r.box.max.z(), s.truth.max.z(), 0.01);
  EXPECT_LT(r.box.volume(), 0.8 * s.truth.volume())
      << r.box.min.transpose() << " / " << r.box.max.transpose() << " "
      << faces_to_string(r.unseen_faces);  // really cut
  EXPECT_TRUE(s.truth.grown(0.01).contains(r.box.min));
  EXPECT_TRUE(s.truth.grown(0.01).contains(r.box.max));
  // The paper's rule drops it; a sliver is dropped too.
  c.border_policy = "drop";
  EXPECT_EQ(lift_detection(s.r.depth, s.mask, s.box, s.K, s.pose, c, scratch).status,
            LiftStatus::kBorder);
  c.border_policy = "partial";
  c.partial_min_pixels = cv::countNonZero(s.mask) + 1;
  EXPECT_EQ(lift_detection(s.r.depth, s.mask, s.box, s.K, s.pose, c, scratch).status,
            LiftStatus::kBorderSliver);
}

TEST(Lifting, AWholeViewHasNoUnseenFaces) {
  Scene s;
  LiftScratch scratch;
  const LiftResult r = lift_detection(s.r.depth, s.mask, s.box, s.K, s.pose, {}, scratch);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r.border_cut);
  EXPECT_EQ(r.unseen_faces, kNoFaces) << faces_to_string(r.unseen_faces);
}

TEST(Lifting, AnOccludedObjectHasItsHiddenFacesUnseen) {
  // A taller box between the camera and the object hides the object's lower part.
  Scene s;
  auto scene = s.boxes();
  test::SceneBox occluder;
  occluder.instance = 8;
  occluder.box = {Eigen::Vector3d(0.72, -0.7, 0.7), Eigen::Vector3d(0.78, 0.25, 1.05)};
  scene.push_back(occluder);
  const test::Render r = test::render(scene, s.K, s.pose);
  const cv::Mat mask = r.instance == 7;
  ASSERT_GT(cv::countNonZero(mask), 500);
  LiftScratch scratch;
  LiftingConfig c;
  c.trim_fraction = 0.0;
  const LiftResult lr =
      lift_detection(r.depth, mask, cv::boundingRect(mask), s.K, s.pose, c, scratch);
  ASSERT_TRUE(lr.ok()) << to_string(lr.status);
  EXPECT_FALSE(lr.border_cut);
  EXPECT_TRUE(lr.unseen_faces & face_bit(2, false)) << faces_to_string(lr.unseen_faces);
  EXPECT_FALSE(lr.unseen_faces & face_bit(2, true)) << faces_to_string(lr.unseen_faces);
  EXPECT_NEAR(lr.box.max.z(), s.truth.max.z(), 0.01);
  EXPECT_GT(lr.box.min.z(), s.truth.min.z() + 0.05);  // the hidden part is not in the box
  c.occlusion_margin = 0;
  EXPECT_EQ(
      lift_detection(r.depth, mask, cv::boundingRect(mask), s.K, s.pose, c, scratch).unseen_faces,
      kNoFaces);
}

TEST(Lifting, DepthGapCutKeepsThePartWithMostPoints) {
  // 60 points 2 m along x, 30 on a "wall" 0.5 m behind, 2 mixed pixels in between.
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 60; ++i) pts.emplace_back(2.0 + 0.001 * (i % 10), 0.01 * (i % 7), 0.0);
  for (int i = 0; i < 30; ++i) pts.emplace_back(2.5, 0.01 * i, 0.0);
  pts.emplace_back(2.2, 0.0, 0.0);
  pts.emplace_back(2.3, 0.0, 0.0);
  const std::size_t kept = depth_gap_cut(pts, Eigen::Vector3d::Zero(), 0.15);
  ASSERT_EQ(kept, 60u);
  for (std::size_t i = 0; i < kept; ++i) EXPECT_LT(pts[i].x(), 2.05);
  // Without a gap of 0.15 m nothing is cut; gap 0 disables.
  std::vector<Eigen::Vector3d> ramp;
  for (int i = 0; i < 100; ++i) ramp.emplace_back(1.0 + 0.01 * i, 0.0, 0.0);
  EXPECT_EQ(depth_gap_cut(ramp, Eigen::Vector3d::Zero(), 0.15), 100u);
  EXPECT_EQ(depth_gap_cut(pts, Eigen::Vector3d::Zero(), 0.0), pts.size());
}

TEST(Lifting, AMaskSpillingOntoTheWallDoesNotGrowTheBox) {
  // The object stands 0.4 m in front of a wall; its mask is dilated by 6 px onto the wall.
  Scene s;
  auto scene = test::room(-1, -2, 1.5, 2);  // wall at x = 1.5
  test::SceneBox obj;
  obj.instance = 7;
  obj.box = s.truth;
  scene.push_back(obj);
  const test::Render r = test::render(scene, s.K, s.pose);
  cv::Mat mask = r.instance == 7;
  const int truth_pixels = cv::countNonZero(mask);
  cv::dilate(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(13, 13)));
  ASSERT_GT(cv::countNonZero(mask), truth_pixels + 200);
  LiftScratch scratch;
  LiftingConfig c;
  c.depth_gap = 0;
  const LiftResult grown =
      lift_detection(r.depth, mask, cv::boundingRect(mask), s.K, s.pose, c, scratch);
  c.depth_gap = 0.15;
  const LiftResult cut =
      lift_detection(r.depth, mask, cv::boundingRect(mask), s.K, s.pose, c, scratch);
  ASSERT_TRUE(grown.ok() && cut.ok());
  EXPECT_GT(grown.box.max.x(), s.truth.max.x() + 0.2);  // stretched to the wall
  EXPECT_GT(cut.gap_dropped, 0);
  EXPECT_TRUE(s.truth.grown(0.02).contains(cut.box.min));
  EXPECT_TRUE(s.truth.grown(0.02).contains(cut.box.max));
}

TEST(Lifting, MinimumPointsAndHoles) {
  Scene s;
  LiftScratch scratch;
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
  LiftScratch scratch;
  const cv::Mat small = cv::Mat::ones(240, 320, CV_8UC1);
  try {
    lift_detection(s.r.depth, small, s.box, s.K, s.pose, {}, scratch);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("320x240"), std::string::npos) << e.what();
  }
}

TEST(Lifting, ABoxSizedMaskLiftsExactlyAsTheImageSizedOne) {
  // The dataset reader and the IDL conversions keep masks box-sized (Detection::mask).
  Scene s;
  const cv::Mat boxed = s.mask(s.box).clone();
  for (int stride : {1, 2}) {
    LiftingConfig c;
    c.pixel_stride = stride;
    c.occlusion_margin = 0.02;  // the occlusion test reads the mask's neighbours
    LiftScratch scratch;
    const LiftResult a = lift_detection(s.r.depth, s.mask, s.box, s.K, s.pose, c, scratch);
    const LiftResult b = lift_detection(s.r.depth, boxed, s.box, s.K, s.pose, c, scratch);
    ASSERT_TRUE(a.ok()) << to_string(a.status);
    EXPECT_EQ(b.status, a.status);
    EXPECT_EQ(b.mask_pixels, a.mask_pixels);
    EXPECT_EQ(b.valid_points, a.valid_points);
    EXPECT_EQ(b.kept_points, a.kept_points);
    EXPECT_EQ(b.unseen_faces, a.unseen_faces);
    EXPECT_EQ(b.box.min, a.box.min);
    EXPECT_EQ(b.box.max, a.box.max);
  }
  // A box-sized mask whose box leaves the image is refused.
  LiftScratch scratch;
  const cv::Rect out(s.r.depth.cols - 4, 0, 8, 8);
  try {
    lift_detection(s.r.depth, cv::Mat::ones(8, 8, CV_8UC1), out, s.K, s.pose, {}, scratch);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("leaves the 640x480 image"), std::string::npos)
        << e.what();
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
  c.depth_gap = 0.0;  // the gap cut would take these too; this checks the PCL filter alone
  LiftScratch scratch;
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
