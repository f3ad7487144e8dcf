// Box segmentation from depth (the SAM-2 stand-in) and statistical outlier removal: a
// ray-cast synthetic scene with exact answers, then the real cabinet keyframes against their
// ground-truth cuboid (skipped when the folder is absent).

#include "pom/memory/box_segmentation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <vector>

#include "pom/io/dataset.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/lifting.hpp"
#include "pom/memory/outlier_filter.hpp"

namespace {

// ---- a ray-cast scene: floor z = 0, wall y = kWallY, box standing on the floor (world z up) -

const pom::Aabb kTrueBox{{-0.25, 2.0, 0.0}, {0.25, 2.4, 0.5}};
constexpr double kWallY = 2.8;

//! Ray/box slab test; returns the entry distance or +inf.
double hit_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const pom::Aabb& b) {
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < b.min[a] || o[a] > b.max[a]) return std::numeric_limits<double>::infinity();
      continue;
    }
    double ta = (b.min[a] - o[a]) / d[a], tb = (b.max[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1 && t0 > 0 ? t0 : std::numeric_limits<double>::infinity();
}

struct Scene {
  pom::Intrinsics K;
  pom::Pose pose;
  cv::Mat depth;  // CV_32FC1 planar depth
};

//! Camera at `eye` looking at `target`; depth rendered per pixel centre. The ray through pixel
//! (u, v) is R·(x_n, y_n, 1), so the ray parameter at a hit is the planar depth itself.
Scene render(int W, int H, double hfov_deg, const Eigen::Vector3d& eye,
             const Eigen::Vector3d& target) {
  Scene s;
  s.K = pom::Intrinsics::from_hfov(W, H, hfov_deg * M_PI / 180.0);
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  s.pose.R.col(0) = x;
  s.pose.R.col(1) = y;
  s.pose.R.col(2) = z;
  s.pose.t = eye;
  s.depth = cv::Mat::zeros(H, W, CV_32FC1);
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const Eigen::Vector3d d = s.pose.R * pom::back_project(s.K, u, v, 1.0);
      double t = hit_box(eye, d, kTrueBox);
      if (d.z() < 0) t = std::min(t, -eye.z() / d.z());
      if (d.y() > 0) t = std::min(t, (kWallY - eye.y()) / d.y());
      if (std::isfinite(t)) s.depth.at<float>(v, u) = float(t);
    }
  }
  return s;
}

//! Padded 2D rectangle of the true box's projected corners.
cv::Rect projected_box(const Scene& s, const pom::Aabb& b, int pad) {
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d p((c & 1) ? b.max.x() : b.min.x(), (c & 2) ? b.max.y() : b.min.y(),
                            (c & 4) ? b.max.z() : b.min.z());
    const auto px = pom::project(s.K, s.pose, p);
    EXPECT_TRUE(px.has_value());
    u0 = std::min(u0, px->u), u1 = std::max(u1, px->u);
    v0 = std::min(v0, px->v), v1 = std::max(v1, px->v);
  }
  const cv::Rect r(int(std::floor(u0)) - pad, int(std::floor(v0)) - pad,
                   int(std::ceil(u1) - std::floor(u0)) + 2 * pad,
                   int(std::ceil(v1) - std::floor(v0)) + 2 * pad);
  return r & cv::Rect(0, 0, s.K.width, s.K.height);
}

double iou(const pom::Aabb& a, const pom::Aabb& b) {
  const Eigen::Vector3d lo = a.min.cwiseMax(b.min), hi = a.max.cwiseMin(b.max);
  const Eigen::Vector3d e = (hi - lo).cwiseMax(0.0);
  const double inter = e.x() * e.y() * e.z();
  return inter / (a.volume() + b.volume() - inter + 1e-10);
}

}  // namespace

