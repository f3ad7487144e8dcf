#include "pom/memory/lifting.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "pom/memory/errors.hpp"
#include "pom/memory/frame.hpp"
#include "pom/memory/outlier_filter.hpp"

namespace pom {

const char* to_string(LiftStatus s) {
  switch (s) {
    case LiftStatus::kOk:
      return "ok";
    case LiftStatus::kBorder:
      return "touches the image border";
    case LiftStatus::kBorderSliver:
      return "cut by the image border with too few pixels";
    case LiftStatus::kEmptyMask:
      return "empty mask";
    case LiftStatus::kTooFewPoints:
      return "too few points with valid depth";
  }
  return "?";
}

std::string faces_to_string(BoxFaces faces) {
  static const char* const kNames[6] = {"x-min", "x-max", "y-min", "y-max", "z-min", "z-max"};
  std::string out;
  for (int i = 0; i < 6; ++i) {
    if (faces & (1u << i)) out += (out.empty() ? "" : " ") + std::string(kNames[i]);
  }
  return out;
}

bool border_policy_drops(const LiftingConfig& config) { return config.border_policy == "drop"; }

unsigned cut_sides(const cv::Rect& box, int width, int height, int margin) {
  unsigned sides = 0;
  if (box.x <= margin) sides |= 1;
  if (box.y <= margin) sides |= 2;
  if (box.x + box.width >= width - margin) sides |= 4;
  if (box.y + box.height >= height - margin) sides |= 8;
  return sides;
}

bool touches_border(const cv::Rect& box, int width, int height, double f) {
  if (f <= 0) return false;
  // The authors' implementation's corners x1, y1, x2, y2 come from centre/size, so
  // x2 = x1 + w (exclusive end).
  const double x1 = box.x, y1 = box.y, x2 = box.x + box.width, y2 = box.y + box.height;
  return y1 <= f * height || x1 <= f * width || y2 >= (1 - f) * height || x2 >= (1 - f) * width;
}

namespace {

//! Pixels this close to a side of the image where the object is truncated are at a cut.
int cut_band(int width, int height) {
  return std::max(3, int(std::lround(0.01 * std::max(width, height))));
}

//! The pixel loop of collect_world_points. `mask` covers `box & image` (mask_over_box; empty:
//! the whole box). With `cut` non-null it also collects the world points of pixels at a cut:
//! within the band of a truncated side (`sides`, see cut_sides), or next to a pixel outside the
//! mask that is nearer by more than the occlusion margin.
void collect_points(const cv::Mat& depth, const cv::Mat& mask, const cv::Rect& box,
                    const Intrinsics& K, const Pose& pose, const LiftingConfig& config,
                    unsigned sides, std::vector<Eigen::Vector3d>& out,
                    std::vector<Eigen::Vector3d>* cut) {
  out.clear();
  if (cut) cut->clear();
  const cv::Rect roi = box & cv::Rect(0, 0, depth.cols, depth.rows);
  const int stride = std::max(1, config.pixel_stride);
  const float zmin = float(config.min_depth), zmax = float(config.max_depth);
  const double ifx = 1.0 / K.fx, ify = 1.0 / K.fy;
  const int band = cut_band(depth.cols, depth.rows);
  const int step = std::max(2, stride);  // neighbour distance of the occlusion test
  const float margin = float(config.occlusion_margin);
  const bool has_mask = !mask.empty();
  const bool occlusion = cut && margin > 0;
  const int u_end = roi.x + roi.width, v_end = roi.y + roi.height;
  // Row v of the mask, indexed by u - roi.x (nullptr when the row is outside the box:
  // everything there is outside).
  auto mask_row = [&](int v) -> const std::uint8_t* {
    return v >= roi.y && v < v_end && has_mask ? mask.ptr<std::uint8_t>(v - roi.y) : nullptr;
  };
  // Whether pixel (u, v) of a row whose mask row is `m` belongs to the detection.
  auto inside = [&](const std::uint8_t* m, int u, int v) {
    return v >= roi.y && v < v_end && u >= roi.x && u < u_end && (!has_mask || m[u - roi.x] != 0);
  };
  // True when the pixel (u, v), outside the detection, reads nearer than z − margin.
  auto nearer = [&](int u, int v, float z) {
    if (u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) return false;
    const float zn = depth.ptr<float>(v)[u];
    return zn >= zmin && zn <= zmax && zn < z - margin;
  };
  for (int v = roi.y; v < v_end; v += stride) {
    const float* drow = depth.ptr<float>(v);
    const std::uint8_t* mrow = mask_row(v);
    const std::uint8_t* mup = mask_row(v - step);
    const std::uint8_t* mdown = mask_row(v + step);
    const double yn = (v - K.cy) * ify;
    const bool row_cut = ((sides & 2) && v < band) || ((sides & 8) && v >= depth.rows - band);
    const bool rows_inside = v - step >= roi.y && v + step < v_end;
    for (int u = roi.x; u < u_end; u += stride) {
      if (mrow && !mrow[u - roi.x]) continue;
      const float z = drow[u];
      if (!(z >= zmin && z <= zmax)) continue;  // also rejects NaN
      const Eigen::Vector3d pc((u - K.cx) * ifx * z, yn * z, z);
      out.push_back(pose.R * pc + pose.t);
      if (!cut) continue;
      bool at_cut = row_cut || ((sides & 1) && u < band) || ((sides & 4) && u >= depth.cols - band);
      if (!at_cut && occlusion) {
        // Only pixels at the edge of the detection can be next to an occluder; the interior
        // is ruled out first with four plain reads.
        const bool interior = rows_inside && u - step >= roi.x && u + step < u_end &&
                              (!has_mask || (mrow[u - step - roi.x] && mrow[u + step - roi.x] &&
                                             mup[u - roi.x] && mdown[u - roi.x]));
        at_cut = !interior && ((!inside(mrow, u - step, v) && nearer(u - step, v, z)) ||
                               (!inside(mrow, u + step, v) && nearer(u + step, v, z)) ||
                               (!inside(mup, u, v - step) && nearer(u, v - step, z)) ||
                               (!inside(mdown, u, v + step) && nearer(u, v + step, z)));
      }
      if (at_cut) cut->push_back(out.back());
    }
  }
}

Eigen::Vector3d unit_ray_to_mean(const std::vector<Eigen::Vector3d>& points, std::size_t n,
                                 const Eigen::Vector3d& camera_centre) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) mean += points[i];
  mean /= double(n);
  const Eigen::Vector3d d = mean - camera_centre;
  const double norm = d.norm();
  return norm > 0 ? Eigen::Vector3d(d / norm) : Eigen::Vector3d::UnitZ();
}

