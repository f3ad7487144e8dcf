#include "pom/memory/surface_tracker.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

constexpr double kDeg = M_PI / 180.0;
// Neighbours for a sample's normal: this many pixels either side.
constexpr int kNormalReach = 2;
// A neighbour belongs to the sample's surface if its depth differs by less than this (m + per m).
constexpr float kEdgeGap = 0.02f, kEdgeGapPerM = 0.04f;
// Samples seen this obliquely (|cos| between the ray and the normal) are not used: their
// normals and depths are the noisiest.
constexpr float kMinCosIncidence = 0.15f;
// A voxel pairs once this many samples fell in it; its mean normal must be this long
// (normals that disagree, as on the two faces of a thin board, average towards zero).
constexpr std::uint32_t kMinVoxelCount = 2;
constexpr float kMinNormalLength = 0.5f;
// Running means over at most this many samples, so that a voxel follows a slowly changing scene.
constexpr std::uint32_t kMeanWindow = 20;
constexpr int kKeyBits = 21;
constexpr std::int64_t kKeyOffset = std::int64_t(1) << (kKeyBits - 1);
// Steps below this size end the iterations.
constexpr double kConvergedM = 1e-4, kConvergedRad = 1e-4;

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

void check(bool ok, const char* key, const char* what) {
  if (!ok) throw InputError(std::string("drift_correction.surface.") + key + " must be " + what);
}

Eigen::Matrix3d exp_so3(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

}  // namespace

void SurfaceTrackerConfig::validate() const {
  auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  check(positive(voxel_m) && voxel_m <= 1.0, "voxel_m", "in (0, 1]");
  check(stride_px >= 1 && stride_px <= 64, "stride_px", "in [1, 64]");
  check(map_stride_px >= 1 && map_stride_px <= 64, "map_stride_px", "in [1, 64]");
  check(map_min_move_m >= 0 && map_min_move_m <= 100, "map_min_move_m", "in [0, 100]");
  check(map_min_turn_deg >= 0 && map_min_turn_deg <= 180, "map_min_turn_deg", "in [0, 180]");
  check(positive(min_depth_m), "min_depth_m", "> 0");
  check(positive(max_depth_m) && max_depth_m > min_depth_m, "max_depth_m", "> min_depth_m");
  check(iterations >= 1 && iterations <= 100, "iterations", "in [1, 100]");
  check(positive(min_gate_m), "min_gate_m", "> 0");
  check(positive(gate_m) && gate_m >= min_gate_m && gate_m <= 2.0, "gate_m", "in [min_gate_m, 2]");
  check(positive(max_normal_deg) && max_normal_deg < 90, "max_normal_deg", "in (0, 90)");
  check(positive(huber_m), "huber_m", "> 0");
  check(positive(point_sigma_m), "point_sigma_m", "> 0");
  check(positive(prior_sigma_m), "prior_sigma_m", "> 0");
  check(positive(prior_sigma_deg), "prior_sigma_deg", "> 0");
  check(min_constraint >= 0 && std::isfinite(min_constraint), "min_constraint", ">= 0");
  check(max_movable_m >= 0 && std::isfinite(max_movable_m), "max_movable_m", ">= 0");
  check(min_inliers >= 6, "min_inliers", ">= 6");
  check(min_inlier_fraction >= 0 && min_inlier_fraction <= 1, "min_inlier_fraction", "in [0, 1]");
  check(deadband_m >= 0 && std::isfinite(deadband_m), "deadband_m", ">= 0");
  check(deadband_deg >= 0 && std::isfinite(deadband_deg), "deadband_deg", ">= 0");
  check(max_voxels >= 1, "max_voxels", ">= 1");
}

namespace {
constexpr std::uint64_t kEmpty = ~std::uint64_t(0);  // no voxel key has all 63 bits set
std::size_t slot_of(std::uint64_t key, std::size_t mask) {
  // splitmix64's finaliser: every key bit reaches the low bits the mask keeps.
  key = (key ^ (key >> 30)) * 0xBF58476D1CE4E5B9ull;
  key = (key ^ (key >> 27)) * 0x94D049BB133111EBull;
  return std::size_t(key ^ (key >> 31)) & mask;
}
}  // namespace

