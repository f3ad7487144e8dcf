#include "pom/memory/merge.hpp"

#include <gtest/gtest.h>

#include "pom/memory/dedup.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/reid.hpp"
#include "pom/memory/spatial_index.hpp"

namespace pom {
namespace {

Observation obs(const std::string& cat, double x, float f = 1.0f) {
  Observation o;
  o.category = cat;
  o.box = {Eigen::Vector3d(x, 0, 0), Eigen::Vector3d(x + 1, 1, 1)};
  o.obj_feat = {"m", {f, 0}};
  return o;
}

TEST(Merge, WindowAverageIsARunningMeanUpToTheWindow) {
  MergeConfig c;  // window 10
  ObjectEntry e = entry_from_observation(obs("mug", 0), 0, 0);
  for (int i = 1; i < 10; ++i) merge_observation(e, obs("mug", i), MergeKind::kStatic, c, i, i);
  EXPECT_NEAR(e.box.min.x(), 4.5, 1e-9);  // mean of 0..9
  merge_observation(e, obs("mug", 14.5), MergeKind::kStatic, c, 10, 10);
  EXPECT_NEAR(e.box.min.x(), 0.9 * 4.5 + 0.1 * 14.5, 1e-9);  // then weight 1/10
  EXPECT_EQ(e.observation_count, 11u);
  EXPECT_EQ(e.last_seen_frame, 10);
}

TEST(Merge, UnseenFacesOnlyWidenTheBox) {
  // A table seen whole (x 0..2), then cut by the image border at x = 1.2: the cut view says
  // nothing about where the table ends in +x, but it does bound the other faces.
  MergeConfig c;
  Observation whole = obs("table", 0);
  whole.box.max.x() = 2.0;
  ObjectEntry e = entry_from_observation(whole, 0, 0);
  Observation cut = obs("table", 0);
  cut.box.max.x() = 1.2;
  cut.box.max.z() = 1.1;  // the top, which it does see, a little higher
  cut.unseen_faces = face_bit(0, true);
  merge_observation(e, cut, MergeKind::kStatic, c, 1, 1);
  EXPECT_EQ(e.box.max.x(), 2.0);            // not pulled in to 1.6
  EXPECT_NEAR(e.box.max.z(), 1.05, 1e-12);  // averaged (window: the mean of two)
  // A cut view that reaches further than the memory widens it.
  cut.box.max.x() = 2.4;
  merge_observation(e, cut, MergeKind::kStatic, c, 2, 2);
  EXPECT_EQ(e.box.max.x(), 2.4);
  // The same view with every face seen averages as before.
  cut.unseen_faces = kNoFaces;
  cut.box.max.x() = 1.2;
  merge_observation(e, cut, MergeKind::kStatic, c, 3, 3);
  EXPECT_NEAR(e.box.max.x(), 0.75 * 2.4 + 0.25 * 1.2, 1e-12);
}

TEST(Merge, FixedRatesAreTheAuthorsCode) {
  MergeConfig c;
  c.averaging = "fixed";
  ObjectEntry e = entry_from_observation(obs("mug", 0), 0, 0);
  merge_observation(e, obs("mug", 1), MergeKind::kStatic, c, 1, 1);
  EXPECT_NEAR(e.box.min.x(), 0.2, 1e-12);
  merge_observation(e, obs("mug", 5), MergeKind::kDynamic, c, 2, 2);
  EXPECT_NEAR(e.box.min.x(), 5.0, 1e-12);  // r = 1.0 replaces
}

TEST(Merge, DynamicMergeRestartsTheBoxAndAveragesFeaturesOverTwo) {
  MergeConfig c;
  ObjectEntry e = entry_from_observation(obs("mug", 0, 1.0f), 0, 0);
  for (int i = 1; i < 5; ++i)
    merge_observation(e, obs("mug", 0, 1.0f), MergeKind::kStatic, c, i, i);
  e.dynamic = true;
  merge_observation(e, obs("mug", 3, 0.0f), MergeKind::kDynamic, c, 9, 9);
  EXPECT_FALSE(e.dynamic);
  EXPECT_EQ(e.box.min.x(), 3.0);  // the box is where it is now
  EXPECT_EQ(e.box_observation_count, 1u);
  EXPECT_NEAR(e.obj_feat.values[0], 0.5, 1e-6);  // window 2
  c.reset_box_on_move = false;
  ObjectEntry g = entry_from_observation(obs("mug", 0), 0, 0);
  for (int i = 1; i < 5; ++i) merge_observation(g, obs("mug", 0), MergeKind::kStatic, c, i, i);
  merge_observation(g, obs("mug", 3), MergeKind::kDynamic, c, 9, 9);
  EXPECT_NEAR(g.box.min.x(), 1.5, 1e-12);
}

TEST(Merge, CategoryIsTheMajorityNotTheLastObservation) {
  MergeConfig c;
  ObjectEntry e = entry_from_observation(obs("mug", 0), 0, 0);
  merge_observation(e, obs("mug", 0), MergeKind::kStatic, c, 1, 1);
  merge_observation(e, obs("cup", 0), MergeKind::kStatic, c, 2, 2);
  EXPECT_EQ(e.category, "mug");
  merge_observation(e, obs("cup", 0), MergeKind::kStatic, c, 3, 3);
  EXPECT_EQ(e.category, "mug");  // 2:2, the incumbent keeps a tie
  merge_observation(e, obs("cup", 0), MergeKind::kStatic, c, 4, 4);
  EXPECT_EQ(e.category, "cup");
}

TEST(Merge, FeaturesOfDifferentModelsDoNotMix) {
  ObjectEntry e = entry_from_observation(obs("mug", 0), 0, 0);
  Observation other = obs("mug", 0);
  other.obj_feat.model = "other";
  EXPECT_THROW(merge_observation(e, other, MergeKind::kStatic, {}, 1, 1), FeatureModelMismatch);
}

TEST(Merge, DuplicateKeepsTheEvidenceOfBoth) {
  ObjectEntry a = entry_from_observation(obs("mug", 0), 0, 0);
  for (int i = 1; i < 3; ++i) merge_observation(a, obs("mug", 0), MergeKind::kStatic, {}, i, i);
  ObjectEntry b = entry_from_observation(obs("cup", 3), 7, 70);
  merge_duplicate(a, b, {});
  EXPECT_EQ(a.observation_count, 4u);
  EXPECT_NEAR(a.box.min.x(), 0.75, 1e-12);  // weights 3 : 1
  EXPECT_EQ(a.category_votes.at("cup"), 1);
  EXPECT_EQ(a.category, "mug");
  EXPECT_EQ(a.first_seen_frame, 0);
  EXPECT_EQ(a.last_seen_frame, 7);
}

TEST(Dedup, ChainsMergeTransitivelyIntoTheOldest) {
  std::map<ObjectId, ObjectEntry> m;
  auto add = [&](ObjectId id, double x, const std::string& cat, bool dynamic = false) {
    ObjectEntry e = entry_from_observation(obs(cat, x), 0, 0);
    e.id = id;
    e.dynamic = dynamic;
    m[id] = e;
  };
  add(3, 0.0, "mug");
  add(5, 0.5, "mug");         // IoU with 3 = 1/3 > 0.2
  add(8, 1.0, "mug");         // IoU with 5 = 1/3, none with 3
  add(9, 0.6, "book", true);  // dynamic: never deduplicated
  add(12, 10.0, "mug");
  SpatialIndex index;
  for (const auto& [id, e] : m) index.insert(id, e.box);
  auto get = [&](ObjectId id) -> const ObjectEntry* { return m.count(id) ? &m[id] : nullptr; };
  auto nb = [&](const Aabb& b) { return index.query_box(b); };
  const auto groups = find_duplicate_groups({8, 12}, get, nb);
  // Only 8 is in U: 8 pulls in 5 only (3 is linked through 5, but 5 is not in U).
  ASSERT_EQ(groups.size(), 1u);
  EXPECT_EQ(groups[0], (std::vector<ObjectId>{5, 8}));
  const auto all = find_duplicate_groups({3, 5, 8, 9, 12}, get, nb);
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0], (std::vector<ObjectId>{3, 5, 8}));
}

