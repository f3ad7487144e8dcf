#include "pom/sim/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <stdexcept>

#include "pom/memory/camera.hpp"

namespace pom::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

double wrap(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a < -M_PI) a += 2 * M_PI;
  return a;
}

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// A polyline parametrised by arc length.
class Polyline {
 public:
  explicit Polyline(std::vector<Vector2d> pts) : p_(std::move(pts)) {
    s_.assign(p_.size(), 0.0);
    for (std::size_t i = 1; i < p_.size(); ++i) s_[i] = s_[i - 1] + (p_[i] - p_[i - 1]).norm();
  }
  double length() const { return s_.empty() ? 0.0 : s_.back(); }
  Vector2d at(double s) const {
    if (p_.size() == 1 || s <= 0) return p_.front();
    if (s >= length()) return p_.back();
    const auto it = std::upper_bound(s_.begin(), s_.end(), s);
    const std::size_t i = std::size_t(it - s_.begin());
    const double seg = s_[i] - s_[i - 1];
    const double a = seg > 0 ? (s - s_[i - 1]) / seg : 0.0;
    return (1 - a) * p_[i - 1] + a * p_[i];
  }

 private:
  std::vector<Vector2d> p_;
  std::vector<double> s_;
};

}  // namespace

Pose pose_from_angles(const Eigen::Vector3d& eye, double yaw, double pitch) {
  const Vector3d f(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                   std::sin(pitch));
  return look_at(eye, eye + f, Vector3d::UnitZ());
}

// ---------------------------------------------------------------------------------------------
NavGrid::NavGrid(const Apartment& apt, double cell, double radius) : cell_(cell) {
  origin_ = apt.bounds.min.head<2>();
  const Vector2d ext = apt.bounds.max.head<2>() - origin_;
  nx_ = int(std::ceil(ext.x() / cell_));
  ny_ = int(std::ceil(ext.y() / cell_));
  free_.assign(std::size_t(nx_) * ny_, 0);
  // Free: inside a room or a doorway, and not within `radius` of a wall or of furniture.
  for (int iy = 0; iy < ny_; ++iy) {
    for (int ix = 0; ix < nx_; ++ix) {
      const Vector2d c = centre(ix, iy);
      bool inside = apt.room_at(c) >= 0;
      for (const Doorway& d : apt.doorways) {
        const Vector2d q = (c - d.centre).cwiseAbs();
        const Vector2d half =
            d.wall_axis == 0 ? Vector2d(0.2, d.width / 2) : Vector2d(d.width / 2, 0.2);
        if (q.x() <= half.x() && q.y() <= half.y()) inside = true;
      }
      free_[index(ix, iy)] = inside;
    }
  }
  std::vector<Aabb> blocks = apt.walls;
  for (const SimObject& o : apt.objects) {
    if (o.kind == ObjectKind::kPickable) continue;
    blocks.push_back(object_box(o, Vector3d::Zero(), 0.0));
  }
  for (const Aabb& b : blocks) {
    const Vector2d lo = b.min.head<2>().array() - radius, hi = b.max.head<2>().array() + radius;
    const int x0 = std::max(0, int(std::floor((lo.x() - origin_.x()) / cell_)));
    const int x1 = std::min(nx_ - 1, int(std::ceil((hi.x() - origin_.x()) / cell_)));
    const int y0 = std::max(0, int(std::floor((lo.y() - origin_.y()) / cell_)));
    const int y1 = std::min(ny_ - 1, int(std::ceil((hi.y() - origin_.y()) / cell_)));
    for (int iy = y0; iy <= y1; ++iy) {
      for (int ix = x0; ix <= x1; ++ix) {
        const Vector2d c = centre(ix, iy);
        // Distance from the cell centre to the footprint rectangle.
        const double dx = std::max({b.min.x() - c.x(), 0.0, c.x() - b.max.x()});
        const double dy = std::max({b.min.y() - c.y(), 0.0, c.y() - b.max.y()});
        if (dx * dx + dy * dy < radius * radius) free_[index(ix, iy)] = 0;
      }
    }
  }
  // Connected regions (4-connected), for reachability queries.
  label_.assign(free_.size(), -1);
  std::vector<int> queue;
  for (int start = 0; start < int(free_.size()); ++start) {
    if (!free_[start] || label_[start] >= 0) continue;
    const int lab = int(label_size_.size());
    label_size_.push_back(0);
    queue.assign(1, start);
    label_[start] = lab;
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const int k = queue[q];
      ++label_size_[lab];
      const int x = k % nx_, y = k / nx_;
      const int nb[4][2] = {{x + 1, y}, {x - 1, y}, {x, y + 1}, {x, y - 1}};
      for (const auto& c : nb) {
        if (!cell_free(c[0], c[1]) || label_[index(c[0], c[1])] >= 0) continue;
        label_[index(c[0], c[1])] = lab;
        queue.push_back(index(c[0], c[1]));
      }
    }
  }
}