//! Faces of `box` (the hull of the first `n` points) that the view did not bound: those whose
//! nearby points are mostly cut points.
BoxFaces unseen_faces(const Aabb& box, const std::vector<Eigen::Vector3d>& points, std::size_t n,
                      const std::vector<Eigen::Vector3d>& cut, const LiftingConfig& config) {
  if (cut.empty()) return kNoFaces;
  const double tol = config.face_tolerance;
  const Aabb grown = box.grown(tol);
  std::array<int, 6> near{}, near_cut{};
  auto count = [&](const Eigen::Vector3d& p, std::array<int, 6>& c) {
    for (int a = 0; a < 3; ++a) {
      if (p[a] - box.min[a] <= tol) ++c[2 * a];
      if (box.max[a] - p[a] <= tol) ++c[2 * a + 1];
    }
  };
  for (std::size_t i = 0; i < n; ++i) count(points[i], near);
  for (const Eigen::Vector3d& p : cut) {
    if (grown.contains(p)) count(p, near_cut);
  }
  BoxFaces faces = kNoFaces;
  for (int f = 0; f < 6; ++f) {
    if (near[f] > 0 && near_cut[f] >= config.unseen_face_fraction * near[f]) {
      faces |= BoxFaces(1u << f);
    }
  }
  return faces;
}

}  // namespace

