#include "box_scene.hpp"

#include <cmath>
#include <limits>

namespace pom::test {

std::vector<SceneBox> room(double x0, double y0, double x1, double y1, double h) {
  const double t = 0.1;
  auto slab = [](Eigen::Vector3d a, Eigen::Vector3d b, cv::Vec3b c) {
    SceneBox s;
    s.box = {a, b};
    s.colour = c;
    s.texture = Texture::kChecker;
    return s;
  };
  return {
      slab({x0 - t, y0 - t, -t}, {x1 + t, y1 + t, 0.0}, {150, 160, 170}),
      slab({x0 - t, y0 - t, 0}, {x0, y1 + t, h}, {200, 210, 215}),
      slab({x1, y0 - t, 0}, {x1 + t, y1 + t, h}, {190, 205, 210}),
      slab({x0, y0 - t, 0}, {x1, y0, h}, {205, 200, 195}),
      slab({x0, y1, 0}, {x1, y1 + t, h}, {185, 195, 200}),
  };
}

namespace {

// Slab test; returns the entry distance along the ray (or +inf) and the hit face axis.
double intersect(const Aabb& b, const Eigen::Vector3d& o, const Eigen::Vector3d& inv_d, int& axis) {
  double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
  axis = -1;
  for (int i = 0; i < 3; ++i) {
    double a = (b.min[i] - o[i]) * inv_d[i], c = (b.max[i] - o[i]) * inv_d[i];
    if (a > c) std::swap(a, c);
    if (a > t0) {
      t0 = a;
      axis = i;
    }
    t1 = std::min(t1, c);
    if (t0 > t1) return std::numeric_limits<double>::infinity();
  }
  return axis < 0 ? std::numeric_limits<double>::infinity() : t0;  // camera inside: no hit
}

}  // namespace

Render render(const std::vector<SceneBox>& scene, const Intrinsics& K, const Pose& pose) {
  Render r;
  r.rgb = cv::Mat(K.height, K.width, CV_8UC3, cv::Scalar(40, 40, 40));
  r.depth = cv::Mat::zeros(K.height, K.width, CV_32FC1);
  r.instance = cv::Mat::zeros(K.height, K.width, CV_32SC1);
  const Eigen::Vector3d light = Eigen::Vector3d(0.3, 0.5, 1.0).normalized();
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d dc = back_project(K, u, v, 1.0);  // z = 1 in the camera frame
      const Eigen::Vector3d d = pose.R * dc;
      const Eigen::Vector3d inv(1.0 / d.x(), 1.0 / d.y(), 1.0 / d.z());
      double best = std::numeric_limits<double>::infinity();
      int best_i = -1, best_axis = 0;
      for (int i = 0; i < int(scene.size()); ++i) {
        int axis;
        const double t = intersect(scene[i].box, pose.t, inv, axis);
        if (t < best) {
          best = t;
          best_i = i;
          best_axis = axis;
        }
      }
      if (best_i < 0) continue;
      const SceneBox& s = scene[best_i];
      const Eigen::Vector3d p = pose.t + best * d;
      r.depth.at<float>(v, u) = float(best);  // d has camera z = 1, so t is the planar depth
      r.instance.at<int>(v, u) = s.instance;
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[best_axis] = d[best_axis] > 0 ? -1.0 : 1.0;
      double shade = 0.55 + 0.45 * std::abs(n.dot(light));
      const int a = (best_axis + 1) % 3, b = (best_axis + 2) % 3;
      if (s.texture == Texture::kStripes) {
        shade *= (int(std::floor(p[a] / 0.02)) % 2 == 0) ? 1.0 : 0.6;
      } else if (s.texture == Texture::kChecker) {
        shade *=
            ((int(std::floor(p[a] / 0.25)) + int(std::floor(p[b] / 0.25))) % 2 == 0) ? 1.0 : 0.85;
      }
      cv::Vec3b& px = r.rgb.at<cv::Vec3b>(v, u);
      for (int c = 0; c < 3; ++c) px[c] = cv::saturate_cast<std::uint8_t>(s.colour[c] * shade);
    }
  }
  return r;
}

}  // namespace pom::test