int NavGrid::component(const Eigen::Vector2d& p) const {
  const int ix = int(std::floor((p.x() - origin_.x()) / cell_));
  const int iy = int(std::floor((p.y() - origin_.y()) / cell_));
  return cell_free(ix, iy) ? label_[index(ix, iy)] : -1;
}

double NavGrid::largest_component_share() const {
  int total = 0, best = 0;
  for (int n : label_size_) {
    total += n;
    best = std::max(best, n);
  }
  return total ? double(best) / total : 0.0;
}

bool NavGrid::free(const Eigen::Vector2d& p) const {
  const int ix = int(std::floor((p.x() - origin_.x()) / cell_));
  const int iy = int(std::floor((p.y() - origin_.y()) / cell_));
  return cell_free(ix, iy);
}

std::optional<Eigen::Vector2d> NavGrid::nearest_free(const Eigen::Vector2d& p) const {
  const int ix = int(std::floor((p.x() - origin_.x()) / cell_));
  const int iy = int(std::floor((p.y() - origin_.y()) / cell_));
  const int max_r = int(std::ceil(1.5 / cell_));
  std::optional<Vector2d> best;
  double best_d = std::numeric_limits<double>::infinity();
  for (int r = 0; r <= max_r; ++r) {
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx) {
        if (std::max(std::abs(dx), std::abs(dy)) != r || !cell_free(ix + dx, iy + dy)) continue;
        const Vector2d c = centre(ix + dx, iy + dy);
        const double d = (c - p).squaredNorm();
        if (d < best_d) {
          best_d = d;
          best = c;
        }
      }
    }
    if (best) return best;
  }
  return std::nullopt;
}

bool NavGrid::line_free(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
  const double len = (b - a).norm();
  const int n = std::max(1, int(std::ceil(len / (cell_ * 0.5))));
  for (int i = 0; i <= n; ++i) {
    if (!free(a + (b - a) * (double(i) / n))) return false;
  }
  return true;
}

