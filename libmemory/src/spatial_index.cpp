#include "pom/memory/spatial_index.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace pom {
namespace {

constexpr long kMaxCellsPerObject = 512;
constexpr long kMaxCellsPerQuery = 1L << 18;

struct Plane {
  Eigen::Vector3d n;  // inside: n·x + d >= 0
  double d;
};

// False only when the box lies entirely on the outer side of one plane.
bool box_may_be_inside(const std::array<Plane, 6>& planes, const Aabb& b) {
  for (const Plane& p : planes) {
    const Eigen::Vector3d positive((p.n.x() >= 0 ? b.max.x() : b.min.x()),
                                   (p.n.y() >= 0 ? b.max.y() : b.min.y()),
                                   (p.n.z() >= 0 ? b.max.z() : b.min.z()));
    if (p.n.dot(positive) + p.d < 0) return false;
  }
  return true;
}

}  // namespace

SpatialIndex::SpatialIndex(Config config) : config_(config) {}

SpatialIndex::CellKey SpatialIndex::key(int x, int y, int z) {
  auto part = [](int v) { return std::uint64_t(std::uint32_t(v + (1 << 20)) & 0x1FFFFF); };
  return (part(x) << 42) | (part(y) << 21) | part(z);
}

SpatialIndex::CellRange SpatialIndex::cells_of(const Aabb& box) const {
  const double s = config_.cell_size;
  auto cell = [s](double v) { return int(std::clamp(std::floor(v / s), -1048000.0, 1048000.0)); };
  return {Eigen::Vector3i(cell(box.min.x()), cell(box.min.y()), cell(box.min.z())),
          Eigen::Vector3i(cell(box.max.x()), cell(box.max.y()), cell(box.max.z()))};
}

void SpatialIndex::insert(ObjectId id, const Aabb& box) {
  if (boxes_.count(id)) erase(id);
  boxes_[id] = box;
  const CellRange r = cells_of(box);
  const Eigen::Vector3i n = r.hi - r.lo + Eigen::Vector3i::Ones();
  if (long(n.x()) * n.y() * n.z() > kMaxCellsPerObject) {
    oversized_.push_back(id);
    return;
  }
  for (int x = r.lo.x(); x <= r.hi.x(); ++x)
    for (int y = r.lo.y(); y <= r.hi.y(); ++y)
      for (int z = r.lo.z(); z <= r.hi.z(); ++z) cells_[key(x, y, z)].push_back(id);
}

void SpatialIndex::erase(ObjectId id) {
  const auto it = boxes_.find(id);
  if (it == boxes_.end()) return;
  const auto over = std::find(oversized_.begin(), oversized_.end(), id);
  if (over != oversized_.end()) {
    oversized_.erase(over);
  } else {
    const CellRange r = cells_of(it->second);
    for (int x = r.lo.x(); x <= r.hi.x(); ++x)
      for (int y = r.lo.y(); y <= r.hi.y(); ++y)
        for (int z = r.lo.z(); z <= r.hi.z(); ++z) {
          const auto c = cells_.find(key(x, y, z));
          if (c == cells_.end()) continue;
          auto& v = c->second;
          v.erase(std::remove(v.begin(), v.end(), id), v.end());
          if (v.empty()) cells_.erase(c);
        }
  }
  boxes_.erase(it);
}

void SpatialIndex::clear() {
  cells_.clear();
  boxes_.clear();
  oversized_.clear();
}

std::vector<ObjectId> SpatialIndex::query_box(const Aabb& query, double tol) const {
  std::vector<ObjectId> out;
  const Aabb q = query.grown(tol);
  const CellRange r = cells_of(q);
  const Eigen::Vector3i n = r.hi - r.lo + Eigen::Vector3i::Ones();
  auto consider = [&](ObjectId id) {
    if (boxes_.at(id).intersects(q)) out.push_back(id);
  };
  if (long(n.x()) * n.y() * n.z() > kMaxCellsPerQuery) {
    for (const auto& [id, box] : boxes_) consider(id);
  } else {
    for (int x = r.lo.x(); x <= r.hi.x(); ++x)
      for (int y = r.lo.y(); y <= r.hi.y(); ++y)
        for (int z = r.lo.z(); z <= r.hi.z(); ++z) {
          const auto c = cells_.find(key(x, y, z));
          if (c == cells_.end()) continue;
          for (ObjectId id : c->second) consider(id);
        }
    for (ObjectId id : oversized_) consider(id);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<ObjectId> SpatialIndex::query_frustum(const Intrinsics& K, const Pose& pose,
                                                  double min_depth, double max_depth) const {
  // Corner rays through the outer pixel edges, at unit depth, in the camera frame.
  const double u0 = -0.5, u1 = K.width - 0.5, v0 = -0.5, v1 = K.height - 0.5;
  const std::array<Eigen::Vector3d, 4> rays = {
      back_project(K, u0, v0, 1.0), back_project(K, u1, v0, 1.0), back_project(K, u1, v1, 1.0),
      back_project(K, u0, v1, 1.0)};
  Aabb hull{Eigen::Vector3d::Constant(1e300), Eigen::Vector3d::Constant(-1e300)};
  for (const auto& ray : rays) {
    for (double z : {min_depth, max_depth}) {
      const Eigen::Vector3d w = pose.to_world(ray * z);
      hull.min = hull.min.cwiseMin(w);
      hull.max = hull.max.cwiseMax(w);
    }
  }
  // Planes in the camera frame, then to the world: n_w = R n_c, d_w = d_c − n_w·t.
  std::array<Plane, 6> planes;
  planes[0] = {Eigen::Vector3d::UnitZ(), -min_depth};
  planes[1] = {-Eigen::Vector3d::UnitZ(), max_depth};
  for (int i = 0; i < 4; ++i) {
    // Side plane through the origin and two consecutive corner rays; inward normal.
    Eigen::Vector3d n = rays[i].cross(rays[(i + 1) % 4]);
    if (n.dot(Eigen::Vector3d::UnitZ()) < 0) n = -n;
    planes[2 + i] = {n.normalized(), 0.0};
  }
  for (Plane& p : planes) {
    const Eigen::Vector3d nw = pose.R * p.n;
    p = {nw, p.d - nw.dot(pose.t)};
  }

  std::vector<ObjectId> out;
  auto consider = [&](ObjectId id) {
    if (box_may_be_inside(planes, boxes_.at(id))) out.push_back(id);
  };
  const CellRange r = cells_of(hull);
  const Eigen::Vector3i n = r.hi - r.lo + Eigen::Vector3i::Ones();
  if (long(n.x()) * n.y() * n.z() > kMaxCellsPerQuery ||
      long(n.x()) * n.y() * n.z() > 4 * long(cells_.size())) {
    // Fewer occupied cells than cells to visit: scan the occupied ones.
    for (const auto& [k, ids] : cells_) {
      for (ObjectId id : ids) consider(id);
    }
  } else {
    const double s = config_.cell_size;
    for (int x = r.lo.x(); x <= r.hi.x(); ++x)
      for (int y = r.lo.y(); y <= r.hi.y(); ++y)
        for (int z = r.lo.z(); z <= r.hi.z(); ++z) {
          const auto c = cells_.find(key(x, y, z));
          if (c == cells_.end()) continue;
          const Aabb cell{Eigen::Vector3d(x, y, z) * s, Eigen::Vector3d(x + 1, y + 1, z + 1) * s};
          if (!box_may_be_inside(planes, cell)) continue;
          for (ObjectId id : c->second) consider(id);
        }
  }
  for (ObjectId id : oversized_) consider(id);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace pom