void collect_world_points(const cv::Mat& depth, const cv::Mat& mask, const cv::Rect& box,
                          const Intrinsics& K, const Pose& pose, const LiftingConfig& config,
                          std::vector<Eigen::Vector3d>& out) {
  collect_points(depth, mask_over_box(mask, box, depth.size()), box, K, pose, config, 0, out,
                 nullptr);
}

std::size_t depth_gap_cut(std::vector<Eigen::Vector3d>& points,
                          const Eigen::Vector3d& camera_centre, double gap) {
  const std::size_t n = points.size();
  if (n == 0 || !(gap > 0)) return n;
  const Eigen::Vector3d d = unit_ray_to_mean(points, n, camera_centre);
  // A histogram of s with bins of a quarter of the gap, so that the cut costs O(n): a gap is a
  // run of at least four bins that are (nearly) empty. "Nearly": mixed pixels at a depth edge
  // put a few points between the object and the wall, and must not bridge the gap.
  thread_local std::vector<double> along;  // s of each point, computed once
  along.resize(n);
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t i = 0; i < n; ++i) {
    along[i] = (points[i] - camera_centre).dot(d);
    lo = std::min(lo, along[i]);
    hi = std::max(hi, along[i]);
  }
  const double width = gap / 4;
  const std::size_t bins = std::size_t(std::min((hi - lo) / width, 1e6)) + 1;
  if (bins < 5) return n;
  std::vector<std::size_t> hist(bins, 0);
  auto bin_of = [&](double s) { return std::min(bins - 1, std::size_t((s - lo) / width)); };
  for (std::size_t i = 0; i < n; ++i) ++hist[bin_of(along[i])];
  // A gap is a run of at least four sparse bins between two non-sparse ones (a sparse tail at
  // either end is not a gap: the trim deals with tails). The gap bins' points are dropped, and of
  // the parts between gaps the one with the most points is kept.
  const std::size_t sparse = std::max<std::size_t>(2, n / 2000);
  std::vector<bool> in_gap(bins, false);
  std::size_t first_full = bins, last_full = 0;
  for (std::size_t b = 0; b < bins; ++b) {
    if (hist[b] >= sparse) {
      first_full = std::min(first_full, b);
      last_full = b;
    }
  }
  if (first_full == bins) return n;
  for (std::size_t b = first_full; b <= last_full;) {
    if (hist[b] >= sparse) {
      ++b;
      continue;
    }
    std::size_t e = b;
    while (e <= last_full && hist[e] < sparse) ++e;
    if (e - b >= 4) std::fill(in_gap.begin() + long(b), in_gap.begin() + long(e), true);
    b = e;
  }
  std::size_t best_begin = 0, best_end = bins, best_count = 0;
  for (std::size_t b = 0; b < bins;) {
    if (in_gap[b]) {
      ++b;
      continue;
    }
    std::size_t e = b, count = 0;
    while (e < bins && !in_gap[e]) count += hist[e++];
    if (count > best_count) {
      best_count = count;
      best_begin = b;
      best_end = e;
    }
    b = e;
  }
  if (best_begin == 0 && best_end == bins) return n;
  std::size_t kept = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t b = bin_of(along[i]);
    if (b >= best_begin && b < best_end) std::swap(points[kept++], points[i]);
  }
  return kept;
}