const SurfaceTracker::Voxel* SurfaceTracker::VoxelTable::find(std::uint64_t key) const {
  if (slots_.empty()) return nullptr;
  const std::size_t mask = slots_.size() - 1;
  for (std::size_t i = slot_of(key, mask);; i = (i + 1) & mask) {
    if (slots_[i].key == key) return &slots_[i].voxel;
    if (slots_[i].key == kEmpty) return nullptr;
  }
}

SurfaceTracker::Voxel* SurfaceTracker::VoxelTable::find_or_add(std::uint64_t key,
                                                               std::size_t limit) {
  if (2 * (size_ + 1) > slots_.size()) grow();
  const std::size_t mask = slots_.size() - 1;
  for (std::size_t i = slot_of(key, mask);; i = (i + 1) & mask) {
    Slot& s = slots_[i];
    if (s.key == key) return &s.voxel;
    if (s.key == kEmpty) {
      if (size_ >= limit) return nullptr;
      s.key = key;
      ++size_;
      return &s.voxel;
    }
  }
}

void SurfaceTracker::VoxelTable::grow() {
  std::vector<Slot> slots(std::max<std::size_t>(1024, 2 * slots_.size()), Slot{kEmpty, Voxel{}});
  const std::size_t mask = slots.size() - 1;
  for (const Slot& s : slots_) {
    if (s.key == kEmpty) continue;
    std::size_t i = slot_of(s.key, mask);
    while (slots[i].key != kEmpty) i = (i + 1) & mask;
    slots[i] = s;
  }
  slots_.swap(slots);
}

SurfaceTracker::SurfaceTracker(SurfaceTrackerConfig config)
    : config_(config),
      cos_normal_(float(std::cos(config.max_normal_deg * kDeg))),
      inverse_voxel_(float(1.0 / config.voxel_m)) {
  config_.validate();
}

Pose SurfaceTracker::correct(const Pose& pose) const {
  Pose p;
  p.R = correction_.R * pose.R;
  p.t = correction_.R * pose.t + correction_.t;
  return p;
}

void SurfaceTracker::sample(const cv::Mat& depth, const Intrinsics& k,
                            const std::vector<cv::Rect>& movable, int stride,
                            std::vector<Sample>& out) const {
  out.clear();
  if (depth.empty() || depth.type() != CV_32FC1) return;
  const int s = stride, r = kNormalReach;
  const float lo = float(config_.min_depth_m), hi = float(config_.max_depth_m);
  auto valid = [&](float z) { return std::isfinite(z) && z >= lo && z <= hi; };
  auto point = [&](int u, int v, float z) {
    return Eigen::Vector3f(float((u - k.cx) / k.fx) * z, float((v - k.cy) / k.fy) * z, z);
  };
  for (int v = r; v < depth.rows - r; v += s) {
    const float* row = depth.ptr<float>(v);
    for (int u = r; u < depth.cols - r; u += s) {
      const float z = row[u];
      if (!valid(z)) continue;
      const cv::Point px(u, v);
      if (std::any_of(movable.begin(), movable.end(),
                      [&](const cv::Rect& r) { return r.contains(px); })) {
        continue;
      }
      const float zl = row[u - r], zr = row[u + r];
      const float zu = depth.ptr<float>(v - r)[u], zd = depth.ptr<float>(v + r)[u];
      const float gap = kEdgeGap + kEdgeGapPerM * z;
      bool ok = true;
      for (float zn : {zl, zr, zu, zd}) ok = ok && valid(zn) && std::abs(zn - z) < gap;
      if (!ok) continue;
      const Eigen::Vector3f du = point(u + r, v, zr) - point(u - r, v, zl);
      const Eigen::Vector3f dv = point(u, v + r, zd) - point(u, v - r, zu);
      Eigen::Vector3f n = du.cross(dv);
      const float len = n.norm();
      if (!(len > 0)) continue;
      n /= len;
      const Eigen::Vector3f p = point(u, v, z);
      float c = n.dot(p) / p.norm();
      if (c > 0) {  // towards the camera
        n = -n;
        c = -c;
      }
      if (-c < kMinCosIncidence) continue;
      out.push_back({p, n});
    }
  }
}