TEST(BoxSegmentation, SyntheticBoxOnFloorBeforeWall) {
  // 320x240, hfov 60°: fx = 277 px, a pixel is ~0.8 cm at 2.2 m. The camera is up and to the
  // right of the box, so it sees the front (y = 2.0), the top (z = 0.5) and the right side
  // (x = 0.25). Every bound of the axis-aligned box is then the edge of a visible face: xmin
  // (front/top left edge), ymax (top/side far edge), zmin (front/side bottom edge). Only the
  // back, left and bottom faces themselves are hidden, their coordinates are not.
  const Scene s = render(320, 240, 60.0, {0.9, 0.6, 1.6}, {0.0, 2.2, 0.25});
  const cv::Rect box = projected_box(s, kTrueBox, 10);
  ASSERT_GT(box.area(), 2000);

  pom::BoxSegmentationConfig cfg;
  // The rendered depth has no noise; a 1 cm plane band keeps the loss at the box's base (the
  // points within plane_distance of the floor go with it) inside the 2 cm tolerance.
  cfg.plane_distance = 0.01;
  const pom::BoxSegmentationResult r = pom::segment_box(s.depth, box, s.K, cfg);
  std::printf(
      "synthetic: box %dx%d at (%d,%d): %d samples, %d support planes removed "
      "(%d points), %d faces kept, %d clusters, chosen %d samples, mask %d px\n",
      box.width, box.height, box.x, box.y, r.sampled_points, r.support_planes_removed,
      r.removed_points, r.object_faces_kept, r.clusters, r.chosen_points, r.mask_pixels);
  ASSERT_FALSE(r.mask.empty());
  EXPECT_EQ(r.mask.type(), CV_8UC1);
  EXPECT_EQ(r.mask.size(), s.depth.size());
  EXPECT_GE(r.support_planes_removed, 1);                   // the floor at least
  EXPECT_EQ(cv::countNonZero(r.mask(box)), r.mask_pixels);  // nothing outside the box

  // Every mask pixel is a box pixel: its depth back-projects onto the true box surface.
  int off_box = 0;
  for (int v = 0; v < r.mask.rows; ++v) {
    for (int u = 0; u < r.mask.cols; ++u) {
      if (!r.mask.at<std::uint8_t>(v, u)) continue;
      const float z = s.depth.at<float>(v, u);
      ASSERT_GT(z, 0.0f);
      const Eigen::Vector3d p = s.pose.to_world(pom::back_project(s.K, u, v, z));
      if (!kTrueBox.contains(p, 1e-3)) ++off_box;
    }
  }
  EXPECT_EQ(off_box, 0);

  pom::LiftingConfig lc;
  lc.trim_fraction = 0.0;
  lc.border_fraction = 0.0;
  pom::LiftScratch scratch;
  const pom::LiftResult lifted =
      pom::lift_detection(s.depth, r.mask, box, s.K, s.pose, lc, scratch);
  ASSERT_TRUE(lifted.ok()) << pom::to_string(lifted.status);
  const pom::Aabb& b = lifted.box;
  std::printf(
      "synthetic: lifted min (%.3f %.3f %.3f) max (%.3f %.3f %.3f), true min (%.3f "
      "%.3f %.3f) max (%.3f %.3f %.3f), IoU %.3f\n",
      b.min.x(), b.min.y(), b.min.z(), b.max.x(), b.max.y(), b.max.z(), kTrueBox.min.x(),
      kTrueBox.min.y(), kTrueBox.min.z(), kTrueBox.max.x(), kTrueBox.max.y(), kTrueBox.max.z(),
      iou(b, kTrueBox));
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(b.min[a], kTrueBox.min[a], 0.02) << "min axis " << a;
    EXPECT_NEAR(b.max[a], kTrueBox.max[a], 0.02) << "max axis " << a;
  }

  // The whole box without segmentation lifts floor and wall as well: much worse.
  const pom::LiftResult raw =
      pom::lift_detection(s.depth, cv::Mat(), box, s.K, s.pose, lc, scratch);
  ASSERT_TRUE(raw.ok());
  EXPECT_LT(iou(raw.box, kTrueBox), 0.6);
  EXPECT_GT(iou(b, kTrueBox), 0.85);

  // Deterministic: the same input gives the same mask.
  const cv::Mat again = pom::segment_box_from_depth(s.depth, box, s.K, cfg);
  ASSERT_FALSE(again.empty());
  EXPECT_EQ(cv::countNonZero(again != r.mask), 0);

  // Clustering voxel centroids (the default) gives the same object as clustering every sample.
  {
    pom::BoxSegmentationConfig exact = cfg;
    exact.cluster_leaf_fraction = 0.0;
    const cv::Mat m = pom::segment_box_from_depth(s.depth, box, s.K, exact);
    ASSERT_FALSE(m.empty());
    EXPECT_EQ(cv::countNonZero(m != r.mask), 0);
  }

  // Stride 1 and stride 3 find the same object (within a few pixels along the edges). The
  // cluster tolerance must exceed the sample spacing on the most oblique face: the top face is
  // seen at ~33°, where a pixel is ~1.3 cm deep, so stride 3 spaces samples ~4 cm apart and
  // needs a wider tolerance than the 4 cm default (with it the top face splits off).
  for (int stride : {1, 3}) {
    pom::BoxSegmentationConfig c2 = cfg;
    c2.pixel_stride = stride;
    if (stride == 3) c2.cluster_tolerance = 0.06;
    const pom::BoxSegmentationResult r2 = pom::segment_box(s.depth, box, s.K, c2);
    const cv::Mat& m = r2.mask;
    ASSERT_FALSE(m.empty()) << "stride " << stride;
    const int diff = cv::countNonZero(m != r.mask);
    std::printf(
        "synthetic, stride %d: %d samples, %d support planes, %d faces kept, %d clusters, "
        "mask %d px, %d px differ from stride %d\n",
        stride, r2.sampled_points, r2.support_planes_removed, r2.object_faces_kept, r2.clusters,
        r2.mask_pixels, diff, cfg.pixel_stride);
    EXPECT_LT(double(diff), 0.03 * r.mask_pixels) << "stride " << stride;
  }
}

