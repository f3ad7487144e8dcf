#include "pom/memory/memory.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

ObjectEntry entry(const std::string& cat, double x) {
  ObjectEntry e;
  e.category = cat;
  e.category_votes[cat] = 1;
  e.box = {Eigen::Vector3d(x, 0, 0), Eigen::Vector3d(x + 0.1, 0.1, 0.1)};
  e.obj_feat = {"m_obj", {1, 0, 0}};
  e.observation_count = e.box_observation_count = 1;
  return e;
}

MemoryOp create(ObjectId placeholder, const ObjectEntry& e) {
  MemoryOp op;
  op.kind = OpKind::kCreate;
  op.object_id = placeholder;
  op.entry = e;
  return op;
}

MemoryUpdate batch(const std::string& id, Role role, std::vector<MemoryOp> ops) {
  MemoryUpdate u;
  u.update_id = id;
  u.role = role;
  u.ops = std::move(ops);
  return u;
}

TEST(Memory, CreatesAssignIdsVersionsAndRevisions) {
  Memory m;
  const auto r =
      m.apply(batch("u1", Role::kReid, {create(-1, entry("mug", 0)), create(-2, entry("cup", 1))}));
  EXPECT_EQ(r.version, 1u);
  ASSERT_EQ(r.assigned.size(), 2u);
  EXPECT_EQ(r.assigned[0], std::make_pair(ObjectId(-1), ObjectId(0)));
  EXPECT_EQ(r.assigned[1], std::make_pair(ObjectId(-2), ObjectId(1)));
  EXPECT_EQ(m.size(), 2u);
  EXPECT_EQ(m.find(0)->revision, 1u);
  EXPECT_EQ(m.next_id(), 2);
  EXPECT_EQ(m.index().query_box(entry("x", 1).box), std::vector<ObjectId>{1});
}

TEST(Memory, DuplicateUpdateIdIsAppliedOnce) {
  Memory m;
  const MemoryUpdate u = batch("same", Role::kReid, {create(-1, entry("mug", 0))});
  m.apply(u);
  const auto again = m.apply(u);
  EXPECT_TRUE(again.duplicate);
  EXPECT_EQ(m.size(), 1u);
  EXPECT_EQ(m.version(), 1u);
}

TEST(Memory, AnUpdateWithNothingToChangeIsRecordedWithoutANewVersion) {
  Memory m;
  m.apply(
      batch("reid/1/100", Role::kReid, {create(-1, entry("mug", 0)), create(-2, entry("cup", 1))}));
  ASSERT_EQ(m.version(), 1u);
  // Relations found nothing to change for frame 1: its id is recorded, the version stays.
  const PreparedUpdate empty = m.prepare(batch("relations/1/100", Role::kRelations, {}));
  EXPECT_FALSE(empty.duplicate);
  EXPECT_EQ(empty.new_version, 1u);
  EXPECT_EQ(m.commit(empty).version, 1u);
  EXPECT_EQ(m.version(), 1u);
  EXPECT_TRUE(m.was_applied("relations/1/100"));
  // The same id computed again on another memory (a second lap of a recording) changes nothing.
  MemoryOp rel;
  rel.kind = OpKind::kSetRelations;
  rel.object_id = 0;
  rel.relations = {{Relation::kOn, 1}};
  const auto again = m.apply(batch("relations/1/100", Role::kRelations, {rel}));
  EXPECT_TRUE(again.duplicate);
  EXPECT_TRUE(m.find(0)->related.empty());
  EXPECT_EQ(m.version(), 1u);
  // In the snapshot (what the store keeps), so a restarted owner answers it the same way.
  const MemorySnapshot s = m.snapshot();
  EXPECT_NE(std::find(s.applied_update_ids.begin(), s.applied_update_ids.end(), "relations/1/100"),
            s.applied_update_ids.end());
}

