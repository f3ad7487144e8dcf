#include "pom/memory/geometry_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "depth_clusters.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/up_axis.hpp"

namespace pom {
namespace {

[[noreturn]] void bad_field(const char* field, double v, const char* rule) {
  throw InputError(std::string("detector.geometry: ") + field + " = " + std::to_string(v) + " " +
                   rule);
}

}  // namespace

void GeometryDetectorConfig::validate() const {
  segmentation.validate();
  if (!(max_range > 0) || !std::isfinite(max_range))
    bad_field("max_range", max_range, "must be > 0");
  if (!(min_size >= 0) || !std::isfinite(min_size)) bad_field("min_size", min_size, "must be >= 0");
  if (!(max_size > min_size) || !std::isfinite(max_size)) {
    bad_field("max_size", max_size, "must be > min_size");
  }
  if (min_mask_pixels < 1) bad_field("min_mask_pixels", min_mask_pixels, "must be >= 1");
  if (!(min_fill >= 0 && min_fill <= 1)) bad_field("min_fill", min_fill, "must be in [0, 1]");
  if (category.empty()) throw InputError("detector.geometry: category must not be empty");
  if (up_axis != "none") {
    try {
      UpAxis::parse(up_axis);
    } catch (const InputError& e) {
      throw InputError(std::string("detector.geometry: up_axis: ") + e.what());
    }
  }
}

std::vector<Detection> detect_geometry(const FrameInput& frame,
                                       const GeometryDetectorConfig& config,
                                       GeometryDetectionStats* stats) {
  std::optional<Eigen::Vector3d> up;
  if (config.up_axis != "none") {
    const UpAxis axis = UpAxis::parse(config.up_axis);
    Eigen::Vector3d w = Eigen::Vector3d::Zero();
    w[axis.axis] = axis.sign;
    up = frame.pose.R.transpose() * w;
  }
  return detect_geometry(frame.depth, frame.intrinsics, config, up, stats);
}

std::vector<Detection> detect_geometry(const cv::Mat& depth, const Intrinsics& K,
                                       const GeometryDetectorConfig& config,
                                       const std::optional<Eigen::Vector3d>& up,
                                       GeometryDetectionStats* stats) {
  config.validate();
  if (depth.empty() || depth.type() != CV_32FC1) {
    throw InputError("geometry detector: depth must be a non-empty CV_32FC1 image in metres");
  }
  if (depth.cols != K.width || depth.rows != K.height) {
    throw InputError("geometry detector: depth is " + std::to_string(depth.cols) + "x" +
                     std::to_string(depth.rows) + ", intrinsics say " + std::to_string(K.width) +
                     "x" + std::to_string(K.height));
  }
  GeometryDetectionStats st;
  const BoxSegmentationConfig& seg = config.segmentation;
  const detail::DepthClusters c = detail::cluster_depth(
      depth, cv::Rect(0, 0, depth.cols, depth.rows), K, seg, up ? &*up : nullptr);
  st.samples = int(c.points.size());
  st.support_planes = c.support_planes_removed;
  st.clusters = int(c.clusters.size());

  // 4a. The 3D gates, on the samples.
  std::vector<std::uint16_t> label(c.points.size(), 0);
  std::vector<int> kept;         // cluster index of each label - 1
  std::vector<cv::Rect> around;  // the kept clusters' samples, one stride cell wider
  std::vector<float> z;
  for (std::size_t k = 0; k < c.clusters.size() && kept.size() < 65535; ++k) {
    const std::vector<int>& members = c.clusters[k];
    z.clear();
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9f), hi = -lo;
    for (const int i : members) {
      const Eigen::Vector3f& p = c.points[std::size_t(i)];
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      z.push_back(p.z());
    }
    std::nth_element(z.begin(), z.begin() + std::ptrdiff_t(z.size() / 2), z.end());
    const double extent = double((hi - lo).maxCoeff());
    if (z[z.size() / 2] > config.max_range) {
      ++st.too_far;
    } else if (extent < config.min_size) {
      ++st.too_small;
    } else if (extent > config.max_size) {
      ++st.too_large;
    } else {
      kept.push_back(int(k));
      cv::Rect r;
      for (const int i : members) {
        label[std::size_t(i)] = std::uint16_t(kept.size());
        r |= cv::Rect(c.pixel_of[std::size_t(i)], cv::Size(1, 1));
      }
      const int s = c.stride;
      around.push_back(cv::Rect(r.x - s, r.y - s, r.width + 2 * s, r.height + 2 * s));
    }
  }
  std::vector<Detection> out;
  if (kept.empty()) {
    if (stats) *stats = st;
    return out;
  }

  // 4b. Masks (rule 5) and boxes.
  // Pixels far from every kept cluster would take no label: only their surroundings are read.
  const cv::Mat labels = detail::label_pixels(c, label, depth, K, seg, &around);
  struct Bounds {
    int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1, pixels = 0;
  };
  std::vector<Bounds> bounds(kept.size() + 1);
  for (int v = 0; v < labels.rows; ++v) {
    const std::uint16_t* row = labels.ptr<std::uint16_t>(v);
    for (int u = 0; u < labels.cols; ++u) {
      if (!row[u]) continue;
      Bounds& b = bounds[row[u]];
      b.x0 = std::min(b.x0, u);
      b.x1 = std::max(b.x1, u);
      b.y0 = std::min(b.y0, v);
      b.y1 = std::max(b.y1, v);
      ++b.pixels;
    }
  }
  for (std::size_t l = 1; l < bounds.size(); ++l) {
    const Bounds& b = bounds[l];
    const double fill = double(b.pixels) / double((b.x1 - b.x0 + 1) * (b.y1 - b.y0 + 1));
    if (b.pixels < config.min_mask_pixels || fill < config.min_fill) {
      ++st.too_few_pixels;
      continue;
    }
    Detection d;
    d.category = config.category;
    d.box = cv::Rect(b.x0, b.y0, b.x1 - b.x0 + 1, b.y1 - b.y0 + 1);
    d.mask = labels(d.box) == int(l);  // box-sized, 255 = object
    d.score = double(b.pixels) / double(d.box.area());
    out.push_back(std::move(d));
  }
  if (stats) *stats = st;
  return out;
}

}  // namespace pom
