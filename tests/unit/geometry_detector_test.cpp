// The geometry detector (objects from depth alone) on rendered apartment views: every piece of
// furniture that holds small objects, seen from 1.6 m in front at standing height, at 640x480,
// against the renderer's instance masks. Recall counts the small objects of at least 8 cm within
// 2.5 m whose instance mask some detection's mask covers with IoU >= 0.6.

#include "pom/memory/geometry_detector.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "pom/memory/detector.hpp"
#include "pom/memory/errors.hpp"
#include "pom/sim/apartment.hpp"
#include "pom/sim/renderer.hpp"

namespace pom {
namespace {

using sim::Apartment;
using sim::ObjectKind;
using sim::SimObject;

struct View {
  Intrinsics K;
  Pose pose;
  sim::Render render;
};

//! Every receptacle that holds pickable objects, seen from 1.6 m in front of it, eyes at 1.5 m.
std::vector<View> furniture_views(const Apartment& apt) {
  std::vector<sim::Primitive> prims = apt.structure;
  std::map<int, int> held;  // receptacle id → pickable objects on it
  for (const SimObject& o : apt.objects) {
    sim::append_object_primitives(o, o.anchor, 0.0, prims);
    if (o.kind == ObjectKind::kPickable && o.receptacle > 0) ++held[o.receptacle];
  }
  const Intrinsics K = Intrinsics::from_hfov(640, 480, 70.0 * M_PI / 180.0);
  std::vector<View> views;
  for (const auto& [id, n] : held) {
    const SimObject& r = apt.object(id);
    if (r.surfaces.empty() || r.surfaces.front().inside) continue;  // a fridge shelf: closed
    const Eigen::Vector3d look = r.look_point;
    const Eigen::Vector2d f = r.front.normalized();
    const Eigen::Vector3d eye(look.x() + 1.6 * f.x(), look.y() + 1.6 * f.y(), 1.5);
    View v;
    v.K = K;
    v.pose = look_at(eye, look);
    v.render = sim::render_primitives(prims, K, v.pose);
    views.push_back(std::move(v));
  }
  return views;
}

struct Score {
  int objects = 0, found = 0, detections = 0;
  double iou_sum = 0;  //!< of the found ones
  double ms = 0;
  int frames = 0;
};

void score_view(const Apartment& apt, const View& v, const GeometryDetectorConfig& config,
                Score& s) {
  const auto t0 = std::chrono::steady_clock::now();
  FrameInput f;
  f.intrinsics = v.K;
  f.pose = v.pose;
  f.depth = v.render.depth;
  const std::vector<Detection> dets = detect_geometry(f, config);
  s.ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ++s.frames;
  s.detections += int(dets.size());
  std::vector<cv::Mat> masks;
  for (const Detection& d : dets) {
    EXPECT_EQ(d.mask.size(), d.box.size());  // box-sized masks
    EXPECT_EQ(d.category, "object");
    masks.push_back(full_size_mask(d.mask, d.box, v.render.depth.size()));
  }
  for (const SimObject& o : apt.objects) {
    if (o.kind != ObjectKind::kPickable || o.size.z() < 0.08) continue;  // at least 8 cm tall
    const cv::Mat truth = v.render.instance == o.id;
    const int pixels = cv::countNonZero(truth);
    if (pixels < 200) continue;  // hidden or a sliver
    const Eigen::Vector3d c = v.pose.to_camera(o.anchor + Eigen::Vector3d(0, 0, o.size.z() / 2));
    if (c.z() > 2.5) continue;
    // Cut by the image border: not a whole object in this view.
    const cv::Rect b = cv::boundingRect(truth);
    if (b.x == 0 || b.y == 0 || b.br().x == truth.cols || b.br().y == truth.rows) continue;
    ++s.objects;
    double best = 0;
    for (const cv::Mat& m : masks) {
      const double inter = cv::countNonZero(m & truth), uni = cv::countNonZero(m | truth);
      best = std::max(best, uni > 0 ? inter / uni : 0.0);
    }
    if (best >= 0.6) {
      ++s.found;
      s.iou_sum += best;
    }
  }
}

TEST(GeometryDetector, FindsSmallObjectsOnFurnitureInSimulatedApartments) {
  const GeometryDetectorConfig config;
  Score s;
  for (const std::uint64_t seed : {7u, 11u, 23u}) {
    const Apartment apt = sim::generate_apartment(seed);
    for (const View& v : furniture_views(apt)) score_view(apt, v, config, s);
  }
  ASSERT_GE(s.objects, 20) << "too few objects in view to measure";
  const double recall = double(s.found) / s.objects;
  const double mean_iou = s.found ? s.iou_sum / s.found : 0.0;
  std::printf(
      "geometry detector: %d views, %d objects >= 8 cm within 2.5 m, recall %.3f at mask IoU >= "
      "0.6 (mean IoU of those %.3f), %d detections, %.1f ms per 640x480 frame\n",
      s.frames, s.objects, recall, mean_iou, s.detections, s.ms / s.frames);
  EXPECT_GE(recall, 0.8);
  EXPECT_GE(mean_iou, 0.7);
}

TEST(GeometryDetector, EmptyRoomsGiveNothingButBorderSlivers) {
  // The furniture views with the apartment's structure only (floor, walls, ceiling, doorways):
  // every sample lies on a support, except slivers of walls at the image border.
  const Apartment apt = sim::generate_apartment(7);
  int views = 0, detections = 0;
  for (const View& v : furniture_views(apt)) {
    FrameInput f;
    f.intrinsics = v.K;
    f.pose = v.pose;
    f.depth = sim::render_primitives(apt.structure, v.K, v.pose).depth;
    GeometryDetectionStats st;
    for (const Detection& d : detect_geometry(f, GeometryDetectorConfig{}, &st)) {
      ++detections;
      // What is left of an empty room is a sliver of a wall cut by the image border.
      EXPECT_TRUE(d.box.x == 0 || d.box.y == 0 || d.box.br().x == v.K.width ||
                  d.box.br().y == v.K.height)
          << "a detection inside the image of an empty room at " << d.box;
    }
    EXPECT_GE(st.support_planes, 1);
    ++views;
  }
  ASSERT_GE(views, 4);
  // Measured: 5 slivers in 8 views (a wall seen at a slant, too small a plane to be removed).
  EXPECT_LE(detections, views) << "in " << views << " views of empty rooms";
}

TEST(GeometryDetector, BadDepthIsAClearError) {
  const Intrinsics K = Intrinsics::from_hfov(64, 48, 1.2);
  const GeometryDetectorConfig config;
  try {
    detect_geometry(cv::Mat::zeros(48, 64, CV_16UC1), K, config);
    FAIL() << "a 16-bit depth image was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("CV_32FC1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(detect_geometry(cv::Mat::zeros(40, 64, CV_32FC1), K, config), InputError);
  GeometryDetectorConfig bad;
  bad.max_size = 0.01;  // below min_size
  EXPECT_THROW(detect_geometry(cv::Mat::zeros(48, 64, CV_32FC1), K, bad), InputError);
}

TEST(Detector, AutoIsTheOracleOnceAFrameCarriesDetections) {
  DetectorConfig c;  // auto
  const std::unique_ptr<Detector> d = make_detector(c);
  FrameInput f;
  f.intrinsics = Intrinsics::from_hfov(64, 48, 1.2);
  f.depth = cv::Mat(48, 64, CV_32FC1, cv::Scalar(1.0f));  // a flat wall: nothing to detect
  EXPECT_TRUE(d->detect(f).empty());
  EXPECT_EQ(d->name().rfind("auto", 0), 0u) << d->name();
  Detection given;
  given.category = "mug";
  given.box = cv::Rect(1, 2, 3, 4);
  f.detections = {given};
  ASSERT_EQ(d->detect(f).size(), 1u);
  EXPECT_EQ(d->name(), "oracle");
  f.detections.clear();  // a labelled stream's frame that sees nothing stays empty
  EXPECT_TRUE(d->detect(f).empty());
  EXPECT_EQ(make_detector(c, false)->name(), "geometry");
  EXPECT_EQ(make_detector(c, true)->name(), "oracle");
  c.type = "yolo";
  EXPECT_THROW(make_detector(c), InputError);
}

}  // namespace
}  // namespace pom