TEST(Dedup, PartialViewOfTheSameCategoryIsADuplicate) {
  // MaxIoS > 0.2 with the same category: a half view of a table inside the full one.
  std::map<ObjectId, ObjectEntry> m;
  ObjectEntry big = entry_from_observation(obs("table", 0), 0, 0);
  big.id = 1;
  big.box.max = Eigen::Vector3d(4, 1, 1);
  ObjectEntry part = entry_from_observation(obs("table", 0), 0, 0);
  part.id = 2;  // IoU 0.25? no: V 1 vs 4 -> IoU 0.25; shrink to make IoU < 0.2
  part.box.max = Eigen::Vector3d(0.5, 1, 1);  // IoU 0.125, MaxIoS 1
  m[1] = big;
  m[2] = part;
  SpatialIndex index;
  for (const auto& [id, e] : m) index.insert(id, e.box);
  auto get = [&](ObjectId id) -> const ObjectEntry* { return m.count(id) ? &m[id] : nullptr; };
  auto nb = [&](const Aabb& b) { return index.query_box(b); };
  EXPECT_EQ(find_duplicate_groups({2}, get, nb).size(), 1u);
  m[2].category = "chair";
  EXPECT_TRUE(find_duplicate_groups({2}, get, nb).empty());
}

TEST(Reid, StaticGateAndWeightAsCoded) {
  const Aabb a{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1)};
  const Aabb half{Eigen::Vector3d(0.5, 0, 0), Eigen::Vector3d(1.5, 1, 1)};  // IoU 1/3, MaxIoS 0.5
  EXPECT_NEAR(*static_edge_weight(a, "mug", half, "mug"), (1.0 / 3 - 0.2) + (0.5 - 0.2), 1e-9);
  EXPECT_NEAR(*static_edge_weight(a, "mug", half, "cup"), 1.0 / 3 - 0.2, 1e-9);
  const Aabb inside{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.1, 1, 1)};  // IoU .1, MaxIoS 1
  EXPECT_FALSE(static_edge_weight(a, "mug", inside, "cup").has_value());
  EXPECT_NEAR(*static_edge_weight(a, "mug", inside, "mug"), 0.8, 1e-6);
}

