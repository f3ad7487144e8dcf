// One of the two translation units that include PCL (with outlier_filter.cpp): the depth
// segmentation of one box (segment_box) and of a whole frame (depth_clusters.hpp, used by the
// geometry detector).
#include "pom/memory/box_segmentation.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/console/print.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <string>
#include <unordered_map>
#include <vector>

#include "depth_clusters.hpp"
#include "pom/memory/errors.hpp"

namespace pom {
namespace {

enum SampleState : std::uint8_t { kActive = 0, kAside = 1, kRemoved = 2 };

[[noreturn]] void bad_field(const char* field, double v, const char* rule) {
  throw InputError(std::string("box segmentation config: ") + field + " = " + std::to_string(v) +
                   " " + rule);
}

//! The 5th-95th percentile spread of `idx` along their longest in-plane direction (metres).
double in_plane_extent(const pcl::PointCloud<pcl::PointXYZ>& cloud, const pcl::Indices& idx,
                       const Eigen::Vector4d& plane) {
  if (idx.size() < 3) return 0;
  // In-plane axes, then the principal direction of the inliers within the plane.
  const Eigen::Vector3d n = plane.head<3>();
  const Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  std::vector<Eigen::Vector2d> q;
  q.reserve(idx.size());
  for (const auto i : idx) {
    const Eigen::Vector3d p = cloud[std::size_t(i)].getVector3fMap().cast<double>();
    q.emplace_back(p.dot(a), p.dot(b));
    mean += q.back();
  }
  mean /= double(q.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& v : q) cov += (v - mean) * (v - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  const Eigen::Vector2d major = eig.eigenvectors().col(1);
  std::vector<double> s;
  s.reserve(q.size());
  for (const auto& v : q) s.push_back((v - mean).dot(major));
  const std::size_t lo = s.size() / 20, hi = s.size() - 1 - s.size() / 20;
  std::nth_element(s.begin(), s.begin() + std::ptrdiff_t(lo), s.end());
  const double low = s[lo];
  std::nth_element(s.begin(), s.begin() + std::ptrdiff_t(hi), s.end());
  return s[hi] - low;
}

//! The least-squares plane of `idx` (through their centroid, normal along the least spread),
//! oriented like `near`.
Eigen::Vector4f fit_plane(const pcl::PointCloud<pcl::PointXYZ>& cloud, const pcl::Indices& idx,
                          const Eigen::Vector4f& near) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto i : idx) mean += cloud[std::size_t(i)].getVector3fMap().cast<double>();
  mean /= double(idx.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto i : idx) {
    const Eigen::Vector3d d = cloud[std::size_t(i)].getVector3fMap().cast<double>() - mean;
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d n = eig.eigenvectors().col(0);
  if (n.dot(near.head<3>().cast<double>()) < 0) n = -n;
  return Eigen::Vector4f(float(n.x()), float(n.y()), float(n.z()), float(-n.dot(mean)));
}

//! Rule 2's decision for a plane with its inliers `idx`, `near` / `far` points clearly off it
//! on the camera's side / the other side (see box_segmentation.hpp), `standing` of the near
//! ones seen over the plane's largest piece.
bool is_support(const pcl::PointCloud<pcl::PointXYZ>& cloud, const pcl::Indices& idx,
                const pcl::Indices& largest_piece, const Eigen::Vector4d& plane, double camera_side,
                int near, int far, int standing, const Eigen::Vector3d* up,
                const BoxSegmentationConfig& config) {
  if (std::abs(plane[3]) <= config.plane_distance) return false;  // seen edge-on
  const bool gravity = up && config.support_max_tilt_deg > 0;
  const double tilt = config.support_max_tilt_deg * M_PI / 180.0;
  const double up_dot = gravity ? camera_side * plane.head<3>().dot(*up) : 0.0;
  // A horizontal surface below the camera (its camera side is up): a floor, a table top.
  // (With support_min_evidence: only when something stands on it, seen over its largest piece;
  // the empty top of a cabinet is the cabinet's face.)
  if (gravity && up_dot >= std::cos(tilt)) {
    return double(standing) >= config.support_min_evidence * double(idx.size());
  }
  // Wider than any object.
  if (config.support_min_extent > 0 &&
      in_plane_extent(cloud, largest_piece, plane) >= config.support_min_extent) {
    return true;
  }
  // A vertical plane is a wall when it rises above the camera; else the face of an object
  // (a cabinet's front with things standing before it would pass the side rule).
  if (gravity && std::abs(up_dot) <= std::sin(tilt)) {
    if (!(config.wall_min_rise > 0)) return false;
    double top = -1e9;
    for (const auto i : idx)
      top = std::max(top, double(cloud[std::size_t(i)].getVector3fMap().cast<double>().dot(*up)));
    return top >= config.wall_min_rise;
  }
  return double(near) >= config.support_side_fraction * (near + far) &&
         double(near) >= config.support_min_evidence * double(idx.size());
}

//! Drops from `idx` the samples of the 8-connected pieces (on the stride grid) that hold fewer
//! than `share` of them; `largest` gets the samples of the largest piece.
void keep_large_pieces(const detail::DepthClusters& c, pcl::Indices& idx, double share,
                       pcl::Indices& largest) {
  cv::Mat grid = cv::Mat::zeros(c.grid_h, c.grid_w, CV_8UC1);
  for (const auto i : idx) {
    const cv::Point p = c.pixel_of[std::size_t(i)];
    grid.at<std::uint8_t>((p.y - c.roi.y) / c.stride, (p.x - c.roi.x) / c.stride) = 1;
  }
  cv::Mat labels, stats, centroids;
  cv::connectedComponentsWithStats(grid, labels, stats, centroids, 8, CV_32S);
  const double min_area = share * double(idx.size());
  int top = 1;
  for (int l = 2; l < stats.rows; ++l) {
    if (stats.at<int>(l, cv::CC_STAT_AREA) > stats.at<int>(top, cv::CC_STAT_AREA)) top = l;
  }
  pcl::Indices kept;
  kept.reserve(idx.size());
  largest.clear();
  for (const auto i : idx) {
    const cv::Point p = c.pixel_of[std::size_t(i)];
    const int l = labels.at<int>((p.y - c.roi.y) / c.stride, (p.x - c.roi.x) / c.stride);
    if (double(stats.at<int>(l, cv::CC_STAT_AREA)) >= min_area) kept.push_back(i);
    if (l == top) largest.push_back(i);
  }
  idx.swap(kept);
}

}  // namespace

void BoxSegmentationConfig::validate() const {
  if (pixel_stride < 1) bad_field("pixel_stride", pixel_stride, "must be >= 1");
  if (!(min_depth >= 0) || !std::isfinite(min_depth))
    bad_field("min_depth", min_depth, "must be >= 0");
  if (!(max_depth > min_depth)) bad_field("max_depth", max_depth, "must be > min_depth");
  if (!(plane_distance > 0) || !std::isfinite(plane_distance)) {
    bad_field("plane_distance", plane_distance, "must be > 0");
  }
  if (plane_max_iterations < 1)
    bad_field("plane_max_iterations", plane_max_iterations, "must be >= 1");
  if (!(min_plane_fraction > 0 && min_plane_fraction <= 1)) {
    bad_field("min_plane_fraction", min_plane_fraction, "must be in (0, 1]");
  }
  if (!(cluster_tolerance > 0) || !std::isfinite(cluster_tolerance)) {
    bad_field("cluster_tolerance", cluster_tolerance, "must be > 0");
  }
  if (min_cluster_points < 1) bad_field("min_cluster_points", min_cluster_points, "must be >= 1");
  if (max_planes < 0) bad_field("max_planes", max_planes, "must be >= 0");
  if (max_plane_attempts < 0) bad_field("max_plane_attempts", max_plane_attempts, "must be >= 0");
  if (!(support_side_fraction >= 0 && support_side_fraction <= 1)) {
    bad_field("support_side_fraction", support_side_fraction, "must be in [0, 1]");
  }
  if (!(support_min_evidence >= 0 && support_min_evidence <= 1)) {
    bad_field("support_min_evidence", support_min_evidence, "must be in [0, 1]");
  }
  if (!(plane_min_component >= 0 && plane_min_component <= 1)) {
    bad_field("plane_min_component", plane_min_component, "must be in [0, 1]");
  }
  if (!(support_max_tilt_deg >= 0 && support_max_tilt_deg < 90)) {
    bad_field("support_max_tilt_deg", support_max_tilt_deg, "must be in [0, 90)");
  }
  if (!(wall_min_rise >= 0) || !std::isfinite(wall_min_rise)) {
    bad_field("wall_min_rise", wall_min_rise, "must be >= 0");
  }
  if (!(min_plane_share_of_all >= 0 && min_plane_share_of_all <= 1)) {
    bad_field("min_plane_share_of_all", min_plane_share_of_all, "must be in [0, 1]");
  }
  if (plane_fit_stride < 1) bad_field("plane_fit_stride", plane_fit_stride, "must be >= 1");
  if (!(support_band >= 0) || !std::isfinite(support_band)) {
    bad_field("support_band", support_band, "must be >= 0");
  }
  if (!(support_min_extent >= 0) || !std::isfinite(support_min_extent)) {
    bad_field("support_min_extent", support_min_extent, "must be >= 0");
  }
}

namespace detail {

DepthClusters cluster_depth(const cv::Mat& depth, const cv::Rect& region, const Intrinsics& K,
                            const BoxSegmentationConfig& config, const Eigen::Vector3d* up) {
  // RANSAC reports degenerate samples ("too similar or collinear") on stderr and simply draws
  // again; on clean or quantised depth that is every frame. Failures reach us as results.
  static const bool quiet = [] {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    return true;
  }();
  (void)quiet;
  DepthClusters res;
  const cv::Rect roi = region & cv::Rect(0, 0, depth.cols, depth.rows);
  res.roi = roi;
  if (roi.area() <= 0) return res;

  const int s = config.pixel_stride;
  const int gw = (roi.width + s - 1) / s, gh = (roi.height + s - 1) / s;
  res.stride = s;
  res.grid_w = gw;
  res.grid_h = gh;
  const float zmin = float(config.min_depth), zmax = float(config.max_depth);
  auto valid = [&](float z) { return z >= zmin && z <= zmax; };  // false for NaN

  // 1. Samples on the stride grid; grid cell → point index (or -1).
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  res.grid.assign(std::size_t(gw) * gh, -1);
  for (int gy = 0; gy < gh; ++gy) {
    const int v = roi.y + gy * s;
    const float* row = depth.ptr<float>(v);
    for (int gx = 0; gx < gw; ++gx) {
      const int u = roi.x + gx * s;
      const float z = row[u];
      if (!valid(z)) continue;
      const Eigen::Vector3d p = back_project(K, u, v, z);
      res.grid[std::size_t(gy) * gw + gx] = int(cloud->size());
      cloud->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
      res.pixel_of.emplace_back(u, v);
    }
  }
  const int n = int(cloud->size());
  res.points.reserve(std::size_t(n));
  for (const auto& q : *cloud) res.points.emplace_back(q.x, q.y, q.z);
  if (n < config.min_cluster_points || n < 3) return res;

  // 2. Support planes out, object faces set aside.
  std::vector<std::uint8_t> state(std::size_t(n), kActive);
  pcl::SACSegmentation<pcl::PointXYZ> seg(/*random=*/false);  // fixed seed 12345: deterministic
  seg.setOptimizeCoefficients(true);
  seg.setModelType(pcl::SACMODEL_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(config.plane_distance);
  seg.setMaxIterations(config.plane_max_iterations);
  seg.setInputCloud(cloud);
  for (int attempt = 0;
       attempt < config.max_plane_attempts && res.support_planes_removed < config.max_planes;
       ++attempt) {
    pcl::IndicesPtr active(new pcl::Indices);
    for (int i = 0; i < n; ++i) {
      if (state[std::size_t(i)] == kActive) active->push_back(i);
    }
    // The share is of the points still in play: once the object's faces are set aside, the
    // floor strip around its base is most of what is left (real keyframes: 10-13 % of all).
    const double min_inliers =
        std::max({double(config.min_cluster_points), config.min_plane_fraction * active->size(),
                  config.min_plane_share_of_all * n});
    if (double(active->size()) < min_inliers || active->size() < 3) break;
    pcl::PointIndices inliers;
    pcl::ModelCoefficients coeff;
    pcl::Indices largest_piece;
    if (config.plane_fit_stride > 1) {
      // RANSAC on every k-th point in play, the inliers then counted on all of them.
      pcl::IndicesPtr sub(new pcl::Indices);
      for (std::size_t k = 0; k < active->size(); k += std::size_t(config.plane_fit_stride))
        sub->push_back((*active)[k]);
      if (sub->size() < 3) break;
      seg.setIndices(sub);
      seg.segment(inliers, coeff);
      if (coeff.values.size() != 4) break;
      // Inliers among all points in play, then the plane refitted to them (least squares)
      // and the inliers counted again: the subsample's plane is a little off.
      Eigen::Vector4f pl(coeff.values[0], coeff.values[1], coeff.values[2], coeff.values[3]);
      for (int pass = 0; pass < 2; ++pass) {
        pl /= pl.head<3>().norm();
        inliers.indices.clear();
        for (const auto i : *active) {
          const auto& q = (*cloud)[std::size_t(i)];
          if (std::abs(pl.head<3>().dot(q.getVector3fMap()) + pl[3]) <= config.plane_distance)
            inliers.indices.push_back(i);
        }
        if (pass == 1 || inliers.indices.size() < 3) break;
        pl = fit_plane(*cloud, inliers.indices, pl);
      }
      for (int k = 0; k < 4; ++k) coeff.values[std::size_t(k)] = pl[k];
    } else {
      seg.setIndices(active);
      seg.segment(inliers, coeff);
    }
    if (double(inliers.indices.size()) < min_inliers || coeff.values.size() != 4) break;
    if (config.plane_min_component > 0) {
      keep_large_pieces(res, inliers.indices, config.plane_min_component, largest_piece);
      if (double(inliers.indices.size()) < min_inliers) break;
    }
    Eigen::Vector4d plane(coeff.values[0], coeff.values[1], coeff.values[2], coeff.values[3]);
    const double norm = plane.head<3>().norm();
    if (!(norm > 0)) break;
    plane /= norm;
    // The camera centre is the origin: its signed distance is plane[3].
    const double camera_side = plane[3] >= 0 ? 1.0 : -1.0;
    std::vector<std::uint8_t> is_inlier(std::size_t(n), 0);
    for (const auto i : inliers.indices) is_inlier[std::size_t(i)] = 1;
    if (config.plane_min_component <= 0) largest_piece = inliers.indices;
    // The image rectangle of the plane's largest piece: what stands on it is seen over it.
    cv::Rect piece;
    for (const auto i : largest_piece)
      piece |= cv::Rect(res.pixel_of[std::size_t(i)], cv::Size(1, 1));
    int near_side = 0, far_side = 0, standing = 0;
    for (int i = 0; i < n; ++i) {
      if (is_inlier[std::size_t(i)] || state[std::size_t(i)] == kRemoved) continue;
      const auto& q = (*cloud)[std::size_t(i)];
      const double d = (plane[0] * q.x + plane[1] * q.y + plane[2] * q.z + plane[3]) * camera_side;
      if (config.support_band > 0 && std::abs(d) > config.support_band) continue;
      if (d > config.plane_distance) {
        ++near_side;
        if (piece.contains(res.pixel_of[std::size_t(i)])) ++standing;
      }
      if (d < -config.plane_distance) ++far_side;
    }
    const bool support = is_support(*cloud, inliers.indices, largest_piece, plane, camera_side,
                                    near_side, far_side, standing, up, config);
    for (const auto i : inliers.indices) state[std::size_t(i)] = support ? kRemoved : kAside;
    if (support) {
      ++res.support_planes_removed;
      res.removed_points += int(inliers.indices.size());
    } else {
      ++res.object_faces_kept;
    }
  }

  // 3. Euclidean clusters of what is left. Clustering every sample costs ~0.3 s for a
  // 640x480 box (hundreds of neighbours within 4 cm each), so the samples are first binned
  // into voxels of cluster_leaf_fraction × cluster_tolerance, the voxel centroids are
  // clustered with the full tolerance, and each sample takes its voxel's cluster. Samples of
  // one voxel are within 0.87 × leaf of each other, so they belong together anyway.
  pcl::IndicesPtr left(new pcl::Indices);
  for (int i = 0; i < n; ++i) {
    if (state[std::size_t(i)] != kRemoved) left->push_back(i);
  }
  if (int(left->size()) < config.min_cluster_points) return res;
  std::vector<std::vector<int>>& clusters = res.clusters;
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(config.cluster_tolerance);
  ec.setMaxClusterSize(std::numeric_limits<int>::max());
  ec.setSearchMethod(tree);
  std::vector<pcl::PointIndices> found;
  const double leaf = config.cluster_leaf_fraction * config.cluster_tolerance;
  if (leaf > 0) {
    std::unordered_map<std::uint64_t, int> voxel_of_key;
    std::vector<std::vector<int>> members;
    pcl::PointCloud<pcl::PointXYZ>::Ptr centroids(new pcl::PointCloud<pcl::PointXYZ>);
    // 21 bits per axis: ±1e6 leaves, far more than max_depth / leaf.
    auto cell = [leaf](float c) {
      return std::uint64_t(std::int64_t(std::floor(c / leaf)) + (1 << 20)) & 0x1FFFFF;
    };
    for (const auto i : *left) {
      const auto& q = (*cloud)[std::size_t(i)];
      const std::uint64_t key = cell(q.x) | (cell(q.y) << 21) | (cell(q.z) << 42);
      const auto [it, inserted] = voxel_of_key.emplace(key, int(members.size()));
      if (inserted) members.emplace_back();
      members[std::size_t(it->second)].push_back(int(i));
    }
    for (const auto& m : members) {
      Eigen::Vector3f c = Eigen::Vector3f::Zero();
      for (const int i : m) c += (*cloud)[std::size_t(i)].getVector3fMap();
      c /= float(m.size());
      centroids->push_back(pcl::PointXYZ(c.x(), c.y(), c.z()));
    }
    ec.setMinClusterSize(1);
    ec.setInputCloud(centroids);
    ec.extract(found);
    for (const auto& f : found) {
      std::vector<int> pts;
      for (const auto v : f.indices) {
        const auto& m = members[std::size_t(v)];
        pts.insert(pts.end(), m.begin(), m.end());
      }
      if (int(pts.size()) >= config.min_cluster_points) clusters.push_back(std::move(pts));
    }
  } else {
    ec.setMinClusterSize(config.min_cluster_points);
    ec.setInputCloud(cloud);
    ec.setIndices(left);
    ec.extract(found);
    for (const auto& f : found) clusters.emplace_back(f.indices.begin(), f.indices.end());
  }
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return res;
}

cv::Mat label_pixels(const DepthClusters& c, const std::vector<std::uint16_t>& label_of_sample,
                     const cv::Mat& depth, const Intrinsics& K, const BoxSegmentationConfig& config,
                     const std::vector<cv::Rect>* regions) {
  cv::Mat labels = cv::Mat::zeros(depth.size(), CV_16UC1);
  if (!regions) {
    label_region(c, label_of_sample, depth, K, config, c.roi, labels);
  } else {
    for (const cv::Rect& r : *regions) {
      label_region(c, label_of_sample, depth, K, config, r & c.roi, labels);
    }
  }
  return labels;
}

void label_region(const DepthClusters& c, const std::vector<std::uint16_t>& label_of_sample,
                  const cv::Mat& depth, const Intrinsics& K, const BoxSegmentationConfig& config,
                  const cv::Rect& region, cv::Mat& labels) {
  const cv::Rect roi = c.roi;
  const int s = c.stride, gw = c.grid_w, gh = c.grid_h;
  const float zmin = float(config.min_depth), zmax = float(config.max_depth);
  const double tol2 = config.cluster_tolerance * config.cluster_tolerance;
  for (int v = region.y; v < region.y + region.height; ++v) {
    const float* drow = depth.ptr<float>(v);
    std::uint16_t* lrow = labels.ptr<std::uint16_t>(v);
    const int gy0 = (v - roi.y) / s;
    const bool on_row = (v - roi.y) % s == 0;
    for (int u = region.x; u < region.x + region.width; ++u) {
      const float z = drow[u];
      if (!(z >= zmin && z <= zmax)) continue;  // false for NaN
      const int gx0 = (u - roi.x) / s;
      const bool on_col = (u - roi.x) % s == 0;
      if (on_row && on_col) {
        const int i = c.grid[std::size_t(gy0) * gw + gx0];
        if (i >= 0) lrow[u] = label_of_sample[std::size_t(i)];
        continue;
      }
      const Eigen::Vector3f p = back_project(K, u, v, z).cast<float>();
      double best_d2 = tol2;
      std::uint16_t label = 0;
      for (int dy = 0; dy <= (on_row ? 0 : 1); ++dy) {
        const int gy = gy0 + dy;
        if (gy >= gh) continue;
        for (int dx = 0; dx <= (on_col ? 0 : 1); ++dx) {
          const int gx = gx0 + dx;
          if (gx >= gw) continue;
          const int i = c.grid[std::size_t(gy) * gw + gx];
          if (i < 0) continue;
          const double d2 = (p - c.points[std::size_t(i)]).squaredNorm();
          if (d2 <= best_d2) {
            best_d2 = d2;
            label = label_of_sample[std::size_t(i)];
          }
        }
      }
      lrow[u] = label;
    }
  }
}

}  // namespace detail

BoxSegmentationResult segment_box(const cv::Mat& depth, const cv::Rect& box, const Intrinsics& K,
                                  const BoxSegmentationConfig& config) {
  config.validate();
  if (depth.empty() || depth.type() != CV_32FC1) {
    throw InputError("box segmentation: depth must be a non-empty CV_32FC1 image in metres");
  }
  if (depth.cols != K.width || depth.rows != K.height) {
    throw InputError("box segmentation: depth is " + std::to_string(depth.cols) + "x" +
                     std::to_string(depth.rows) + ", intrinsics say " + std::to_string(K.width) +
                     "x" + std::to_string(K.height));
  }
  BoxSegmentationResult res;
  const detail::DepthClusters c = detail::cluster_depth(depth, box, K, config);
  res.sampled_points = int(c.points.size());
  res.support_planes_removed = c.support_planes_removed;
  res.object_faces_kept = c.object_faces_kept;
  res.removed_points = c.removed_points;
  res.clusters = int(c.clusters.size());
  if (c.clusters.empty()) return res;

  // 4. The cluster the box is about: count × exp(−d / half-diagonal).
  const double bcx = box.x + 0.5 * box.width, bcy = box.y + 0.5 * box.height;
  const double half_diag = std::max(1.0, 0.5 * std::hypot(box.width, box.height));
  std::size_t best = 0;
  double best_score = -1;
  for (std::size_t k = 0; k < c.clusters.size(); ++k) {
    double su = 0, sv = 0;
    for (const auto i : c.clusters[k]) {
      su += c.pixel_of[std::size_t(i)].x;
      sv += c.pixel_of[std::size_t(i)].y;
    }
    const double m = double(c.clusters[k].size());
    const double d = std::hypot(su / m - bcx, sv / m - bcy);
    const double score = m * std::exp(-d / half_diag);
    if (score > best_score) {  // ties keep the earlier (larger) cluster
      best_score = score;
      best = k;
    }
  }
  std::vector<std::uint16_t> chosen(c.points.size(), 0);
  for (const auto i : c.clusters[best]) chosen[std::size_t(i)] = 1;
  res.chosen_points = int(c.clusters[best].size());

  // 5. Full-resolution mask: each valid pixel takes the label of its nearest cell-corner sample
  // (in 3D, within cluster_tolerance).
  res.mask = detail::label_pixels(c, chosen, depth, K, config) != 0;
  res.mask_pixels = cv::countNonZero(res.mask);
  return res;
}

cv::Mat segment_box_from_depth(const cv::Mat& depth, const cv::Rect& box, const Intrinsics& K,
                               const BoxSegmentationConfig& config) {
  BoxSegmentationResult r = segment_box(depth, box, K, config);
  if (r.mask_pixels == 0) return cv::Mat();
  return r.mask;
}

}  // namespace pom
