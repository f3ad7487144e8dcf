#include "pom/tools/object_index.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pom::tools {

std::int32_t ObjectIndex::slot(ObjectId id) const {
  if (!dense_slot_.empty() || sparse_slot_.empty()) {
    return id >= 0 && std::size_t(id) < dense_slot_.size() ? dense_slot_[std::size_t(id)] : kNone;
  }
  const auto it = sparse_slot_.find(id);
  return it == sparse_slot_.end() ? kNone : it->second;
}

std::int32_t ObjectIndex::model_index(const std::string& name) const {
  const auto it = model_of_.find(name);
  return it == model_of_.end() ? kNone : it->second;
}

std::shared_ptr<const ObjectIndex> ObjectIndex::build(const Memory& memory,
                                                      bool include_tentative) {
  auto ix = std::make_shared<ObjectIndex>();
  std::unordered_map<std::string, std::int32_t> category_of;
  auto category_index = [&](const std::string& c) {
    const auto it = category_of.find(c);  // find first: emplace would copy the string
    if (it != category_of.end()) return it->second;
    ix->categories.push_back(c);
    ix->category_listed.push_back(false);
    return category_of[c] = std::int32_t(ix->categories.size() - 1);
  };
  auto model_index = [&](const Feature& f) {
    if (f.empty()) return kNone;
    const auto it = ix->model_of_.find(f.model);
    if (it != ix->model_of_.end()) return it->second;
    ix->models.push_back(f.model);
    return ix->model_of_[f.model] = std::int32_t(ix->models.size() - 1);
  };
  // The category of every object (related objects may be unlisted), by id when ids are dense.
  const std::size_t n = memory.size();
  const ObjectId max_id = memory.entries().empty() ? -1 : memory.entries().rbegin()->first;
  const bool dense = max_id < 0 || std::size_t(max_id) < 4 * n + 1024;
  std::vector<std::int32_t> dense_category;
  std::unordered_map<ObjectId, std::int32_t> sparse_category;
  if (dense) dense_category.assign(std::size_t(max_id + 1), kNone);
  for (const auto& [id, e] : memory.entries()) {
    const std::int32_t c = category_index(e.category);
    if (dense) {
      dense_category[std::size_t(id)] = c;
    } else {
      sparse_category[id] = c;
    }
  }
  auto category_of_id = [&](ObjectId id) {
    if (dense) return id >= 0 && id <= max_id ? dense_category[std::size_t(id)] : kNone;
    const auto it = sparse_category.find(id);
    return it == sparse_category.end() ? kNone : it->second;
  };
  ix->entries.reserve(n);
  ix->category.reserve(n);
  ix->centre.reserve(n);
  ix->present.reserve(n);
  ix->obj_model.reserve(n);
  ix->ctx_model.reserve(n);
  ix->related_begin.reserve(n + 1);
  for (const auto& [id, e] : memory.entries()) {
    if (!include_tentative && e.status == TrackStatus::kTentative) continue;
    const std::int32_t c = category_of_id(id);
    ix->category_listed[std::size_t(c)] = true;
    ix->entries.push_back(&e);
    ix->category.push_back(c);
    ix->centre.push_back(e.box.center());
    ix->present.push_back(e.status != TrackStatus::kAbsent);
    ix->obj_model.push_back(model_index(e.obj_feat));
    ix->ctx_model.push_back(model_index(e.ctx_feat));
    ix->related_begin.push_back(std::uint32_t(ix->related_category.size()));
    for (const RelatedObject& r : e.related) {
      const std::int32_t other = category_of_id(r.other_id);
      if (other != kNone && other != c) ix->related_category.push_back(other);
    }
  }
  ix->related_begin.push_back(std::uint32_t(ix->related_category.size()));
  // Slots by id, the same way.
  const std::size_t listed = ix->entries.size();
  if (dense) {
    ix->dense_slot_.assign(std::size_t(max_id + 1), kNone);
    for (std::size_t i = 0; i < listed; ++i) {
      ix->dense_slot_[std::size_t(ix->entries[i]->id)] = std::int32_t(i);
    }
  } else {
    for (std::size_t i = 0; i < listed; ++i) ix->sparse_slot_[ix->entries[i]->id] = std::int32_t(i);
  }
  return ix;
}

