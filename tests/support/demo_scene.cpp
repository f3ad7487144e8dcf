#include "demo_scene.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

namespace pom::test {
namespace {

Aabb on_top(const Aabb& support, double cx, double cy, double sx, double sy, double h) {
  const double z = support.max.z();
  return {Eigen::Vector3d(cx - sx / 2, cy - sy / 2, z),
          Eigen::Vector3d(cx + sx / 2, cy + sy / 2, z + h)};
}

}  // namespace

std::vector<Detection> oracle_detections(const Render& r,
                                         const std::map<int, std::string>& categories,
                                         int min_pixels) {
  std::vector<Detection> out;
  for (const auto& [instance, category] : categories) {
    cv::Mat mask = r.instance == instance;
    const int n = cv::countNonZero(mask);
    if (n < min_pixels) continue;
    Detection d;
    d.category = category;
    d.score = 1.0;
    d.box = cv::boundingRect(mask);
    d.mask = mask;
    out.push_back(std::move(d));
  }
  return out;
}

DemoSequence make_demo_sequence(int width, int height, int min_mask_pixels) {
  DemoSequence seq;
  seq.intrinsics = Intrinsics::from_hfov(width, height, 70.0 * M_PI / 180.0);
  const Aabb table_a{Eigen::Vector3d(1.0, 1.0, 0.0), Eigen::Vector3d(2.2, 1.8, 0.75)};
  const Aabb table_b{Eigen::Vector3d(3.8, 2.6, 0.0), Eigen::Vector3d(5.0, 3.4, 0.75)};
  struct Spec {
    std::string category;
    Aabb before, after;
    cv::Vec3b colour;
    Texture texture;
  };
  const Aabb mug_a = on_top(table_a, 1.35, 1.4, 0.09, 0.09, 0.11);
  const Aabb mug_b = on_top(table_b, 4.2, 3.0, 0.09, 0.09, 0.11);
  std::vector<Spec> specs = {
      {"table", table_a, table_a, {60, 90, 140}, Texture::kPlain},
      {"table", table_b, table_b, {70, 100, 150}, Texture::kPlain},
      {"mug", mug_a, mug_b, {30, 30, 200}, Texture::kPlain},
      {"book", on_top(table_a, 1.8, 1.35, 0.22, 0.16, 0.05), {}, {170, 60, 30}, Texture::kStripes},
      {"bowl", on_top(table_a, 1.6, 1.65, 0.16, 0.16, 0.07), {}, {40, 160, 40}, Texture::kPlain},
      {"vase", on_top(table_b, 4.6, 2.85, 0.1, 0.1, 0.25), {}, {40, 200, 220}, Texture::kChecker},
      {"book", on_top(table_b, 4.55, 3.2, 0.2, 0.15, 0.04), {}, {160, 40, 160}, Texture::kStripes},
  };
  std::map<int, std::string> categories;
  for (int i = 0; i < int(specs.size()); ++i) {
    if (specs[i].after.volume() == 0) specs[i].after = specs[i].before;
    DemoObject o;
    o.instance = i + 1;
    o.category = specs[i].category;
    o.box_before = specs[i].before;
    o.box_after = specs[i].after;
    seq.objects.push_back(o);
    categories[o.instance] = o.category;
  }
  seq.moved_instance = 3;

  // Camera path (eye, target) keyframes, interpolated: look at table A, then B, turn to the
  // wall (the mug is carried meanwhile), then A again (the mug is gone), then B (it is there).
  struct Key {
    Eigen::Vector3d eye, target;
    int frames;
  };
  const std::vector<Key> keys = {
      {{-0.8, -0.6, 1.7}, {1.6, 1.4, 0.5}, 12}, {{-0.7, 3.0, 1.7}, {1.6, 1.4, 0.5}, 10},
      {{2.6, 1.8, 1.5}, {4.4, 3.0, 0.8}, 12},   {{3.2, 1.6, 1.5}, {4.4, 3.0, 0.8}, 6},
      {{3.0, 1.6, 1.5}, {3.0, -1.0, 1.0}, 8},   {{1.2, 0.6, 1.5}, {0.0, -1.0, 1.0}, 6},
      {{-0.8, -0.2, 1.7}, {1.6, 1.4, 0.5}, 10}, {{2.4, 1.6, 1.5}, {4.4, 3.0, 0.8}, 10},
      {{3.0, 2.0, 1.5}, {4.4, 3.0, 0.8}, 1}};
  std::vector<Pose> path;
  int turn_away_frame = 0;
  for (std::size_t k = 0; k + 1 < keys.size(); ++k) {
    if (k == 4) turn_away_frame = int(path.size());
    for (int i = 0; i < keys[k].frames; ++i) {
      const double a = double(i) / keys[k].frames;
      const Eigen::Vector3d eye = (1 - a) * keys[k].eye + a * keys[k + 1].eye;
      const Eigen::Vector3d target = (1 - a) * keys[k].target + a * keys[k + 1].target;
      path.push_back(look_at(eye, target));
    }
  }
  seq.move_frame = turn_away_frame + 4;  // while the camera faces the wall

  const auto shell = room(-1.5, -1.5, 5.6, 4.2);
  for (int f = 0; f < int(path.size()); ++f) {
    std::vector<SceneBox> scene = shell;
    for (int i = 0; i < int(specs.size()); ++i) {
      SceneBox b;
      b.instance = i + 1;
      b.category = specs[i].category;
      b.box = f >= seq.move_frame ? specs[i].after : specs[i].before;
      b.colour = specs[i].colour;
      b.texture = specs[i].texture;
      scene.push_back(b);
    }
    const Render r = render(scene, seq.intrinsics, path[f]);
    FrameInput in;
    in.frame_id = f;
    in.stamp = std::int64_t(f) * 66'666'667;  // 15 Hz
    in.intrinsics = seq.intrinsics;
    in.pose = path[f];
    in.rgb = r.rgb;
    in.depth = r.depth;
    in.detections = oracle_detections(r, categories, min_mask_pixels);
    seq.frames.push_back(std::move(in));
  }
  return seq;
}

}  // namespace pom::test