TEST(Memory, AnUpdateRefusedOnceIsRefusedAgainWhateverItsOpsSay) {
  Memory m;
  m.apply(batch("reid/1/100", Role::kReid, {create(-1, entry("mug", 0))}));
  MemoryOp state;
  state.kind = OpKind::kSetState;
  state.object_id = 7;  // no such object
  state.state = ObjectState::kInHand;
  const MemoryUpdate first = batch("state/3/300", Role::kState, {state});
  std::string reason;
  try {
    m.prepare(first);
  } catch (const UpdateRejected& e) {
    reason = e.what();
  }
  ASSERT_NE(reason.find("no such object"), std::string::npos) << reason;
  m.remember_rejection(first.update_id, reason);
  // The same narration decided again on a later memory names an object that exists now: still
  // refused, with the first reason, and nothing changes.
  state.object_id = 0;
  try {
    m.apply(batch("state/3/300", Role::kState, {state}));
    ADD_FAILURE() << "a refused id was applied";
  } catch (const UpdateRejected& e) {
    EXPECT_NE(std::string(e.what()).find("was refused before: " + reason), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(m.find(0)->state, ObjectState::kNormal);
  EXPECT_EQ(m.version(), 1u);
  // Another id is judged on its own.
  m.apply(batch("state/4/400", Role::kState, {state}));
  EXPECT_EQ(m.find(0)->state, ObjectState::kInHand);
  // An applied id is never remembered as refused.
  m.remember_rejection("state/4/400", "late");
  EXPECT_TRUE(m.apply(batch("state/4/400", Role::kState, {state})).duplicate);
}

TEST(Memory, AResentFrameIsADuplicateAndAnotherFrameWithItsIdIsRefused) {
  Memory m;
  FrameRecord f;
  f.frame_id = 5;
  f.stamp = 500;
  MemoryUpdate u =
      batch(make_update_id(Role::kReid, 5, 500), Role::kReid, {create(-1, entry("mug", 0))});
  u.frame = f;
  m.apply(u);
  // The same frame again (same id and stamp): its update id repeats, nothing is done again.
  MemoryUpdate resend =
      batch(make_update_id(Role::kReid, 5, 500), Role::kReid, {create(-1, entry("mug", 2))});
  resend.frame = f;
  EXPECT_TRUE(m.apply(resend).duplicate);
  EXPECT_EQ(m.size(), 1u);
  // Another frame that reuses id 5 (another stamp) is refused: frame 5 is already recorded.
  MemoryUpdate other = resend;
  other.update_id = make_update_id(Role::kReid, 5, 600);
  other.frame->stamp = 600;
  EXPECT_THROW(m.apply(other), UpdateRejected);
  EXPECT_EQ(m.size(), 1u);
  EXPECT_EQ(m.version(), 1u);
}

TEST(Memory, RoleMustOwnTheField) {
  Memory m;
  m.apply(batch("u1", Role::kReid, {create(-1, entry("mug", 0))}));
  MemoryOp state;
  state.kind = OpKind::kSetState;
  state.object_id = 0;
  state.state = ObjectState::kInHand;
  try {
    m.apply(batch("u2", Role::kRelations, {state}));
    FAIL();
  } catch (const UpdateRejected& e) {
    EXPECT_NE(std::string(e.what()).find("belongs to role state"), std::string::npos) << e.what();
  }
  EXPECT_EQ(m.find(0)->state, ObjectState::kNormal);
  EXPECT_EQ(m.version(), 1u);
  m.apply(batch("u3", Role::kState, {state}));
  EXPECT_EQ(m.find(0)->state, ObjectState::kInHand);
}

TEST(Memory, StaleReidOpsAreRefusedAndOtherRolesRebased) {
  Memory m;
  m.apply(batch("u1", Role::kReid, {create(-1, entry("mug", 0))}));
  MemoryOp upd;
  upd.kind = OpKind::kUpdate;
  upd.object_id = 0;
  upd.base_revision = 1;
  upd.entry = entry("mug", 0.05);
  m.apply(batch("u2", Role::kReid, {upd}));  // revision 1 -> 2
  upd.entry = entry("mug", 0.5);
  EXPECT_THROW(m.apply(batch("u3", Role::kReid, {upd})), UpdateRejected);  // still says 1
  EXPECT_NEAR(m.find(0)->box.min.x(), 0.05, 1e-12);
  MemoryOp state;
  state.kind = OpKind::kSetState;
  state.object_id = 0;
  state.base_revision = 0;  // old, but STATE is only written by the state role: rebased
  state.state = ObjectState::kOpen;
  m.apply(batch("u4", Role::kState, {state}));
  EXPECT_EQ(m.find(0)->state, ObjectState::kOpen);
  EXPECT_EQ(m.find(0)->revision, 3u);
  // A STATE change does not make reid's view stale: reid ops check the reid revision.
  EXPECT_EQ(m.find(0)->reid_revision, 2u);
  upd.base_revision = 2;
  m.apply(batch("u5", Role::kReid, {upd}));
  EXPECT_NEAR(m.find(0)->box.min.x(), 0.5, 1e-12);
  EXPECT_EQ(m.find(0)->state, ObjectState::kOpen);  // reid does not touch STATE
  EXPECT_EQ(m.find(0)->reid_revision, 4u);
}

TEST(Memory, BatchIsAllOrNothing) {
  Memory m;
  m.apply(batch("u1", Role::kReid, {create(-1, entry("mug", 0))}));
  MemoryOp bad;
  bad.kind = OpKind::kUpdate;
  bad.object_id = 42;  // unknown
  bad.entry = entry("mug", 3);
  EXPECT_THROW(m.apply(batch("u2", Role::kReid, {create(-1, entry("cup", 2)), bad})),
               UpdateRejected);
  EXPECT_EQ(m.size(), 1u);
  EXPECT_EQ(m.next_id(), 1);
  EXPECT_EQ(m.version(), 1u);
  EXPECT_FALSE(m.was_applied("u2"));
  // Non-finite values are bad input, also refused as a whole.
  ObjectEntry nan_box = entry("cup", 2);
  nan_box.box.max.x() = NAN;
  EXPECT_THROW(m.apply(batch("u3", Role::kReid, {create(-1, nan_box)})), InputError);
  ObjectEntry nan_feat = entry("cup", 2);
  nan_feat.obj_feat.values[1] = INFINITY;
  EXPECT_THROW(m.apply(batch("u4", Role::kReid, {create(-1, nan_feat)})), InputError);
  EXPECT_EQ(m.size(), 1u);
}

TEST(Memory, FeatureOfAnotherModelCannotReplaceTheStoredOne) {
  Memory m;
  m.apply(batch("u1", Role::kReid, {create(-1, entry("mug", 0))}));
  MemoryOp upd;
  upd.kind = OpKind::kUpdate;
  upd.object_id = 0;
  upd.base_revision = 1;
  upd.entry = entry("mug", 0);
  upd.entry.obj_feat.model = "other_model";
  EXPECT_THROW(m.apply(batch("u2", Role::kReid, {upd})), FeatureModelMismatch);
}

TEST(Memory, MergeIntoRemovesAndRepointsFramesAndRelations) {
  Memory m;
  m.apply(batch("u1", Role::kReid,
                {create(-1, entry("mug", 0)), create(-2, entry("mug", 0.02)),
                 create(-3, entry("table", 0))}));
  MemoryOp rel;
  rel.kind = OpKind::kSetRelations;
  rel.object_id = 2;
  rel.relations = {{Relation::kUphold, 0}, {Relation::kUphold, 1}};
  m.apply(batch("r1", Role::kRelations, {rel}));
  MemoryOp merge;
  merge.kind = OpKind::kMergeInto;
  merge.object_id = 1;
  merge.base_revision = 1;
  merge.into_id = 0;
  MemoryUpdate u = batch("u2", Role::kReid, {merge});
  FrameRecord f;
  f.frame_id = 5;
  f.visible_ids = {1, 2};
  f.observations = {{0, 1}, {3, 2}};
  u.frame = f;
  const PreparedUpdate p = m.prepare(u);
  ASSERT_EQ(p.merged_into.size(), 1u);
  EXPECT_EQ(p.merged_into[0], std::make_pair(ObjectId(1), ObjectId(0)));
  EXPECT_EQ(p.frame->visible_ids, (std::vector<ObjectId>{0, 2}));
  EXPECT_EQ(p.frame->observations, (std::vector<FrameObservation>{{0, 0}, {3, 2}}));
  m.commit(p);
  EXPECT_EQ(m.find(1), nullptr);
  EXPECT_EQ(m.find(2)->related, (std::vector<RelatedObject>{{Relation::kUphold, 0}}));
  EXPECT_TRUE(m.index().query_box(entry("mug", 0.02).box).size() == 2u);  // 0 and the table
}

TEST(Memory, EarlierFramesFollowAMerge) {
  Memory m;
  MemoryUpdate u =
      batch("u1", Role::kReid, {create(-1, entry("mug", 0)), create(-2, entry("mug", 0.02))});
  FrameRecord f;
  f.frame_id = 1;
  f.visible_ids = {-1, -2};
  f.observations = {{0, -1}, {1, -2}};
  u.frame = f;
  m.apply(u);
  EXPECT_EQ(m.frames()[0].visible_ids, (std::vector<ObjectId>{0, 1}));
  MemoryOp merge;
  merge.kind = OpKind::kMergeInto;
  merge.object_id = 1;
  merge.base_revision = 1;
  merge.into_id = 0;
  m.apply(batch("u2", Role::kReid, {merge}));
  EXPECT_EQ(m.frames()[0].visible_ids, std::vector<ObjectId>{0});
  EXPECT_EQ(m.frames()[0].observations, (std::vector<FrameObservation>{{0, 0}, {1, 0}}));
  // A second record of frame 1 is refused.
  MemoryUpdate again = batch("u3", Role::kReid, {});
  again.frame = f;
  again.frame->visible_ids.clear();
  again.frame->observations.clear();
  EXPECT_THROW(m.apply(again), UpdateRejected);
}

TEST(Memory, RelationsToMissingObjectsAreRefused) {
  Memory m;
  m.apply(batch("u1", Role::kReid, {create(-1, entry("mug", 0))}));
  MemoryOp rel;
  rel.kind = OpKind::kSetRelations;
  rel.object_id = 0;
  rel.relations = {{Relation::kOn, 9}};
  EXPECT_THROW(m.apply(batch("r1", Role::kRelations, {rel})), UpdateRejected);
  rel.relations = {{Relation::kOn, 0}};
  EXPECT_THROW(m.apply(batch("r2", Role::kRelations, {rel})), UpdateRejected);  // itself
}

// What the store would refuse to load (docs/protocol.md, What the store checks on load) is
// refused before it is committed, so an owner never writes a file it cannot restart from.
TEST(Memory, WhatTheStoreWouldNotLoadIsRefusedAtPrepare) {
  Memory m;
  auto refused = [&](const ObjectEntry& e, const std::string& why) {
    try {
      m.prepare(batch("bad", Role::kReid, {create(-1, e)}));
      ADD_FAILURE() << "prepared: " << why;
    } catch (const InputError& err) {
      EXPECT_NE(std::string(err.what()).find(why), std::string::npos) << err.what();
    }
  };
  refused(entry(std::string(kMaxCategoryBytes + 1, 'x'), 0), "has 129 bytes (at most 128)");
  ObjectEntry votes = entry("mug", 0);
  votes.category_votes["cup"] = 0;
  refused(votes, "category 'cup' has 0 votes");
  votes.category_votes = {{"mug", 1}, {"", 2}};
  refused(votes, "vote: category is empty");
  ObjectEntry unnamed = entry("mug", 0);
  unnamed.dino_feat.values = {0.5f, 0.5f};
  refused(unnamed, "dino_feat names no model");
  EXPECT_EQ(m.version(), 0u);
  // A category of exactly the bound is fine.
  m.apply(batch("ok", Role::kReid, {create(-1, entry(std::string(kMaxCategoryBytes, 'x'), 0))}));
  EXPECT_EQ(m.size(), 1u);

  // A frame record's observation names an object that exists.
  MemoryUpdate u = batch("f1", Role::kReid, {});
  FrameRecord f;
  f.frame_id = 1;
  f.stamp = 1;
  f.observations = {{0, 42}};
  u.frame = f;
  EXPECT_THROW(m.prepare(u), UpdateRejected);
}

TEST(Memory, SnapshotLoadRoundTrip) {
  Memory m;
  m.apply(batch("u1", Role::kReid, {create(-1, entry("mug", 0)), create(-2, entry("cup", 1))}));
  Memory copy;
  copy.load(m.snapshot());
  EXPECT_EQ(copy.size(), 2u);
  EXPECT_EQ(copy.version(), 1u);
  EXPECT_EQ(copy.next_id(), 2);
  EXPECT_TRUE(copy.was_applied("u1"));
  EXPECT_EQ(copy.find(1)->category, "cup");
}

}  // namespace
}  // namespace pom