std::size_t ray_trim(std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& camera_centre,
                     double trim_fraction) {
  const std::size_t n = points.size();
  if (n == 0) return 0;
  const std::size_t k = std::size_t(std::floor(trim_fraction * double(n)));
  if (2 * k >= n) return 0;
  if (k == 0) return n;
  const Eigen::Vector3d d = unit_ray_to_mean(points, n, camera_centre);
  // Keep ranks k … n−k−1 of s = (p − t)·d. Two partial selections over (s, index) pairs instead
  // of a full sort, each s computed once: the kept set is the same (ties by index), its order
  // does not matter for a box.
  thread_local std::vector<std::pair<double, std::uint32_t>> rank;
  thread_local std::vector<Eigen::Vector3d> kept;
  rank.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    rank[i] = {(points[i] - camera_centre).dot(d), std::uint32_t(i)};
  }
  std::nth_element(rank.begin(), rank.begin() + k, rank.end());
  std::nth_element(rank.begin() + k, rank.begin() + (n - k - 1), rank.end());
  kept.clear();
  for (std::size_t j = k; j < n - k; ++j) kept.push_back(points[rank[j].second]);
  std::copy(kept.begin(), kept.end(), points.begin());
  return n - 2 * k;
}

LiftResult lift_detection(const cv::Mat& depth, const cv::Mat& mask, const cv::Rect& box,
                          const Intrinsics& K, const Pose& pose, const LiftingConfig& config,
                          LiftScratch& scratch) {
  if (depth.type() != CV_32FC1) throw InputError("lifting: depth must be CV_32FC1 metres");
  if (!mask.empty() && mask.type() != CV_8UC1) {
    throw InputError("lifting: mask is of type " + std::to_string(mask.type()) +
                     ", expected CV_8UC1");
  }
  cv::Mat box_mask;
  try {
    box_mask = mask_over_box(mask, box, depth.size());
  } catch (const InputError& e) {
    throw InputError(std::string("lifting: ") + e.what());
  }
  LiftResult r;
  r.border_cut = touches_border(box, depth.cols, depth.rows, config.border_fraction);
  if (r.border_cut && border_policy_drops(config)) {
    r.status = LiftStatus::kBorder;
    return r;
  }
  const cv::Rect roi = box & cv::Rect(0, 0, depth.cols, depth.rows);
  r.mask_pixels = box_mask.empty() ? roi.area() : cv::countNonZero(box_mask);
  if (r.mask_pixels == 0) {
    r.status = LiftStatus::kEmptyMask;
    return r;
  }
  if (r.border_cut && r.mask_pixels < config.partial_min_pixels) {
    r.status = LiftStatus::kBorderSliver;
    return r;
  }
  const unsigned sides =
      r.border_cut ? cut_sides(box, depth.cols, depth.rows, cut_band(depth.cols, depth.rows)) : 0;
  const bool faces = r.border_cut || config.occlusion_margin > 0;
  std::vector<Eigen::Vector3d>& points = scratch.points;
  collect_points(depth, box_mask, box, K, pose, config, sides, points,
                 faces ? &scratch.cut : nullptr);
  if (config.outlier_removal && int(points.size()) > config.outlier_mean_k) {
    remove_statistical_outliers(points, config.outlier_mean_k, config.outlier_stddev);
  }
  r.valid_points = int(points.size());
  if (r.valid_points < std::max(1, config.min_points)) {
    r.status = LiftStatus::kTooFewPoints;
    return r;
  }
  const std::size_t after_gap = depth_gap_cut(points, pose.t, config.depth_gap);
  r.gap_dropped = r.valid_points - int(after_gap);
  points.resize(after_gap);
  const std::size_t kept = ray_trim(points, pose.t, config.trim_fraction);
  r.kept_points = int(kept);
  if (kept == 0 || int(after_gap) < std::max(1, config.min_points)) {
    r.status = LiftStatus::kTooFewPoints;
    return r;
  }
  Eigen::Vector3d lo = points[0], hi = points[0];
  for (std::size_t i = 1; i < kept; ++i) {
    lo = lo.cwiseMin(points[i]);
    hi = hi.cwiseMax(points[i]);
  }
  r.box = Aabb{lo, hi};
  if (faces) r.unseen_faces = unseen_faces(r.box, points, kept, scratch.cut, config);
  r.status = LiftStatus::kOk;
  return r;
}

}  // namespace pom
