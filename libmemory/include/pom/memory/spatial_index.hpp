#pragma once
// A uniform hash grid over object boxes, so that the cost of a frame grows with the objects near
// the view, not with the whole memory (candidate generation for re-ID, split, dedup, relations).

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "pom/memory/aabb.hpp"
#include "pom/memory/camera.hpp"
#include "pom/memory/object_entry.hpp"

namespace pom {

struct SpatialIndexConfig {
  double cell_size = 0.5;  //!< metres; objects are a few cm to a few m
};

class SpatialIndex {
 public:
  using Config = SpatialIndexConfig;
  explicit SpatialIndex(Config config = {});

  void insert(ObjectId id, const Aabb& box);
  void erase(ObjectId id);
  void update(ObjectId id, const Aabb& box) {
    erase(id);
    insert(id, box);
  }
  void clear();
  std::size_t size() const { return boxes_.size(); }

  //! Ids whose box intersects `box` (inclusive, grown by tol), sorted, without duplicates.
  std::vector<ObjectId> query_box(const Aabb& box, double tol = 0.0) const;
  //! Ids whose box may be in the view frustum between min_depth and max_depth (conservative:
  //! a superset of the objects with a point in view), sorted.
  std::vector<ObjectId> query_frustum(const Intrinsics& K, const Pose& pose, double min_depth,
                                      double max_depth) const;

 private:
  using CellKey = std::uint64_t;
  struct CellRange {
    Eigen::Vector3i lo, hi;
  };
  CellRange cells_of(const Aabb& box) const;
  static CellKey key(int x, int y, int z);

  Config config_;
  std::unordered_map<CellKey, std::vector<ObjectId>> cells_;
  std::unordered_map<ObjectId, Aabb> boxes_;
  //! Objects spanning more than kMaxCellsPerObject cells live in a small list that every query
  //! scans, so that a huge box (a room, a bad lift) cannot blow up the grid.
  std::vector<ObjectId> oversized_;
};

}  // namespace pom