std::uint64_t SurfaceTracker::key(const Eigen::Vector3f& w) const {
  std::uint64_t k = 0;
  const std::int64_t mask = (std::int64_t(1) << kKeyBits) - 1;
  for (int i = 0; i < 3; ++i) {
    const auto c = std::int64_t(std::floor(w[i] * inverse_voxel_)) + kKeyOffset;
    k = (k << kKeyBits) | std::uint64_t(std::clamp<std::int64_t>(c, 0, mask));
  }
  return k;
}

bool SurfaceTracker::pairs_with(const Voxel& x, const Eigen::Vector3f& w, const Eigen::Vector3f& n,
                                float gate) const {
  if (x.count < kMinVoxelCount) return false;
  const float len = x.normal.norm();
  if (len < kMinNormalLength) return false;
  const Eigen::Vector3f m = x.normal / len;
  if (m.dot(n) < cos_normal_) return false;
  const Eigen::Vector3f d = w - x.point;
  return std::abs(m.dot(d)) <= gate && d.norm() <= gate + float(config_.voxel_m);
}

const SurfaceTracker::Voxel* SurfaceTracker::pair(const Eigen::Vector3f& w,
                                                  const Eigen::Vector3f& n, float gate) const {
  // The voxel of the point, then voxels along its normal on either side, up to the gate.
  const float step = float(config_.voxel_m);
  const int reach = int(std::ceil(gate / step));
  for (int i = 0; i <= 2 * reach; ++i) {
    const int along = (i + 1) / 2 * (i % 2 == 1 ? 1 : -1);
    const Voxel* x = map_.find(key(w + float(along) * step * n));
    if (x && pairs_with(*x, w, n, gate)) return x;
  }
  return nullptr;
}

const SurfaceTracker::Voxel* SurfaceTracker::pair_cached(std::size_t i, const Eigen::Vector3f& w,
                                                         const Eigen::Vector3f& n, float gate) {
  // After the first steps a sample moves by millimetres and stays in its voxel: the pairing of
  // the last step is checked again instead of searched for (a search is a cache miss per probe).
  const std::uint64_t k = key(w);
  Cached& c = cache_[i];
  if (c.key == k) {
    if (!c.voxel) return nullptr;  // the gate only shrinks: no pair then, none now
    if (pairs_with(*c.voxel, w, n, gate)) return c.voxel;
  }
  c.key = k;
  c.voxel = pair(w, n, gate);
  return c.voxel;
}

void SurfaceTracker::integrate(const Pose& pose, const cv::Mat& depth, const Intrinsics& k,
                               const std::vector<cv::Rect>& movable) {
  if (last_added_ && (pose.t - last_added_->t).norm() < config_.map_min_move_m &&
      Eigen::AngleAxisd(pose.R * last_added_->R.transpose()).angle() <
          config_.map_min_turn_deg * kDeg) {
    return;  // before sampling: a frame that adds nothing costs nothing here
  }
  sample(depth, k, movable, config_.map_stride_px, map_samples_);
  if (!map_samples_.empty()) last_added_ = pose;
  const Eigen::Matrix3f R = pose.R.cast<float>();
  const Eigen::Vector3f t = pose.t.cast<float>();
  for (const Sample& s : map_samples_) {
    const Eigen::Vector3f w = R * s.p + t, n = R * s.n;
    Voxel* found = map_.find_or_add(key(w), std::size_t(config_.max_voxels));
    if (!found) {
      ++refused_;
      continue;
    }
    Voxel& x = *found;
    x.count = std::min(x.count + 1, kMeanWindow);
    const float a = 1.0f / float(x.count);
    x.point += a * (w - x.point);
    x.normal += a * (n - x.normal);
  }
}

