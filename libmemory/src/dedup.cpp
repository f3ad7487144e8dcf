#include "pom/memory/dedup.hpp"

#include <algorithm>
#include <map>

#include "pom/memory/spatial.hpp"

namespace pom {

std::vector<std::vector<ObjectId>> find_duplicate_groups(
    const std::vector<ObjectId>& updated, const std::function<const ObjectEntry*(ObjectId)>& get,
    const std::function<std::vector<ObjectId>(const Aabb&)>& neighbours,
    const DedupConfig& config) {
  std::map<ObjectId, ObjectId> parent;  // union-find over ids; roots are the smallest id
  auto find = [&](ObjectId x) {
    auto it = parent.find(x);
    if (it == parent.end()) return parent[x] = x;
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  auto unite = [&](ObjectId a, ObjectId b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  };
  for (ObjectId i : updated) {
    const ObjectEntry* a = get(i);
    if (!a || a->dynamic) continue;
    find(i);
    for (ObjectId j : neighbours(a->box)) {
      if (j == i) continue;
      const ObjectEntry* b = get(j);
      if (!b || b->dynamic) continue;
      const bool same = a->category == b->category;
      if (iou(a->box, b->box) > config.iou_gate ||
          (same && max_ios(a->box, b->box) > config.ios_gate)) {
        unite(i, j);
      }
    }
  }
  std::map<ObjectId, std::vector<ObjectId>> groups;
  for (const auto& [id, p] : parent) groups[find(id)].push_back(id);
  std::vector<std::vector<ObjectId>> out;
  for (auto& [root, ids] : groups) {
    if (ids.size() < 2) continue;
    std::sort(ids.begin(), ids.end());
    out.push_back(std::move(ids));
  }
  return out;
}

}  // namespace pom