TEST(BoxSegmentation, PicksTheCentralObjectAndHandlesEmptyInput) {
  // Two objects in front of a fronto-parallel wall: the detection box is about object A, but a
  // bigger part of object B reaches into it at its right edge. Count alone would pick B;
  // count × exp(−d / half-diagonal) picks the central A (A: 1400 px, d = 2.5 px → 1340;
  // B: 1600 px, d = 30 px, half-diagonal 56.6 px → 942). max_planes = 1 so that only the wall
  // goes; the objects' own flat fronts must not be taken for walls here (B, with A in front of
  // it, would look exactly like one).
  pom::Intrinsics K = pom::Intrinsics::from_hfov(200, 150, 70.0 * M_PI / 180.0);
  cv::Mat depth(150, 200, CV_32FC1, cv::Scalar(3.0f));  // the wall, 3 m away
  depth(cv::Rect(70, 50, 35, 40)).setTo(1.5f);          // object A, centre (87.5, 70)
  depth(cv::Rect(110, 20, 60, 110)).setTo(2.0f);        // object B, in the box: x 110..129
  const cv::Rect box(50, 30, 80, 80);                   // centre (90, 70)
  pom::BoxSegmentationConfig cfg;
  cfg.max_planes = 1;
  const pom::BoxSegmentationResult r = pom::segment_box(depth, box, K, cfg);
  ASSERT_FALSE(r.mask.empty());
  std::printf("two objects: %d planes removed, %d faces kept, %d clusters, chosen %d\n",
              r.support_planes_removed, r.object_faces_kept, r.clusters, r.chosen_points);
  EXPECT_EQ(r.support_planes_removed, 1);
  EXPECT_EQ(r.clusters, 2);
  // The mask is object A exactly: 35 x 40 pixels.
  EXPECT_EQ(r.mask_pixels, 35 * 40);
  EXPECT_EQ(cv::countNonZero(r.mask(cv::Rect(70, 50, 35, 40))), 35 * 40);

  // No valid depth in the box → empty mask.
  cv::Mat holes = cv::Mat::zeros(150, 200, CV_32FC1);
  EXPECT_TRUE(pom::segment_box_from_depth(holes, box, K, cfg).empty());
  // A box outside the image → empty mask.
  EXPECT_TRUE(pom::segment_box_from_depth(depth, cv::Rect(500, 500, 10, 10), K, cfg).empty());
  // Bad inputs.
  EXPECT_THROW(pom::segment_box_from_depth(cv::Mat(150, 200, CV_16UC1), box, K, cfg),
               pom::InputError);
  EXPECT_THROW(pom::segment_box_from_depth(cv::Mat(100, 200, CV_32FC1), box, K, cfg),
               pom::InputError);
  pom::BoxSegmentationConfig bad = cfg;
  bad.pixel_stride = 0;
  try {
    pom::segment_box_from_depth(depth, box, K, bad);
    ADD_FAILURE() << "no InputError";
  } catch (const pom::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("pixel_stride"), std::string::npos) << e.what();
  }
}

