#include "pom/memory/dynamic_split.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "pom/memory/errors.hpp"

namespace pom {

void SplitConfig::validate() const {
  if (method != "depth" && method != "visual" && method != "depth_and_visual" && method != "off") {
    throw InputError("split.method must be depth, visual, depth_and_visual or off, got '" + method +
                     "'");
  }
  if (!(depth_tolerance >= 0)) throw InputError("split.depth_tolerance must be >= 0");
  if (depth_samples != 1 && depth_samples != 9) {
    throw InputError("split.depth_samples must be 1 or 9");
  }
  if (!(see_through_fraction > 0 && see_through_fraction <= 1)) {
    throw InputError("split.see_through_fraction must be in (0, 1]");
  }
  UpAxis::parse(up_axis);
  if (!(min_depth > 0 && max_depth > min_depth)) {
    throw InputError("split.min_depth/max_depth must satisfy 0 < min_depth < max_depth");
  }
}

const char* to_string(SplitVerdict v) {
  switch (v) {
    case SplitVerdict::kStatic:
      return "static";
    case SplitVerdict::kDynamic:
      return "dynamic";
    case SplitVerdict::kNotTestable:
      return "not testable";
    case SplitVerdict::kUndecided:
      return "undecided";
  }
  return "?";
}

namespace {

// Depth at the pixel nearest (u, v), or NaN for a hole.
float depth_at(const cv::Mat& depth, double u, double v) {
  const int c = int(std::lround(u)), r = int(std::lround(v));
  if (c < 0 || r < 0 || c >= depth.cols || r >= depth.rows) return NAN;
  const float z = depth.at<float>(r, c);
  return (std::isfinite(z) && z > 0) ? z : NAN;
}

}  // namespace

DepthEvidence depth_evidence(const Aabb& box, const cv::Mat& depth, const Intrinsics& K,
                             const Pose& pose, const SplitConfig& config) {
  DepthEvidence ev;
  const Eigen::Vector3d c = box.center();
  std::array<Eigen::Vector3d, 9> pts;
  int n = 0;
  pts[n++] = c;
  if (config.depth_samples > 1) {
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3d corner((i & 1) ? box.max.x() : box.min.x(),
                                   (i & 2) ? box.max.y() : box.min.y(),
                                   (i & 4) ? box.max.z() : box.min.z());
      pts[n++] = c + 0.5 * (corner - c);
    }
  }
  const double tol = config.depth_tolerance;
  const UpAxis up = UpAxis::parse(config.up_axis);
  const double band = std::min(tol, 0.2 * (up.top(box) - up.bottom(box)));
  const double support_top = up.bottom(box) + band;
  for (int i = 0; i < n; ++i) {
    const auto px = project(K, pose, pts[i], config.min_depth);
    if (!px || !in_image(K, px->u, px->v)) continue;
    ++ev.samples;
    const float z_obs = depth_at(depth, px->u, px->v);
    if (!std::isfinite(z_obs)) continue;
    ++ev.valid;
    const Eigen::Vector3d q = pose.to_world(back_project(K, px->u, px->v, z_obs));
    const bool in_box = box.contains(q, tol);
    if (in_box && up.height(q) > support_top) {
      ++ev.on_surface;
    } else if (in_box && z_obs > px->depth) {
      ++ev.on_support;
    } else if (z_obs > px->depth + tol) {
      ++ev.see_through;
    } else if (z_obs < px->depth - tol) {
      ++ev.occluded;
    }
  }
  return ev;
}

SplitVerdict depth_test(const Aabb& box, const cv::Mat& depth, const Intrinsics& K,
                        const Pose& pose, const SplitConfig& config) {
  // The authors' implementation projects with |z| and never checks z > 0, so an object behind
  // the camera can be marked dynamic; here it is not testable.
  const auto centre = project(K, pose, box.center(), config.min_depth);
  if (!centre || centre->depth > config.max_depth || !in_image(K, centre->u, centre->v)) {
    return SplitVerdict::kNotTestable;
  }
  const DepthEvidence ev = depth_evidence(box, depth, K, pose, config);
  if (ev.valid == 0) return SplitVerdict::kNotTestable;
  if (ev.on_surface > 0) return SplitVerdict::kStatic;
  const double needed = config.see_through_fraction * ev.valid;
  if (ev.see_through >= needed) return SplitVerdict::kDynamic;
  if (ev.see_through + ev.on_support >= needed) return SplitVerdict::kUndecided;
  return SplitVerdict::kStatic;
}

std::optional<cv::Rect> visible_crop(const Aabb& box, const cv::Mat& depth, const Intrinsics& K,
                                     const Pose& pose, const SplitConfig& config) {
  double u0 = 1e18, v0 = 1e18, u1 = -1e18, v1 = -1e18;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner((i & 1) ? box.max.x() : box.min.x(),
                                 (i & 2) ? box.max.y() : box.min.y(),
                                 (i & 4) ? box.max.z() : box.min.z());
    const auto px = project(K, pose, corner, config.min_depth);
    if (!px || !in_image(K, px->u, px->v) || px->depth > config.max_depth) return std::nullopt;
    u0 = std::min(u0, px->u);
    v0 = std::min(v0, px->v);
    u1 = std::max(u1, px->u);
    v1 = std::max(v1, px->v);
  }
  const DepthEvidence ev = depth_evidence(box, depth, K, pose, config);
  if (ev.valid == 0 || 2 * ev.occluded >= ev.valid) return std::nullopt;  // occluded
  const cv::Rect crop(cv::Point(int(std::floor(u0 + 0.5)), int(std::floor(v0 + 0.5))),
                      cv::Point(int(std::floor(u1 + 0.5)) + 1, int(std::floor(v1 + 0.5)) + 1));
  const cv::Rect clipped = crop & cv::Rect(0, 0, K.width, K.height);
  if (clipped.area() < config.min_crop_pixels) return std::nullopt;
  return clipped;
}

}  // namespace pom