SurfaceAlignment SurfaceTracker::track(const Pose& pose, const cv::Mat& depth, const Intrinsics& k,
                                       const std::vector<cv::Rect>& movable) {
  sample(depth, k, movable, config_.stride_px, samples_);
  SurfaceAlignment a;
  a.samples = int(samples_.size());
  const Pose predicted = correct(pose);
  if (map_.empty() || samples_.empty()) {
    integrate(predicted, depth, k, movable);
    return a;
  }
  cache_.assign(samples_.size(), Cached{kEmpty, nullptr});
  const double var = config_.point_sigma_m * config_.point_sigma_m;
  const double pt = 1.0 / (config_.prior_sigma_m * config_.prior_sigma_m);
  const double pr = 1.0 / std::pow(config_.prior_sigma_deg * kDeg, 2);
  Mat6 prior = Mat6::Zero();
  prior.diagonal() << pt, pt, pt, pr, pr, pr;
  Pose p = predicted;
  Vec6 total = Vec6::Zero();  // change from the prediction: translation, rotation at the camera
  const double h = config_.huber_m;
  for (int it = 0; it < config_.iterations; ++it) {
    const double f = config_.iterations > 1 ? double(it) / (config_.iterations - 1) : 1.0;
    const float gate = float(config_.gate_m * std::pow(config_.min_gate_m / config_.gate_m, f));
    const Eigen::Matrix3f R = p.R.cast<float>();
    const Eigen::Vector3f t = p.t.cast<float>();
    Mat6 H = Mat6::Zero();
    Vec6 g = Vec6::Zero();
    int pairs = 0;
    for (std::size_t i = 0; i < samples_.size(); ++i) {
      const Sample& s = samples_[i];
      const Eigen::Vector3f w = R * s.p + t, n = R * s.n;
      const Voxel* x = pair_cached(i, w, n, gate);
      if (!x) continue;
      const Eigen::Vector3d m = x->normal.normalized().cast<double>();
      const Eigen::Vector3d d = (w - x->point).cast<double>();
      const double r = m.dot(d);
      Vec6 J;
      J << m, (w - t).cast<double>().cross(m);
      const double wt = (std::abs(r) <= h ? 1.0 : h / std::abs(r)) / var;
      H.noalias() += wt * J * J.transpose();
      g.noalias() += wt * r * J;
      ++pairs;
    }
    a.iterations = it + 1;
    if (pairs < 6) break;
    Vec6 step = -(H + prior).ldlt().solve(g + prior * total);
    if (!step.allFinite()) break;
    // Only the directions the data measure move (degeneracy-aware solution remapping, as in
    // Zhang, Kaess and Singh 2016): the others keep the prediction.
    const Eigen::SelfAdjointEigenSolver<Mat6> eig(H);
    const Eigen::Matrix<double, 6, 1> lambda = eig.eigenvalues();
    Mat6 keep = Mat6::Zero();
    a.degenerate = 0;
    for (int i = 0; i < 6; ++i) {
      if (lambda[i] * var >= config_.min_constraint) {
        keep += eig.eigenvectors().col(i) * eig.eigenvectors().col(i).transpose();
      } else {
        ++a.degenerate;
      }
    }
    step = keep * step;
    const Eigen::Matrix3d dR = exp_so3(step.tail<3>());
    p.R = dR * p.R;
    p.t += step.head<3>();  // rotation about the camera centre: the centre moves by the step only
    total += step;
    if (step.head<3>().norm() < kConvergedM && step.tail<3>().norm() < kConvergedRad) break;
  }
  // Trust the result only if enough of the frame lies on the map's surfaces.
  const Eigen::Matrix3f R = p.R.cast<float>();
  const Eigen::Vector3f t = p.t.cast<float>();
  const float gate = float(config_.min_gate_m);
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    const Sample& s = samples_[i];
    const Eigen::Vector3f w = R * s.p + t;
    const Voxel* x = pair_cached(i, w, R * s.n, gate);
    if (x && std::abs(x->normal.normalized().dot(w - x->point)) < gate) ++a.inliers;
  }
  Pose used = predicted;
  if (p.R.allFinite() && p.t.allFinite() && a.inliers >= config_.min_inliers &&
      a.inliers >= config_.min_inlier_fraction * a.samples) {
    Pose change;
    change.R = p.R * predicted.R.transpose();
    change.t = p.t - change.R * predicted.t;
    a.change_m = (p.t - predicted.t).norm();
    a.change_deg = Eigen::AngleAxisd(change.R).angle() / kDeg;
    if (a.change_m > config_.deadband_m || a.change_deg > config_.deadband_deg) {
      correction_.R = Eigen::Quaterniond(change.R * correction_.R).normalized().toRotationMatrix();
      correction_.t = change.R * correction_.t + change.t;
      used = correct(pose);
      a.used = true;
    }
  }
  integrate(used, depth, k, movable);
  return a;
}

}  // namespace pom