TEST(OutlierFilter, RemovesFarPoints) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 0.01);
  std::vector<Eigen::Vector3d> pts;
  const Eigen::Vector3d c(-2.0, 1.0, 0.5);  // world coordinates away from the origin
  for (int i = 0; i < 300; ++i) pts.push_back(c + Eigen::Vector3d(g(rng), g(rng), g(rng)));
  const std::vector<Eigen::Vector3d> far = {
      c + Eigen::Vector3d(1, 0, 0), c + Eigen::Vector3d(0, -0.8, 0.3),
      c + Eigen::Vector3d(0.5, 0.5, 0.5), c + Eigen::Vector3d(0, 0, -2)};
  pts.insert(pts.begin() + 100, far.begin(), far.end());
  std::vector<Eigen::Vector3d> in = pts;
  pom::remove_statistical_outliers(in, 16, 2.0);
  for (const auto& f : far) {
    for (const auto& p : in) ASSERT_GT((p - f).norm(), 1e-9) << "far point kept";
  }
  EXPECT_LE(in.size(), 300u);
  EXPECT_GE(in.size(), 285u);  // the cluster itself loses at most a few of its tail points
  // Kept points are the input's own values (double precision, original order).
  EXPECT_EQ(in[0], pts[0]);
  // Small inputs: mean_k is clamped, nothing crashes.
  std::vector<Eigen::Vector3d> two = {c, c + Eigen::Vector3d(0.01, 0, 0)};
  pom::remove_statistical_outliers(two, 16, 2.0);
  EXPECT_EQ(two.size(), 2u);
  EXPECT_THROW(pom::remove_statistical_outliers(two, 0, 2.0), pom::InputError);
}

// ---- the real cabinet keyframes -------------------------------------------------------------

