#include "pom/memory/relations.hpp"

#include <algorithm>

#include "pom/memory/errors.hpp"

namespace pom {

void RelationConfig::validate() const {
  UpAxis::parse(up_axis);
  if (!(contact_tolerance >= 0)) throw InputError("relations.contact_tolerance must be >= 0");
}

bool is_in(const Aabb& a, const Aabb& b) {
  const Eigen::Vector3d c = a.center();
  return (c.array() > b.min.array()).all() && (c.array() < b.max.array()).all() &&
         a.volume() < b.volume();
}

bool is_on(const Aabb& a, const Aabb& b, const UpAxis& up, double tol) {
  if (is_in(a, b)) return false;
  const Eigen::Vector3d c = a.center();
  for (int i = 0; i < 3; ++i) {
    if (i == up.axis) continue;
    if (!(c[i] > b.min[i] && c[i] < b.max[i])) return false;  // footprint centre inside
  }
  return std::abs(up.bottom(a) - up.top(b)) <= tol && up.top(a) > up.top(b);
}

std::vector<RelatedObject> relations_of(
    ObjectId id, const std::function<const ObjectEntry*(ObjectId)>& get,
    const std::function<std::vector<ObjectId>(const Aabb&)>& neighbours,
    const RelationConfig& config) {
  std::vector<RelatedObject> out;
  // Only objects resting where the memory believes they are take part: not dynamic (not where
  // last seen), not tentative or absent, not carried.
  auto resting = [](const ObjectEntry* e) {
    return e && !e->dynamic && !e->carried && e->status == TrackStatus::kConfirmed;
  };
  const ObjectEntry* a = get(id);
  if (!resting(a)) return out;
  const UpAxis up = UpAxis::parse(config.up_axis);
  for (ObjectId j : neighbours(a->box.grown(config.contact_tolerance))) {
    if (j == id) continue;
    const ObjectEntry* b = get(j);
    if (!resting(b)) continue;
    if (is_in(a->box, b->box)) {
      out.push_back({Relation::kIn, j});
    } else if (is_in(b->box, a->box)) {
      out.push_back({Relation::kContain, j});
    } else if (is_on(a->box, b->box, up, config.contact_tolerance)) {
      out.push_back({Relation::kOn, j});
    } else if (is_on(b->box, a->box, up, config.contact_tolerance)) {
      out.push_back({Relation::kUphold, j});
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace pom