NearestGrid::NearestGrid(std::vector<Eigen::Vector3d> points, double radius) : radius_(radius) {
  if (points.empty()) return;
  Eigen::Vector2d lo = points.front().head<2>(), hi = lo;
  for (const Eigen::Vector3d& p : points) {
    lo = lo.cwiseMin(p.head<2>());
    hi = hi.cwiseMax(p.head<2>());
  }
  const double n = double(points.size());
  const double area = std::max((hi - lo).prod(), 1e-6);
  // About one point per cell; never finer than radius / 16 (rings to walk), never more cells than
  // four per point (memory).
  cell_ = std::clamp(std::sqrt(area / n), radius / 16, std::max(radius, 1e-3));
  cell_ = std::max({cell_, std::sqrt(area / (4 * n + 64)), 1e-6});
  x0_ = lo.x();
  y0_ = lo.y();
  nx_ = std::int64_t((hi.x() - lo.x()) / cell_) + 1;
  ny_ = std::int64_t((hi.y() - lo.y()) / cell_) + 1;
  auto cell_of = [&](const Eigen::Vector3d& p) {
    const std::int64_t ix = std::min(nx_ - 1, std::int64_t((p.x() - x0_) / cell_));
    const std::int64_t iy = std::min(ny_ - 1, std::int64_t((p.y() - y0_) / cell_));
    return std::size_t(iy * nx_ + ix);
  };
  cell_begin_.assign(std::size_t(nx_ * ny_) + 1, 0);
  for (const Eigen::Vector3d& p : points) ++cell_begin_[cell_of(p) + 1];
  for (std::size_t c = 1; c < cell_begin_.size(); ++c) cell_begin_[c] += cell_begin_[c - 1];
  points_.resize(points.size());
  std::vector<std::uint32_t> fill(cell_begin_.begin(), cell_begin_.end() - 1);
  for (const Eigen::Vector3d& p : points) points_[fill[cell_of(p)]++] = p;
}

double NearestGrid::nearest_squared(const Eigen::Vector3d& p) const {
  double best = std::numeric_limits<double>::infinity();
  if (points_.empty()) return best;
  const double r2 = radius_ * radius_;
  const std::int64_t cx = std::int64_t(std::floor((p.x() - x0_) / cell_));
  const std::int64_t cy = std::int64_t(std::floor((p.y() - y0_) / cell_));
  auto visit = [&](std::int64_t ix, std::int64_t iy) {
    if (ix < 0 || iy < 0 || ix >= nx_ || iy >= ny_) return;
    const std::size_t c = std::size_t(iy * nx_ + ix);
    for (std::uint32_t j = cell_begin_[c]; j < cell_begin_[c + 1]; ++j) {
      best = std::min(best, (points_[j] - p).squaredNorm());
    }
  };
  // Ring k holds the cells at Chebyshev distance k from the query's cell; every point in it
  // is at least (k - 1) cells away in x or y. Rings start where the grid does.
  const std::int64_t first = std::max({std::int64_t(0), -cx, cx - (nx_ - 1), -cy, cy - (ny_ - 1)});
  const std::int64_t x_lo = 0, x_hi = nx_ - 1, y_lo = 0, y_hi = ny_ - 1;
  for (std::int64_t k = first;; ++k) {
    const double reach = double(k - 1) * cell_;
    if (k > 0 && reach * reach > std::min(best, r2)) break;
    if (cx - k < x_lo && cx + k > x_hi && cy - k < y_lo && cy + k > y_hi) break;  // all seen
    if (k == 0) {
      visit(cx, cy);
      continue;
    }
    const std::int64_t ix0 = std::max(x_lo, cx - k), ix1 = std::min(x_hi, cx + k);
    for (std::int64_t ix = ix0; ix <= ix1; ++ix) {
      visit(ix, cy - k);
      visit(ix, cy + k);
    }
    const std::int64_t iy0 = std::max(y_lo, cy - k + 1), iy1 = std::min(y_hi, cy + k - 1);
    for (std::int64_t iy = iy0; iy <= iy1; ++iy) {
      visit(cx - k, iy);
      visit(cx + k, iy);
    }
  }
  return best <= r2 ? best : std::numeric_limits<double>::infinity();
}

}  // namespace pom::tools
