#include "pom/memory/lifting.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "pom/memory/errors.hpp"
#include "pom/memory/outlier_filter.hpp"

namespace pom {

const char* to_string(LiftStatus s) {
  switch (s) {
    case LiftStatus::kOk:
      return "ok";
    case LiftStatus::kBorder:
      return "touches the image border";
    case LiftStatus::kEmptyMask:
      return "empty mask";
    case LiftStatus::kTooFewPoints:
      return "too few points with valid depth";
  }
  return "?";
}

bool touches_border(const cv::Rect& box, int width, int height, double f) {
  if (f <= 0) return false;
  // The authors' implementation's corners x1, y1, x2, y2 come from centre/size, so
  // x2 = x1 + w (exclusive end).
  const double x1 = box.x, y1 = box.y, x2 = box.x + box.width, y2 = box.y + box.height;
  return y1 <= f * height || x1 <= f * width || y2 >= (1 - f) * height || x2 >= (1 - f) * width;
}

void collect_world_points(const cv::Mat& depth, const cv::Mat& mask, const cv::Rect& box,
                          const Intrinsics& K, const Pose& pose, const LiftingConfig& config,
                          std::vector<Eigen::Vector3d>& out) {
  out.clear();
  const cv::Rect roi = box & cv::Rect(0, 0, depth.cols, depth.rows);
  const int stride = std::max(1, config.pixel_stride);
  const float zmin = float(config.min_depth), zmax = float(config.max_depth);
  const double ifx = 1.0 / K.fx, ify = 1.0 / K.fy;
  for (int v = roi.y; v < roi.y + roi.height; v += stride) {
    const float* drow = depth.ptr<float>(v);
    const std::uint8_t* mrow = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(v);
    const double yn = (v - K.cy) * ify;
    for (int u = roi.x; u < roi.x + roi.width; u += stride) {
      if (mrow && !mrow[u]) continue;
      const float z = drow[u];
      if (!(z >= zmin && z <= zmax)) continue;  // also rejects NaN
      const Eigen::Vector3d pc((u - K.cx) * ifx * z, yn * z, z);
      out.push_back(pose.R * pc + pose.t);
    }
  }
}

std::size_t ray_trim(std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& camera_centre,
                     double trim_fraction) {
  const std::size_t n = points.size();
  if (n == 0) return 0;
  const std::size_t k = std::size_t(std::floor(trim_fraction * double(n)));
  if (2 * k >= n) return 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= double(n);
  Eigen::Vector3d d = mean - camera_centre;
  const double norm = d.norm();
  d = norm > 0 ? Eigen::Vector3d(d / norm) : Eigen::Vector3d::UnitZ();
  if (k == 0) return n;
  // Keep ranks k … n−k−1 of s = (p − t)·d. Two partial selections instead of a full sort:
  // the kept set is the same, its order does not matter for a box.
  auto by_s = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return (a - camera_centre).dot(d) < (b - camera_centre).dot(d);
  };
  std::nth_element(points.begin(), points.begin() + k, points.end(), by_s);
  std::nth_element(points.begin() + k, points.begin() + (n - k - 1), points.end(), by_s);
  // Now [k, n−k) holds the kept ranks; move them to the front.
  std::move(points.begin() + k, points.begin() + (n - k), points.begin());
  return n - 2 * k;
}

LiftResult lift_detection(const cv::Mat& depth, const cv::Mat& mask, const cv::Rect& box,
                          const Intrinsics& K, const Pose& pose, const LiftingConfig& config,
                          std::vector<Eigen::Vector3d>& scratch) {
  if (depth.type() != CV_32FC1) throw InputError("lifting: depth must be CV_32FC1 metres");
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != depth.size())) {
    throw InputError("lifting: mask is " + std::to_string(mask.cols) + "x" +
                     std::to_string(mask.rows) + " of type " + std::to_string(mask.type()) +
                     ", expected CV_8UC1 " + std::to_string(depth.cols) + "x" +
                     std::to_string(depth.rows));
  }
  LiftResult r;
  if (touches_border(box, depth.cols, depth.rows, config.border_fraction)) {
    r.status = LiftStatus::kBorder;
    return r;
  }
  const cv::Rect roi = box & cv::Rect(0, 0, depth.cols, depth.rows);
  r.mask_pixels = mask.empty() ? roi.area() : cv::countNonZero(mask(roi));
  if (r.mask_pixels == 0) {
    r.status = LiftStatus::kEmptyMask;
    return r;
  }
  collect_world_points(depth, mask, box, K, pose, config, scratch);
  if (config.outlier_removal && int(scratch.size()) > config.outlier_mean_k) {
    remove_statistical_outliers(scratch, config.outlier_mean_k, config.outlier_stddev);
  }
  r.valid_points = int(scratch.size());
  if (r.valid_points < std::max(1, config.min_points)) {
    r.status = LiftStatus::kTooFewPoints;
    return r;
  }
  const std::size_t kept = ray_trim(scratch, pose.t, config.trim_fraction);
  r.kept_points = int(kept);
  if (kept == 0) {
    r.status = LiftStatus::kTooFewPoints;
    return r;
  }
  Eigen::Vector3d lo = scratch[0], hi = scratch[0];
  for (std::size_t i = 1; i < kept; ++i) {
    lo = lo.cwiseMin(scratch[i]);
    hi = hi.cwiseMax(scratch[i]);
  }
  r.box = Aabb{lo, hi};
  r.status = LiftStatus::kOk;
  return r;
}

}  // namespace pom