std::vector<Eigen::Vector2d> NavGrid::plan(const Eigen::Vector2d& from,
                                           const Eigen::Vector2d& to) const {
  const auto cell_of = [&](const Vector2d& p) {
    return std::pair<int, int>{int(std::floor((p.x() - origin_.x()) / cell_)),
                               int(std::floor((p.y() - origin_.y()) / cell_))};
  };
  auto [sx, sy] = cell_of(from);
  auto [gx, gy] = cell_of(to);
  if (!cell_free(sx, sy) || !cell_free(gx, gy)) return {};
  const int n = nx_ * ny_;
  std::vector<double> g(n, std::numeric_limits<double>::infinity());
  std::vector<int> parent(n, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  const int start = index(sx, sy), goal = index(gx, gy);
  g[start] = 0;
  open.push({0, start});
  auto h = [gx = gx, gy = gy](int ix, int iy) { return std::hypot(ix - gx, iy - gy); };
  while (!open.empty()) {
    const auto [f, cur] = open.top();
    open.pop();
    if (cur == goal) break;
    const int cx = cur % nx_, cy = cur / nx_;
    if (f > g[cur] + h(cx, cy) + 1e-9) continue;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const int x = cx + dx, y = cy + dy;
        if (!cell_free(x, y)) continue;
        if (dx && dy && (!cell_free(cx + dx, cy) || !cell_free(cx, cy + dy))) continue;
        const double ng = g[cur] + ((dx && dy) ? M_SQRT2 : 1.0);
        const int k = index(x, y);
        if (ng < g[k] - 1e-12) {
          g[k] = ng;
          parent[k] = cur;
          open.push({ng + h(x, y), k});
        }
      }
    }
  }
  if (parent[goal] < 0 && goal != start) return {};
  std::vector<Vector2d> cells;
  for (int k = goal; k >= 0; k = parent[k]) {
    cells.push_back(centre(k % nx_, k / nx_));
    if (k == start) break;
  }
  std::reverse(cells.begin(), cells.end());
  cells.front() = from;
  cells.back() = to;
  // Shortcut: from each kept point jump to the farthest point in straight sight.
  std::vector<Vector2d> out = {cells.front()};
  std::size_t i = 0;
  while (i + 1 < cells.size()) {
    std::size_t j = cells.size() - 1;
    while (j > i + 1 && !line_free(cells[i], cells[j])) --j;
    out.push_back(cells[j]);
    i = j;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
CameraPath::CameraPath(const Apartment& apt, const NavGrid& nav, const CameraPathConfig& config)
    : apt_(apt), nav_(nav), config_(config) {}

void CameraPath::look_angles(const Eigen::Vector3d& p, double& yaw, double& pitch) const {
  const Vector3d eye(pos_.x(), pos_.y(), config_.eye_height);
  const Vector3d d = p - eye;
  yaw = std::atan2(d.y(), d.x());
  pitch = std::atan2(d.z(), d.head<2>().norm());
}

void CameraPath::emit(Activity a, int target, double bob) {
  CameraSample s;
  s.pose = pose_from_angles(Vector3d(pos_.x(), pos_.y(), config_.eye_height + bob), yaw_, pitch_);
  s.activity = a;
  s.target = target;
  s.room = apt_.room_at(pos_);
  if (s.room < 0 && !samples_.empty()) s.room = samples_.back().room;  // in a doorway
  samples_.push_back(s);
}

void CameraPath::start(const Eigen::Vector2d& position, const Eigen::Vector3d& look_target) {
  pos_ = position;
  look_angles(look_target, yaw_, pitch_);
  gaze_ = look_target;
}

void CameraPath::turn_to(const Eigen::Vector3d& p, double seconds, int target) {
  double ty, tp;
  look_angles(p, ty, tp);
  const double dy = wrap(ty - yaw_), dp = tp - pitch_;
  // Average turning rate in place; the smoothstep peaks at 1.5 times that.
  const double rate = config_.turn_in_place_deg * M_PI / 180.0;
  const double duration = std::max({seconds, std::abs(dy) / rate, std::abs(dp) / rate});
  const int n = std::max(1, int(std::ceil(duration * config_.hz)));
  const double y0 = yaw_, p0 = pitch_;
  for (int k = 1; k <= n; ++k) {
    const double s = smoothstep(double(k) / n);
    yaw_ = wrap(y0 + dy * s);
    pitch_ = p0 + dp * s;
    emit(target ? Activity::kLook : Activity::kTurn, target);
  }
  gaze_ = p;
}

void CameraPath::hold(int frames, int target) {
  const double y0 = yaw_, p0 = pitch_;
  const double amp_y = 0.8 * M_PI / 180.0, amp_p = 0.5 * M_PI / 180.0;
  for (int k = 1; k <= frames; ++k) {
    const double t = double(k) / config_.hz;
    const double ramp = std::min(1.0, k / 10.0);
    yaw_ = wrap(y0 + ramp * amp_y * std::sin(2 * M_PI * 0.23 * t));
    pitch_ = p0 + ramp * amp_p * std::sin(2 * M_PI * 0.31 * t);
    emit(Activity::kLook, target);
  }
  yaw_ = y0;
  pitch_ = p0;
}

void CameraPath::pan(const Eigen::Vector3d& b, double seconds, int target) {
  const Vector3d a = gaze_;
  const int n = std::max(1, int(std::ceil(seconds * config_.hz)));
  for (int k = 1; k <= n; ++k) {
    const Vector3d g = a + (b - a) * smoothstep(double(k) / n);
    look_angles(g, yaw_, pitch_);
    emit(Activity::kLook, target);
  }
  gaze_ = b;
}

void CameraPath::look_around(double seconds, double turns) {
  const int n = std::max(1, int(std::ceil(seconds * config_.hz)));
  const double y0 = yaw_, p0 = pitch_, p1 = -18.0 * M_PI / 180.0;
  for (int k = 1; k <= n; ++k) {
    const double s = smoothstep(double(k) / n);
    yaw_ = wrap(y0 + 2 * M_PI * turns * s);
    // Down to p1 during the first fifth, back up during the last fifth.
    const double u = double(k) / n;
    pitch_ = p0 + (p1 - p0) * smoothstep(std::min(u, 1 - u) * 5.0);
    emit(Activity::kLookAround, 0);
  }
  gaze_ = Vector3d(pos_.x() + 2 * std::cos(yaw_), pos_.y() + 2 * std::sin(yaw_),
                   config_.eye_height + 2 * std::tan(pitch_));
}

void CameraPath::walk_to(const Eigen::Vector2d& goal, const Eigen::Vector3d& look_target,
                         int target) {
  std::vector<Vector2d> pts = nav_.plan(pos_, goal);
  if (pts.empty()) {
    throw std::runtime_error("camera path: no free path from (" + std::to_string(pos_.x()) + ", " +
                             std::to_string(pos_.y()) + ") to (" + std::to_string(goal.x()) + ", " +
                             std::to_string(goal.y()) + ")");
  }
  if ((goal - pos_).norm() < 0.05) {
    turn_to(look_target, 0.6, target);
    return;
  }
  // Round the corners with quadratic Bezier arcs where they stay on free floor.
  std::vector<Vector2d> dense = {pts.front()};
  for (std::size_t i = 1; i + 1 < pts.size(); ++i) {
    const Vector2d a = pts[i - 1], v = pts[i], b = pts[i + 1];
    const double r = std::min({0.5, 0.45 * (v - a).norm(), 0.45 * (b - v).norm()});
    const Vector2d p1 = v + (a - v).normalized() * r, p2 = v + (b - v).normalized() * r;
    std::vector<Vector2d> arc;
    for (int k = 0; k <= 8; ++k) {
      const double t = k / 8.0;
      arc.push_back((1 - t) * (1 - t) * p1 + 2 * (1 - t) * t * v + t * t * p2);
    }
    bool ok = nav_.line_free(dense.back(), arc.front());
    for (std::size_t k = 1; k < arc.size() && ok; ++k) ok = nav_.line_free(arc[k - 1], arc[k]);
    if (ok) {
      dense.insert(dense.end(), arc.begin(), arc.end());
    } else {
      dense.push_back(v);
    }
  }
  dense.push_back(pts.back());
  const Polyline path(dense);
  const double L = path.length();

  // Face the way first when the path starts behind us.
  {
    const Vector2d ahead = path.at(std::min(L, 0.6));
    const double want = std::atan2(ahead.y() - pos_.y(), ahead.x() - pos_.x());
    if (std::abs(wrap(want - yaw_)) > 35.0 * M_PI / 180.0) {
      turn_to(Vector3d(ahead.x(), ahead.y(),
                       config_.eye_height + 0.6 * std::tan(config_.walk_pitch_deg * M_PI / 180)),
              0.3, 0);
    }
  }
  // Trapezoidal speed profile.
  const double v = config_.walk_speed, acc = config_.walk_accel;
  double t_acc = v / acc, d_acc = 0.5 * acc * t_acc * t_acc, vmax = v;
  if (2 * d_acc > L) {
    t_acc = std::sqrt(L / acc);
    d_acc = L / 2;
    vmax = acc * t_acc;
  }
  const double t_cruise = (L - 2 * d_acc) / vmax;
  const double T = 2 * t_acc + t_cruise;
  const int n = std::max(1, int(std::ceil(T * config_.hz)));
  double ty_final, tp_final;
  const double walk_pitch = config_.walk_pitch_deg * M_PI / 180.0;
  const double max_step = config_.turn_rate_deg * M_PI / 180.0 / config_.hz;
  for (int k = 1; k <= n; ++k) {
    const double t = std::min(T, k / config_.hz);
    double s;
    if (t < t_acc) {
      s = 0.5 * acc * t * t;
    } else if (t < t_acc + t_cruise) {
      s = d_acc + vmax * (t - t_acc);
    } else {
      const double td = T - t;
      s = L - 0.5 * acc * td * td;
    }
    s = std::clamp(s, 0.0, L);
    pos_ = path.at(s);
    const Vector2d ahead = path.at(std::min(L, s + 0.8));
    double want_yaw = (ahead - pos_).norm() > 1e-3
                          ? std::atan2(ahead.y() - pos_.y(), ahead.x() - pos_.x())
                          : yaw_;
    look_angles(look_target, ty_final, tp_final);
    const double w = smoothstep((s - (L - 1.3)) / 1.3);
    want_yaw = wrap(want_yaw + w * wrap(ty_final - want_yaw));
    const double want_pitch = walk_pitch + w * (tp_final - walk_pitch);
    yaw_ = wrap(yaw_ + std::clamp(0.25 * wrap(want_yaw - yaw_), -max_step, max_step));
    pitch_ += std::clamp(0.25 * (want_pitch - pitch_), -max_step, max_step);
    const double speed = t < t_acc ? acc * t : (t < t_acc + t_cruise ? vmax : acc * (T - t));
    const double bob = 0.008 * (speed / v) * std::sin(2 * M_PI * 1.8 * t);
    emit(Activity::kWalk, target, bob);
  }
  turn_to(look_target, 0.4, target);
}

}  // namespace pom::sim
