#include "pom/memory/relations.hpp"

#include <gtest/gtest.h>

#include <map>

#include "pom/memory/errors.hpp"
#include "pom/memory/spatial_index.hpp"

namespace pom {
namespace {

Aabb box(double x0, double y0, double z0, double x1, double y1, double z1) {
  return {Eigen::Vector3d(x0, y0, z0), Eigen::Vector3d(x1, y1, z1)};
}

const UpAxis kZ = UpAxis::parse("z");

TEST(Relations, MugOnTable) {
  const Aabb table = box(0, 0, 0, 1, 1, 0.75), mug = box(0.4, 0.4, 0.76, 0.5, 0.5, 0.86);
  EXPECT_TRUE(is_on(mug, table, kZ, 0.05));
  EXPECT_FALSE(is_on(table, mug, kZ, 0.05));
  EXPECT_FALSE(is_in(mug, table));
}

TEST(Relations, ContactToleranceIsFiveCentimetres) {
  const Aabb table = box(0, 0, 0, 1, 1, 0.75);
  EXPECT_TRUE(is_on(box(0.4, 0.4, 0.79, 0.5, 0.5, 0.9), table, kZ, 0.05));   // 4 cm gap
  EXPECT_FALSE(is_on(box(0.4, 0.4, 0.81, 0.5, 0.5, 0.9), table, kZ, 0.05));  // 6 cm: floating
  EXPECT_TRUE(is_on(box(0.4, 0.4, 0.72, 0.5, 0.5, 0.85), table, kZ, 0.05));  // 3 cm sunk (noise)
}

TEST(Relations, FootprintCentreMustBeInside) {
  const Aabb table = box(0, 0, 0, 1, 1, 0.75);
  EXPECT_FALSE(is_on(box(1.05, 0.4, 0.75, 1.2, 0.5, 0.85), table, kZ, 0.05));  // beside it
  EXPECT_TRUE(is_on(box(0.9, 0.4, 0.75, 1.08, 0.5, 0.85), table, kZ, 0.05));   // overhangs
}

TEST(Relations, InsideAFridge) {
  const Aabb fridge = box(0, 0, 0, 0.7, 0.7, 1.8), milk = box(0.2, 0.2, 1.0, 0.3, 0.3, 1.25);
  EXPECT_TRUE(is_in(milk, fridge));
  EXPECT_FALSE(is_in(fridge, milk));
  EXPECT_FALSE(is_on(milk, fridge, kZ, 0.05));
}

TEST(Relations, UpAxisFromConfig) {
  // Habitat is y-up: the same mug-on-table with y as height.
  const Aabb table = box(0, 0, 0, 1, 0.75, 1), mug = box(0.4, 0.76, 0.4, 0.5, 0.86, 0.5);
  EXPECT_TRUE(is_on(mug, table, UpAxis::parse("y"), 0.05));
  EXPECT_FALSE(is_on(mug, table, kZ, 0.05));
  // Upside-down world (-z up): the "mug" hangs below the "table".
  const Aabb down = box(0.4, 0.4, -0.1, 0.5, 0.5, 0.0);
  EXPECT_TRUE(is_on(down, box(0, 0, 0.0, 1, 1, 0.75), UpAxis::parse("-z"), 0.05));
  EXPECT_THROW(UpAxis::parse("w"), InputError);
}

TEST(Relations, ListsAreSymmetricAndSkipDynamicObjects) {
  std::map<ObjectId, ObjectEntry> m;
  auto add = [&](ObjectId id, Aabb b, bool dynamic = false) {
    ObjectEntry e;
    e.id = id;
    e.box = b;
    e.dynamic = dynamic;
    m[id] = e;
  };
  add(1, box(0, 0, 0, 1, 1, 0.75));                   // table
  add(2, box(0.4, 0.4, 0.75, 0.5, 0.5, 0.85));        // mug on it
  add(3, box(0.1, 0.1, 0.75, 0.3, 0.3, 0.8));         // book on it
  add(4, box(0.6, 0.6, 0.75, 0.7, 0.7, 0.85), true);  // dynamic: stale box
  SpatialIndex index;
  for (const auto& [id, e] : m) index.insert(id, e.box);
  auto get = [&](ObjectId id) -> const ObjectEntry* {
    auto it = m.find(id);
    return it == m.end() ? nullptr : &it->second;
  };
  auto nb = [&](const Aabb& b) { return index.query_box(b); };
  const auto t = relations_of(1, get, nb, {});
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0], (RelatedObject{Relation::kUphold, 2}));
  EXPECT_EQ(t[1], (RelatedObject{Relation::kUphold, 3}));
  EXPECT_EQ(relations_of(2, get, nb, {}), (std::vector<RelatedObject>{{Relation::kOn, 1}}));
  EXPECT_TRUE(relations_of(4, get, nb, {}).empty());
}

}  // namespace
}  // namespace pom
