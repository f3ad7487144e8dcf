#include "pom/sim/noise.hpp"

#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "pom/sim/rng.hpp"

namespace pom::sim {
namespace {

// Independent streams per kind of noise.
constexpr std::uint64_t kPoseStream = 0x9051, kDepthStream = 0xDE97, kDetStream = 0xDE7C;

Eigen::Matrix3d rotation_rpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

int poisson(Rng& rng, double lambda) {
  if (lambda <= 0) return 0;
  const double L = std::exp(-lambda);
  int k = 0;
  double p = 1.0;
  do {
    ++k;
    p *= rng.uniform();
  } while (p > L && k < 100);
  return k - 1;
}

// Categories a detector plausibly mixes up; anything else becomes a random other category.
const std::map<std::string, std::vector<std::string>>& confusable() {
  static const std::map<std::string, std::vector<std::string>> m = {
      {"mug", {"cup", "jar"}},
      {"cup", {"mug", "yogurt"}},
      {"bowl", {"plate", "cup"}},
      {"plate", {"bowl"}},
      {"bottle", {"vase", "soda_can"}},
      {"vase", {"bottle", "candle"}},
      {"apple", {"orange"}},
      {"orange", {"apple"}},
      {"milk", {"juice"}},
      {"juice", {"milk", "cereal_box"}},
      {"book", {"cereal_box", "tissue_box"}},
      {"cereal_box", {"book", "juice"}},
      {"remote", {"phone"}},
      {"phone", {"remote"}},
      {"laptop", {"keyboard"}},
      {"keyboard", {"laptop"}},
      {"candle", {"cup", "vase"}},
      {"jar", {"mug", "yogurt"}},
      {"table", {"desk", "counter"}},
      {"desk", {"table"}},
      {"counter", {"table", "cabinet"}},
      {"cabinet", {"nightstand", "counter"}},
      {"nightstand", {"cabinet"}},
      {"shelf", {"cabinet"}},
      {"sofa", {"bed", "chair"}},
      {"bed", {"sofa"}},
      {"tv", {"monitor"}},
      {"monitor", {"tv", "laptop"}},
  };
  return m;
}

}  // namespace

const std::vector<std::string>& NoiseConfig::preset_names() {
  static const std::vector<std::string> names = {"none", "realistic", "hard"};
  return names;
}

NoiseConfig NoiseConfig::preset(const std::string& name) {
  NoiseConfig c;
  c.name = name;
  if (name == "none") return c;
  if (name == "realistic") {
    // A good RGB-D SLAM front end and a decent open-vocabulary detector.
    c.pose_jitter_m = 0.003;
    c.pose_jitter_deg = 0.15;
    c.drift_m_per_sqrt_s = 0.01;
    c.drift_yaw_deg_per_sqrt_s = 0.15;
    c.drift_tilt_deg_per_sqrt_s = 0.04;
    c.depth_sigma_m = 0.0;
    c.disparity_sigma_px = 0.04;
    c.disparity_step_px = 0.125;
    c.depth_dropout = 0.005;
    c.depth_hole_blobs = 1;
    c.depth_hole_radius_px = 16;
    c.depth_edge_dropout = 0.5;
    c.max_depth_m = 8.0;
    c.mask_morph_px = 1;
    c.mask_morph_prob = 0.5;
    c.miss_rate = 0.05;
    c.spurious_per_frame = 0.1;
    c.confusion_rate = 0.02;
    c.score_min = 0.6;
    return c;
  }
  if (name == "hard") {
    // Visual odometry without loop closure, a noisy sensor and a weak detector.
    c.pose_jitter_m = 0.008;
    c.pose_jitter_deg = 0.5;
    c.drift_m_per_sqrt_s = 0.03;
    c.drift_yaw_deg_per_sqrt_s = 0.5;
    c.drift_tilt_deg_per_sqrt_s = 0.15;
    c.depth_sigma_m = 0.001;
    c.disparity_sigma_px = 0.12;
    c.disparity_step_px = 0.125;
    c.depth_dropout = 0.03;
    c.depth_hole_blobs = 4;
    c.depth_hole_radius_px = 30;
    c.depth_edge_dropout = 0.9;
    c.max_depth_m = 6.0;
    c.mask_morph_px = 3;
    c.mask_morph_prob = 0.8;
    c.miss_rate = 0.15;
    c.spurious_per_frame = 0.4;
    c.confusion_rate = 0.08;
    c.score_min = 0.3;
    return c;
  }
  throw std::invalid_argument("unknown noise preset '" + name + "' (known: none, realistic, hard)");
}

NoiseModel::NoiseModel(const NoiseConfig& config, std::uint64_t seed, double hz)
    : config_(config), seed_(hash_seed(seed, hash_name(config.name))), hz_(hz) {}

Pose NoiseModel::next_pose(const Pose& true_pose) {
  const std::int64_t f = pose_frame_++;
  if (config_.name == "none") return true_pose;
  Rng rng(hash_seed(seed_, std::uint64_t(f), kPoseStream));
  const double deg = M_PI / 180.0;
  if (f == 0) {
    origin_ = true_pose.t;
  } else {
    const double sq = std::sqrt(1.0 / hz_);
    drift_t_.x() += rng.normal(0, config_.drift_m_per_sqrt_s * sq);
    drift_t_.y() += rng.normal(0, config_.drift_m_per_sqrt_s * sq);
    drift_t_.z() += rng.normal(0, 0.3 * config_.drift_m_per_sqrt_s * sq);
    drift_r_.x() += rng.normal(0, config_.drift_tilt_deg_per_sqrt_s * deg * sq);
    drift_r_.y() += rng.normal(0, config_.drift_tilt_deg_per_sqrt_s * deg * sq);
    drift_r_.z() += rng.normal(0, config_.drift_yaw_deg_per_sqrt_s * deg * sq);
  }
  // The drift turns the estimated world about the start point; the jitter is per frame.
  const Eigen::Matrix3d Rd = rotation_rpy(drift_r_.x(), drift_r_.y(), drift_r_.z());
  const double jr = config_.pose_jitter_deg * deg;
  const Eigen::Matrix3d Rj = rotation_rpy(rng.normal(0, jr), rng.normal(0, jr), rng.normal(0, jr));
  const Eigen::Vector3d tj(rng.normal(0, config_.pose_jitter_m),
                           rng.normal(0, config_.pose_jitter_m),
                           rng.normal(0, config_.pose_jitter_m));
  Pose p;
  p.R = Rd * true_pose.R * Rj;
  const Eigen::Quaterniond q(p.R);
  p.R = q.normalized().toRotationMatrix();
  p.t = origin_ + Rd * (true_pose.t - origin_) + drift_t_ + tj;
  return p;
}

void NoiseModel::corrupt_depth(std::int64_t frame, cv::Mat& depth) const {
  if (config_.name == "none") return;
  Rng rng(hash_seed(seed_, std::uint64_t(frame), kDepthStream));
  const int W = depth.cols, H = depth.rows;
  const double px_scale = W / 640.0;
  // Depth edges first (on the clean image): structured light loses them.
  cv::Mat edge = cv::Mat::zeros(H, W, CV_8UC1);
  if (config_.depth_edge_dropout > 0) {
    for (int v = 0; v + 1 < H; ++v) {
      const float* r0 = depth.ptr<float>(v);
      const float* r1 = depth.ptr<float>(v + 1);
      std::uint8_t* e = edge.ptr<std::uint8_t>(v);
      for (int u = 0; u + 1 < W; ++u) {
        if (std::abs(r0[u] - r0[u + 1]) > 0.1f || std::abs(r0[u] - r1[u]) > 0.1f) e[u] = 1;
      }
    }
  }
  for (int v = 0; v < H; ++v) {
    float* row = depth.ptr<float>(v);
    const std::uint8_t* e = edge.ptr<std::uint8_t>(v);
    for (int u = 0; u < W; ++u) {
      float& z = row[u];
      if (!(z > 0)) continue;
      const double fb = config_.focal_baseline_px_m;
      double d = fb / double(z) + config_.disparity_sigma_px * rng.normal();
      if (config_.disparity_step_px > 0)
        d = std::round(d / config_.disparity_step_px) * config_.disparity_step_px;
      double zn = d > 1e-6 ? fb / d : 0.0;
      if (zn > 0 && config_.depth_sigma_m > 0) zn += config_.depth_sigma_m * rng.normal();
      z = float(std::max(0.0, zn));
      const double u01 = rng.uniform();
      if (u01 < config_.depth_dropout || (e[u] && u01 < config_.depth_edge_dropout) ||
          (config_.max_depth_m > 0 && z > config_.max_depth_m)) {
        z = 0.0f;
      }
    }
  }
  const int blobs = config_.depth_hole_blobs > 0 ? rng.integer(0, 2 * config_.depth_hole_blobs) : 0;
  for (int i = 0; i < blobs; ++i) {
    const double rmax = std::max(1.0, config_.depth_hole_radius_px * px_scale);
    const cv::Point c(rng.integer(0, W - 1), rng.integer(0, H - 1));
    const cv::Size axes(std::max(1, int(rng.uniform(0.3, 1.0) * rmax)),
                        std::max(1, int(rng.uniform(0.3, 1.0) * rmax)));
    cv::ellipse(depth, c, axes, rng.uniform(0, 180), 0, 360, cv::Scalar(0), cv::FILLED);
  }
}

void NoiseModel::corrupt_detections(std::int64_t frame, const cv::Size& image,
                                    std::vector<Detection>& detections, std::vector<int>& ids,
                                    const std::vector<std::string>& categories) const {
  if (config_.name == "none") return;
  Rng rng(hash_seed(seed_, std::uint64_t(frame), kDetStream));
  std::vector<Detection> out;
  std::vector<int> out_ids;
  const int W = image.width;
  for (std::size_t i = 0; i < detections.size(); ++i) {
    Detection d = detections[i];
    // Draw every number for every detection so one choice does not shift the others.
    const bool miss = rng.chance(config_.miss_rate);
    const bool confuse = rng.chance(config_.confusion_rate);
    const double pick = rng.uniform();
    const bool morph = rng.chance(config_.mask_morph_prob);
    const bool dilate = rng.chance(0.5);
    const int max_k = std::max(1, int(std::lround(config_.mask_morph_px * W / 640.0)));
    const int k = rng.integer(1, max_k);
    const double score = rng.uniform(config_.score_min, 1.0);
    if (miss) continue;
    if (confuse && !categories.empty()) {
      const auto it = confusable().find(d.category);
      if (it != confusable().end()) {
        d.category =
            it->second[std::min(it->second.size() - 1, std::size_t(pick * it->second.size()))];
      } else {
        std::string c =
            categories[std::min(categories.size() - 1, std::size_t(pick * categories.size()))];
        if (c == d.category)
          c = categories[(std::size_t(pick * categories.size()) + 1) % categories.size()];
        d.category = c;
      }
    }
    if (morph && config_.mask_morph_px > 0 && !d.mask.empty()) {
      const cv::Mat kernel =
          cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * k + 1, 2 * k + 1));
      cv::Mat m;
      if (dilate) {
        cv::dilate(d.mask, m, kernel);
      } else {
        cv::erode(d.mask, m, kernel);
      }
      if (cv::countNonZero(m) == 0) continue;  // eroded away: a miss
      d.mask = m;
      d.box = cv::boundingRect(m);
    }
    d.score = score;
    out.push_back(std::move(d));
    out_ids.push_back(ids[i]);
  }
  const int spurious = poisson(rng, config_.spurious_per_frame);
  if (spurious > 0 && !categories.empty()) {
    const cv::Size size = image;
    for (int i = 0; i < spurious; ++i) {
      Detection d;
      const int w = std::max(4, int(rng.uniform(0.04, 0.25) * size.width));
      const int h = std::max(4, int(rng.uniform(0.04, 0.25) * size.width));
      const int x = rng.integer(0, std::max(0, size.width - w - 1));
      const int y = rng.integer(0, std::max(0, size.height - h - 1));
      d.mask = cv::Mat::zeros(size, CV_8UC1);
      cv::ellipse(d.mask, cv::Point(x + w / 2, y + h / 2),
                  cv::Size(std::max(1, w / 2), std::max(1, h / 2)), 0, 0, 360, cv::Scalar(255),
                  cv::FILLED);
      d.box = cv::boundingRect(d.mask);
      d.category = categories[rng.index(categories)];
      d.score = rng.uniform(0.3, 0.8);
      out.push_back(std::move(d));
      out_ids.push_back(0);
    }
  }
  detections = std::move(out);
  ids = std::move(out_ids);
}

}  // namespace pom::sim
