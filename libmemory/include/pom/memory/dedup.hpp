#pragma once
// Duplicate removal after each frame (docs/algorithms.md, C.4; union-find, as in the authors'
// implementation).

#include <functional>
#include <vector>

#include "pom/memory/object_entry.hpp"

namespace pom {

struct DedupConfig {
  double iou_gate = 0.2;  //!< authors' implementation: IoU > 0.2, or
  double ios_gate = 0.2;  //!< MaxIoS > 0.2 with the same category
};

//! Groups of duplicates: connected components of the graph with an edge (i, j) for every i in
//! `updated` and every other static object j with IoU > g or (MaxIoS > g and same category).
//! `get` returns the current entry of an id (nullptr = gone); `neighbours` returns the ids whose
//! box intersects a box. Each group has >= 2 ids and is sorted by id; groups sorted by first id.
std::vector<std::vector<ObjectId>> find_duplicate_groups(
    const std::vector<ObjectId>& updated, const std::function<const ObjectEntry*(ObjectId)>& get,
    const std::function<std::vector<ObjectId>(const Aabb&)>& neighbours,
    const DedupConfig& config = {});

}  // namespace pom
