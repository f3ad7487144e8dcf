// One of the two translation units that include PCL (with outlier_filter.cpp).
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

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <unordered_map>
#include <vector>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

enum SampleState : std::uint8_t { kActive = 0, kAside = 1, kRemoved = 2 };

[[noreturn]] void bad_field(const char* field, double v, const char* rule) {
  throw InputError(std::string("box segmentation config: ") + field + " = " + std::to_string(v) +
                   " " + rule);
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
}

BoxSegmentationResult segment_box(const cv::Mat& depth, const cv::Rect& box, const Intrinsics& K,
                                  const BoxSegmentationConfig& config) {
  // RANSAC reports degenerate samples ("too similar or collinear") on stderr and simply draws
  // again; on clean or quantised depth that is every frame. Failures reach us as results.
  static const bool quiet = [] {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    return true;
  }();
  (void)quiet;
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
  const cv::Rect roi = box & cv::Rect(0, 0, depth.cols, depth.rows);
  if (roi.area() <= 0) return res;

  const int s = config.pixel_stride;
  const int gw = (roi.width + s - 1) / s, gh = (roi.height + s - 1) / s;
  const float zmin = float(config.min_depth), zmax = float(config.max_depth);
  auto valid = [&](float z) { return z >= zmin && z <= zmax; };  // false for NaN

  // 1. Samples on the stride grid; grid cell → point index (or -1).
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  std::vector<int> grid(std::size_t(gw) * gh, -1);
  std::vector<cv::Point> pixel_of;  // point index → pixel
  for (int gy = 0; gy < gh; ++gy) {
    const int v = roi.y + gy * s;
    const float* row = depth.ptr<float>(v);
    for (int gx = 0; gx < gw; ++gx) {
      const int u = roi.x + gx * s;
      const float z = row[u];
      if (!valid(z)) continue;
      const Eigen::Vector3d p = back_project(K, u, v, z);
      grid[std::size_t(gy) * gw + gx] = int(cloud->size());
      cloud->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
      pixel_of.emplace_back(u, v);
    }
  }
  const int n = int(cloud->size());
  res.sampled_points = n;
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
        std::max(double(config.min_cluster_points), config.min_plane_fraction * active->size());
    if (double(active->size()) < min_inliers || active->size() < 3) break;
    seg.setIndices(active);
    pcl::PointIndices inliers;
    pcl::ModelCoefficients coeff;
    seg.segment(inliers, coeff);
    if (double(inliers.indices.size()) < min_inliers || coeff.values.size() != 4) break;
    Eigen::Vector4d plane(coeff.values[0], coeff.values[1], coeff.values[2], coeff.values[3]);
    const double norm = plane.head<3>().norm();
    if (!(norm > 0)) break;
    plane /= norm;
    // The camera centre is the origin: its signed distance is plane[3].
    const double camera_side = plane[3] >= 0 ? 1.0 : -1.0;
    std::vector<std::uint8_t> is_inlier(std::size_t(n), 0);
    for (const auto i : inliers.indices) is_inlier[std::size_t(i)] = 1;
    int near_side = 0, far_side = 0;
    for (int i = 0; i < n; ++i) {
      if (is_inlier[std::size_t(i)] || state[std::size_t(i)] == kRemoved) continue;
      const auto& q = (*cloud)[std::size_t(i)];
      const double d = (plane[0] * q.x + plane[1] * q.y + plane[2] * q.z + plane[3]) * camera_side;
      if (d > config.plane_distance) ++near_side;
      if (d < -config.plane_distance) ++far_side;
    }
    const bool support = std::abs(plane[3]) > config.plane_distance &&
                         double(near_side) >= config.support_side_fraction * (near_side + far_side);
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
  std::vector<std::vector<int>> clusters;  // sample indices, largest first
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
  res.clusters = int(clusters.size());
  if (clusters.empty()) return res;

  // 4. The cluster the box is about: count × exp(−d / half-diagonal).
  const double bcx = box.x + 0.5 * box.width, bcy = box.y + 0.5 * box.height;
  const double half_diag = std::max(1.0, 0.5 * std::hypot(box.width, box.height));
  std::size_t best = 0;
  double best_score = -1;
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    double su = 0, sv = 0;
    for (const auto i : clusters[c]) {
      su += pixel_of[std::size_t(i)].x;
      sv += pixel_of[std::size_t(i)].y;
    }
    const double m = double(clusters[c].size());
    const double d = std::hypot(su / m - bcx, sv / m - bcy);
    const double score = m * std::exp(-d / half_diag);
    if (score > best_score) {  // ties keep the earlier (larger) cluster
      best_score = score;
      best = c;
    }
  }
  std::vector<std::uint8_t> chosen(std::size_t(n), 0);
  for (const auto i : clusters[best]) chosen[std::size_t(i)] = 1;
  res.chosen_points = int(clusters[best].size());

  // 5. Full-resolution mask: each valid pixel takes the label of its nearest cell-corner sample
  // (in 3D, within cluster_tolerance).
  res.mask = cv::Mat::zeros(depth.size(), CV_8UC1);
  const double tol2 = config.cluster_tolerance * config.cluster_tolerance;
  for (int v = roi.y; v < roi.y + roi.height; ++v) {
    const float* drow = depth.ptr<float>(v);
    std::uint8_t* mrow = res.mask.ptr<std::uint8_t>(v);
    const int gy0 = (v - roi.y) / s;
    const bool on_row = (v - roi.y) % s == 0;
    for (int u = roi.x; u < roi.x + roi.width; ++u) {
      const float z = drow[u];
      if (!valid(z)) continue;
      const int gx0 = (u - roi.x) / s;
      const bool on_col = (u - roi.x) % s == 0;
      if (on_row && on_col) {
        const int i = grid[std::size_t(gy0) * gw + gx0];
        if (i >= 0 && chosen[std::size_t(i)]) mrow[u] = 255;
        continue;
      }
      const Eigen::Vector3d p = back_project(K, u, v, z);
      double best_d2 = tol2;
      int label = 0;
      for (int dy = 0; dy <= (on_row ? 0 : 1); ++dy) {
        const int gy = gy0 + dy;
        if (gy >= gh) continue;
        for (int dx = 0; dx <= (on_col ? 0 : 1); ++dx) {
          const int gx = gx0 + dx;
          if (gx >= gw) continue;
          const int i = grid[std::size_t(gy) * gw + gx];
          if (i < 0) continue;
          const auto& q = (*cloud)[std::size_t(i)];
          const double d2 = (p - Eigen::Vector3d(q.x, q.y, q.z)).squaredNorm();
          if (d2 <= best_d2) {
            best_d2 = d2;
            label = chosen[std::size_t(i)];
          }
        }
      }
      if (label) mrow[u] = 255;
    }
  }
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