TEST(BoxSegmentationReal, CabinetKeyframesAgainstGroundTruthCuboid) {
  const std::string dir = std::string(POM_SHARED_DATA_DIR) + "/tum_fr3_cabinet_kf58_bbox";
  if (!std::filesystem::is_directory(dir)) GTEST_SKIP() << dir << " is absent";
  std::ifstream in(dir + "/truth_objects.txt");
  double cx, cy, cz, yaw, hx, hy, hz;
  ASSERT_TRUE(in >> cx >> cy >> cz >> yaw >> hx >> hy >> hz);
  // World AABB of the oriented cuboid: corners = Rz(yaw)·diag(hx,hy,hz)·(±1,±1,±1) + centre.
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d centre(cx, cy, cz);
  pom::Aabb truth{centre, centre};
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d s((c & 1) ? 1 : -1, (c & 2) ? 1 : -1, (c & 4) ? 1 : -1);
    const Eigen::Vector3d p = Rz * Eigen::Vector3d(hx, hy, hz).cwiseProduct(s) + centre;
    truth.min = truth.min.cwiseMin(p);
    truth.max = truth.max.cwiseMax(p);
  }

  const pom::Dataset ds = pom::Dataset::open(dir);
  const pom::BoxSegmentationConfig seg_cfg;  // defaults
  const pom::LiftingConfig lift_cfg;         // defaults: border rule, 10 % trim
  pom::LiftScratch scratch;
  int evaluated = 0, border = 0, good = 0;
  std::vector<double> ious, raw_ious;
  pom::LiftingConfig no_trim = lift_cfg;
  no_trim.trim_fraction = 0.0;
  std::vector<double> no_trim_ious;
  for (std::size_t i = 0; i < ds.size(); ++i) {
    const pom::FrameInput f = ds.load(i);
    const pom::Detection& det = f.detections.at(0);
    if (pom::touches_border(det.box, f.depth.cols, f.depth.rows, lift_cfg.border_fraction)) {
      ++border;
      continue;
    }
    const pom::BoxSegmentationResult seg =
        pom::segment_box(f.depth, det.box, f.intrinsics, seg_cfg);
    const pom::LiftResult raw =
        pom::lift_detection(f.depth, cv::Mat(), det.box, f.intrinsics, f.pose, lift_cfg, scratch);
    const pom::LiftResult nt =
        pom::lift_detection(f.depth, seg.mask, det.box, f.intrinsics, f.pose, no_trim, scratch);
    const pom::LiftResult r =
        pom::lift_detection(f.depth, seg.mask, det.box, f.intrinsics, f.pose, lift_cfg, scratch);
    ++evaluated;
    const double raw_iou = raw.ok() ? iou(raw.box, truth) : 0.0;
    raw_ious.push_back(raw_iou);
    const double nt_iou = nt.ok() ? iou(nt.box, truth) : 0.0;
    no_trim_ious.push_back(nt_iou);
    if (!r.ok()) {
      std::printf("cabinet kf %2zu: lift failed (%s)\n", i, pom::to_string(r.status));
      ious.push_back(0.0);
      continue;
    }
    const double dc = (r.box.center() - truth.center()).norm();
    const double v = iou(r.box, truth);
    ious.push_back(v);
    if (dc < 0.25 && v > 0.3) ++good;
    const Eigen::Vector3d e = r.box.extent();
    std::printf(
        "cabinet kf %2zu: IoU %.3f (no trim %.3f, whole box %.3f), centre off %.3f m, "
        "extent %.2f x %.2f x %.2f, planes %d, faces kept %d, clusters %d, mask %d px\n",
        i, v, nt_iou, raw_iou, dc, e.x(), e.y(), e.z(), seg.support_planes_removed,
        seg.object_faces_kept, seg.clusters, seg.mask_pixels);
  }
  ASSERT_GT(evaluated, 10);
  auto median_of = [](std::vector<double> x) {
    std::sort(x.begin(), x.end());
    return x[x.size() / 2];
  };
  const double median = median_of(ious), raw_median = median_of(raw_ious),
               no_trim_median = median_of(no_trim_ious);
  const double min_iou = *std::min_element(ious.begin(), ious.end());
  std::printf(
      "cabinet: truth extent %.2f x %.2f x %.2f; %d keyframes evaluated (%d skipped by "
      "the border rule), %d with centre < 25 cm and IoU > 0.3, IoU median %.3f min %.3f "
      "(no trim: median %.3f; whole box without segmentation: median %.3f)\n",
      truth.extent().x(), truth.extent().y(), truth.extent().z(), evaluated, border, good, median,
      min_iou, no_trim_median, raw_median);
  EXPECT_GE(double(good), 0.8 * evaluated);
  EXPECT_GT(median, 0.5);
  EXPECT_GT(median, raw_median);
}
