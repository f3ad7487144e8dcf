#include "pom/memory/drift.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

constexpr double kDeg = M_PI / 180.0;
// Robust reweighting of the anchors: Huber beyond kHuberSigmas anchor sigmas of residual after
// the fit, left out beyond kRejectSigmas (a move or a wrong match the gate did not catch).
constexpr double kHuberSigmas = 2.0, kRejectSigmas = 4.0;
constexpr int kReweightIterations = 4;
constexpr double kLeftOut = 1e-9;

}  // namespace

void DriftConfig::validate() const {
  auto positive = [](double v, const char* key) {
    if (!(v > 0 && std::isfinite(v))) {
      throw InputError(std::string("drift_correction.") + key + " must be > 0");
    }
  };
  auto non_negative = [](double v, const char* key) {
    if (!(v >= 0 && std::isfinite(v))) {
      throw InputError(std::string("drift_correction.") + key + " must be >= 0");
    }
  };
  non_negative(drift_m_per_sqrt_s, "drift_m_per_sqrt_s");
  non_negative(drift_deg_per_sqrt_s, "drift_deg_per_sqrt_s");
  positive(anchor_sigma_m, "anchor_sigma_m");
  positive(max_residual, "max_residual");
  non_negative(restart_sigma_m, "restart_sigma_m");
  non_negative(restart_sigma_deg, "restart_sigma_deg");
  if (method != "surface" && method != "anchors") {
    throw InputError("drift_correction.method must be 'surface' or 'anchors', got '" + method +
                     "'");
  }
  surface.validate();
  if (min_anchors < 1) throw InputError("drift_correction.min_anchors must be >= 1");
  if (anchor_min_observations < 1) {
    throw InputError("drift_correction.anchor_min_observations must be >= 1");
  }
}

Aabb correct_box(const Pose& correction, const Aabb& box) {
  const Eigen::Vector3d half = 0.5 * (box.max - box.min);
  const Eigen::Vector3d c = correction.R * box.center() + correction.t;
  return {c - half, c + half};
}

DriftCorrector::DriftCorrector(DriftConfig config, UpAxis up) : config_(config) {
  axis_ = Eigen::Vector3d::Zero();
  axis_[up.axis] = up.sign;
}

Pose DriftCorrector::correct(const Pose& pose) const {
  Pose p;
  p.R = correction_.R * pose.R;
  p.t = correction_.R * pose.t + correction_.t;
  return p;
}

void DriftCorrector::predict(StampNs stamp, const Pose& pose, bool memory_empty) {
  camera_ = correction_.R * pose.t + correction_.t;
  if (!started_) {
    started_ = true;
    pivot_ = camera_;
    stamp_ = stamp;
    if (!memory_empty) {
      const double m = config_.restart_sigma_m, d = config_.restart_sigma_deg * kDeg;
      P_.diagonal() << m * m, m * m, m * m, d * d;
    }
    return;
  }
  const double dt = std::max(0.0, double(stamp - stamp_) * 1e-9);
  stamp_ = std::max(stamp_, stamp);
  // The pose source drifts about the camera: a heading error e there is, about the pivot, the
  // same heading error and a translation -e axis x (camera - pivot).
  const double q_t = config_.drift_m_per_sqrt_s * config_.drift_m_per_sqrt_s * dt;
  const double q_r = std::pow(config_.drift_deg_per_sqrt_s * kDeg, 2) * dt;
  Eigen::Matrix4d J = Eigen::Matrix4d::Identity();
  J.block<3, 1>(0, 3) = -axis_.cross(camera_ - pivot_);
  Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
  Q.diagonal() << q_t, q_t, q_t, q_r;
  P_ += J * Q * J.transpose();
}

int DriftCorrector::update(const std::vector<DriftAnchor>& anchors) {
  std::vector<const DriftAnchor*> used;
  for (const DriftAnchor& a : anchors) {
    if (a.observed.allFinite() && a.mapped.allFinite() &&
        (a.mapped - a.observed).norm() <= config_.max_residual) {
      used.push_back(&a);
    }
  }
  const int n = int(used.size());
  if (n < config_.min_anchors) return 0;
  // Measurement of anchor i: mapped - observed = dt + dyaw axis x (observed - pivot) + noise.
  constexpr int kRows = 3;
  Eigen::MatrixXd H(kRows * n, 4);
  Eigen::VectorXd z(kRows * n);
  for (int i = 0; i < n; ++i) {
    H.block<3, 3>(kRows * i, 0).setIdentity();
    H.block<3, 1>(kRows * i, 3) = axis_.cross(used[i]->observed - pivot_);
    z.segment<3>(kRows * i) = used[i]->mapped - used[i]->observed;
  }
  const double var = config_.anchor_sigma_m * config_.anchor_sigma_m;
  std::vector<double> w(n, 1.0);
  Eigen::MatrixXd K;
  Eigen::VectorXd R(kRows * n);
  Eigen::Vector4d delta = Eigen::Vector4d::Zero();
  for (int iteration = 0; iteration < kReweightIterations; ++iteration) {
    for (int i = 0; i < n; ++i) R.segment<kRows>(kRows * i).setConstant(var / w[i]);
    Eigen::MatrixXd S = H * P_ * H.transpose();
    S.diagonal() += R;
    K = P_ * H.transpose() * S.ldlt().solve(Eigen::MatrixXd::Identity(kRows * n, kRows * n));
    delta = K * z;
    const Eigen::VectorXd e = z - H * delta;
    for (int i = 0; i < n; ++i) {
      const double r = e.segment<kRows>(kRows * i).norm() / config_.anchor_sigma_m;
      w[i] = r <= kHuberSigmas ? 1.0 : r <= kRejectSigmas ? kHuberSigmas / r : kLeftOut;
    }
  }
  const int kept = int(std::count_if(w.begin(), w.end(), [](double x) { return x > kLeftOut; }));
  if (kept < config_.min_anchors) return 0;
  // Joseph form: stays symmetric and positive.
  const Eigen::Matrix4d IKH = Eigen::Matrix4d::Identity() - K * H;
  P_ = IKH * P_ * IKH.transpose() + K * R.asDiagonal() * K.transpose();
  P_ = 0.5 * (P_ + P_.transpose());
  // Fold the error into the correction: p -> R(dyaw) (p - pivot) + pivot + dt.
  const Eigen::Matrix3d Rd = Eigen::AngleAxisd(delta[3], axis_).toRotationMatrix();
  correction_.t = Rd * (correction_.t - pivot_) + pivot_ + delta.head<3>();
  correction_.R = Eigen::Quaterniond(Rd * correction_.R).normalized().toRotationMatrix();
  return kept;
}

double DriftCorrector::sigma_m() const { return std::sqrt(P_.diagonal().head<3>().maxCoeff()); }
double DriftCorrector::sigma_deg() const { return std::sqrt(P_(3, 3)) / kDeg; }

}  // namespace pom