TEST(Reid, DynamicGateNeedsBothVisualAndVolume) {
  Observation o = obs("mug", 5);
  o.dino_feat = {"d", {1, 0}};
  ObjectEntry m = entry_from_observation(obs("mug", 0), 0, 0);
  m.dino_feat = {"d", {1, 0}};
  // Visual = 0.15 sigmoid(20 (1 - 0.925)) + 0.85 = 0.15 * 0.8176 + 0.85
  EXPECT_NEAR(*dynamic_edge_weight(o, m), 0.15 / (1 + std::exp(-1.5)) + 0.85 + 1.0, 1e-6);
  m.dino_feat = {"d", {0, 1}};  // DINO cos 0: Visual 0.12 < 0.45
  EXPECT_FALSE(dynamic_edge_weight(o, m).has_value());
  m.dino_feat = {"d", {1, 0}};
  m.box.max.x() = m.box.min.x() + 2;  // VolSim 0.5 < 0.7
  EXPECT_FALSE(dynamic_edge_weight(o, m).has_value());
  m.box.max.x() = m.box.min.x() + 1;
  o.category = "book";  // never seen as a book
  EXPECT_FALSE(dynamic_edge_weight(o, m).has_value());
  DynamicReidConfig paper;
  paper.require_known_category = false;  // Algorithm 3 as written ignores categories
  EXPECT_TRUE(dynamic_edge_weight(o, m, paper).has_value());
}

}  // namespace
}  // namespace pom
