#pragma once
// Related objects (Appendix A; docs/algorithms.md, Relations): on / uphold / in / contain from
// world boxes.

#include <functional>
#include <string>
#include <vector>

#include "pom/memory/aabb.hpp"
#include "pom/memory/object_entry.hpp"
#include "pom/memory/up_axis.hpp"

namespace pom {

struct RelationConfig {
  //! World up axis: "z" (default), "y" (habitat), "x", or with a sign ("-y"). The YAML's
  //! top-level `up_axis` sets this and SplitConfig::up_axis together.
  std::string up_axis = "z";
  //! Metres between bottom of A and top of B (the authors' implementation: ±5 cm).
  double contact_tolerance = 0.05;
  void validate() const;
};

//! A in B: A's centre strictly inside B and A smaller than B (a container holds smaller things).
bool is_in(const Aabb& a, const Aabb& b);
//! A on B: not A in B; A's footprint centre strictly inside B's footprint; |bottom A − top B|
//! <= tolerance; top A > top B (A is higher).
bool is_on(const Aabb& a, const Aabb& b, const UpAxis& up, double contact_tolerance);

//! The full related-object list of `id` against its neighbours (ids whose box is near `box`,
//! from `neighbours`; `get` returns an entry or nullptr). Dynamic objects have no relations:
//! their box is stale. Sorted.
std::vector<RelatedObject> relations_of(
    ObjectId id, const std::function<const ObjectEntry*(ObjectId)>& get,
    const std::function<std::vector<ObjectId>(const Aabb&)>& neighbours,
    const RelationConfig& config);

}  // namespace pom
