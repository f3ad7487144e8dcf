#include "pom/memory/state_rules.hpp"

#include <gtest/gtest.h>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

MemoryOp create(ObjectId ph, const std::string& cat, double x, FrameId seen) {
  MemoryOp op;
  op.kind = OpKind::kCreate;
  op.object_id = ph;
  op.entry.category = cat;
  op.entry.category_votes[cat] = 1;
  op.entry.box = {Eigen::Vector3d(x, 0, 0), Eigen::Vector3d(x + 0.1, 0.1, 0.1)};
  op.entry.last_seen_frame = seen;
  return op;
}

Memory scene() {
  Memory m;
  MemoryUpdate u;
  u.update_id = "u";
  u.ops = {create(-1, "mug", 0, 3), create(-2, "mug", 2, 9), create(-3, "fridge", 5, 9),
           create(-4, "book", 1, 4)};
  m.apply(u);
  return m;
}

TEST(StateRules, ParsesLavilaNarrations) {
  const Narration n = parse_narration("#C C picks the mug from the counter");
  EXPECT_EQ(n.verb, "pick");
  EXPECT_EQ(n.objects, (std::vector<std::string>{"mug", "counter"}));
  EXPECT_EQ(parse_narration("#C C closes the fridge.").verb, "close");
  EXPECT_EQ(parse_narration("#C C places the book on a shelf").objects,
            (std::vector<std::string>{"book", "shelf"}));
}

TEST(StateRules, NarrationsAreHeldToTheNounAndCountBounds) {
  auto error = [](const Narration& n) {
    try {
      check_narration(n, "narrations.jsonl:3");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  Narration n = parse_narration("#C C picks the mug from the counter");
  EXPECT_EQ(error(n), "");
  n.objects.push_back(std::string(128, 'm'));
  EXPECT_EQ(error(n), "");
  n.objects.back() = std::string(10 << 20, 'm');  // a 10 MB noun
  EXPECT_NE(error(n).find("narrations.jsonl:3: object noun 2: category 'mmmm"), std::string::npos);
  EXPECT_NE(error(n).find("has 10485760 bytes (at most 128)"), std::string::npos);
  n.objects.back() = "";
  EXPECT_EQ(error(n), "narrations.jsonl:3: object noun 2: category is empty");
  n.objects.assign(17, "mug");
  EXPECT_EQ(error(n), "narrations.jsonl:3: 17 object nouns (at most 16)");
  n.objects.clear();
  n.object_ids.assign(17, 1);
  EXPECT_EQ(error(n), "narrations.jsonl:3: 17 object ids (at most 16)");
}

TEST(StateRules, VerbsSetTheStateOfTheMostRecentlySeenObject) {
  Memory m = scene();
  auto pick = state_from_narration(parse_narration("#C C picks the mug from the counter"), m);
  ASSERT_TRUE(pick);
  EXPECT_EQ(pick->first, 1);  // the mug seen at frame 9, not the one at frame 3
  EXPECT_EQ(pick->second, ObjectState::kInHand);
  EXPECT_EQ(state_from_narration(parse_narration("#C C opens the fridge"), m)->second,
            ObjectState::kOpen);
  EXPECT_EQ(state_from_narration(parse_narration("#C C shuts the fridge"), m)->second,
            ObjectState::kClose);
  EXPECT_EQ(state_from_narration(parse_narration("#C C puts the books down"), m)->second,
            ObjectState::kNormal);
  EXPECT_FALSE(state_from_narration(parse_narration("#C C looks at the mug"), m));  // no rule
  EXPECT_FALSE(state_from_narration(parse_narration("#C C opens the oven"), m));    // no oven
}

TEST(StateRules, UpdateGoesThroughTheMemoryAsTheStateRole) {
  Memory m = scene();
  Narration n = parse_narration("#C C opens the fridge");
  n.frame = 10;
  const MemoryUpdate u = state_update_from_narration(n, m);
  ASSERT_EQ(u.ops.size(), 2u);  // the STATE and the action buffer's entry, in one batch
  EXPECT_EQ(u.role, Role::kState);
  EXPECT_EQ(u.ops[0].kind, OpKind::kSetState);
  EXPECT_EQ(u.ops[1].kind, OpKind::kRecordAction);
  m.apply(u);
  EXPECT_EQ(m.find(2)->state, ObjectState::kOpen);
  n.frame = 11;
  const MemoryUpdate again = state_update_from_narration(n, m);  // already open
  ASSERT_EQ(again.ops.size(), 1u);                               // the action is still recorded
  EXPECT_EQ(again.ops[0].kind, OpKind::kRecordAction);
  m.apply(again);
  ASSERT_EQ(m.actions().size(), 2u);
  EXPECT_EQ(m.actions()[1].frame, 11);
  EXPECT_EQ(m.actions()[1].verb, "open");
  EXPECT_EQ(m.actions()[1].object_ids, (std::vector<ObjectId>{2}));
  EXPECT_EQ(m.actions()[1].decided_by, ActionSource::kRules);
  EXPECT_EQ(m.actions()[1].success, ActionSuccess::kUnchecked);
  EXPECT_TRUE(state_update_from_narration(parse_narration("#C C looks at the mug"), m).ops.empty());
}

// A confirmed fridge starts closed, once, through the state role; other objects, tentative
// ones and ones a narration already set keep their STATE.
TEST(StateRules, AppliancesWithADoorStartClosed) {
  Memory m = scene();
  const InitialStateConfig config;
  for (ObjectId mug : {0, 1, 3}) EXPECT_FALSE(initial_state_update(*m.find(mug), config, 1));
  ObjectEntry fridge = *m.find(2);
  fridge.first_seen_frame = 9;
  fridge.first_seen_stamp = 900;
  const std::optional<MemoryUpdate> u = initial_state_update(fridge, config, m.version());
  ASSERT_TRUE(u);
  EXPECT_EQ(u->update_id, "state/9/900/initial-2");
  EXPECT_EQ(u->role, Role::kState);
  ASSERT_EQ(u->ops.size(), 1u);
  EXPECT_EQ(u->ops[0].kind, OpKind::kSetState);
  EXPECT_EQ(u->ops[0].state, ObjectState::kClose);
  m.apply(*u);
  EXPECT_EQ(m.find(2)->state, ObjectState::kClose);
  EXPECT_TRUE(m.actions().empty());  // a prior, not an action
  EXPECT_TRUE(m.apply(*u).duplicate);
  EXPECT_FALSE(initial_state_update(*m.find(2), config, m.version()));  // not normal any more

  fridge.state = ObjectState::kNormal;
  fridge.status = TrackStatus::kTentative;
  EXPECT_FALSE(initial_state_update(fridge, config, 1));
  fridge.status = TrackStatus::kConfirmed;
  fridge.category = "Fridges";  // names_category: case and plural
  EXPECT_TRUE(initial_state_update(fridge, config, 1));
  EXPECT_FALSE(initial_state_update(fridge, InitialStateConfig{{}}, 1));  // the paper: none

  InitialStateConfig bad;
  bad.starts_closed = {"fridge", ""};
  try {
    bad.validate();
    ADD_FAILURE() << "an empty category was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("state.starts_closed item 1"), std::string::npos)
        << e.what();
  }
}

TEST(StateRules, TheAgentsOwnActionNamesItsTargetAndIsTakenAsSuccessful) {
  Memory m = scene();
  Narration n = parse_narration("#C C picks the mug");
  n.frame = 12;
  n.object_ids = {0};  // the older mug, which the rules would not pick
  const auto d = decide_by_rules(n, m);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->object_ids, (std::vector<ObjectId>{0}));
  EXPECT_EQ(d->decided_by, ActionSource::kAgent);
  EXPECT_EQ(d->success, ActionSuccess::kAssumed);
  m.apply(action_update(n, *d, m));
  EXPECT_EQ(m.find(0)->state, ObjectState::kInHand);
  n.object_ids = {42};
  EXPECT_FALSE(decide_by_rules(n, m));  // not in the memory
}

TEST(StateRules, AFailedActionIsRecordedWithoutChangingState) {
  Memory m = scene();
  Narration n = parse_narration("#C C opens the fridge");
  ActionDecision d;
  d.object_ids = {2};
  d.state = ObjectState::kOpen;
  d.decided_by = ActionSource::kAgent;
  d.success = ActionSuccess::kNo;
  const MemoryUpdate u = action_update(n, d, m);
  ASSERT_EQ(u.ops.size(), 1u);
  EXPECT_EQ(u.ops[0].kind, OpKind::kRecordAction);
  m.apply(u);
  EXPECT_EQ(m.find(2)->state, ObjectState::kNormal);
  EXPECT_EQ(m.actions().back().success, ActionSuccess::kNo);
}

TEST(StateRules, ThePickRecordsTheReceptacleItWasOn) {
  Memory m = scene();
  MemoryUpdate rel;
  rel.update_id = "rel";
  rel.role = Role::kRelations;
  MemoryOp op;
  op.kind = OpKind::kSetRelations;
  op.object_id = 1;
  op.relations = {{Relation::kIn, 2}};
  rel.ops = {op};
  m.apply(rel);
  const auto d = decide_by_rules(parse_narration("#C C takes the mug from the fridge"), m);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->object_ids, (std::vector<ObjectId>{1, 2}));
}

TEST(StateRules, TwoMugsInViewThePickTakesTheOneLookedAtAndThePutDownTheOneInHand) {
  // Both seen in the same frame: one near the middle of the view, one at its edge.
  Memory m;
  MemoryUpdate u;
  u.update_id = "u";
  u.ops = {create(-1, "mug", 0, 9), create(-2, "mug", 2, 9)};
  u.ops[0].entry.seen_from_camera = {0.6, 0.1, 1.0};    // off to the right
  u.ops[1].entry.seen_from_camera = {0.02, 0.05, 1.2};  // in the middle
  m.apply(u);
  const auto pick = state_from_narration(parse_narration("#C C picks the mug from the table"), m);
  ASSERT_TRUE(pick);
  EXPECT_EQ(pick->first, 1);
  EXPECT_EQ(pick->second, ObjectState::kInHand);
  m.apply(state_update_from_narration(parse_narration("#C C picks the mug from the table"), m));
  ASSERT_EQ(m.find(1)->state, ObjectState::kInHand);
  // The next pick cannot be the mug already in hand; the put-down is the one in hand, even when
  // the other one is nearer the middle of the view.
  const auto second = state_from_narration(parse_narration("#C C picks the mug"), m);
  ASSERT_TRUE(second);
  EXPECT_EQ(second->first, 0);
  const auto put = state_from_narration(parse_narration("#C C places the mug on the shelf"), m);
  ASSERT_TRUE(put);
  EXPECT_EQ(put->first, 1);
  EXPECT_EQ(put->second, ObjectState::kNormal);
}

TEST(StateRules, ThePickTakesTheObjectOnTheNamedReceptacleAndThePutDownTheCarriedOne) {
  // Mug 0 on the counter (id 2), mug 1 on the table (id 3); mug 1 was seen last and nearer the
  // middle of the view, but the narration says where the mug is picked from.
  Memory m;
  MemoryUpdate u;
  u.update_id = "u";
  u.ops = {create(-1, "mug", 0, 5), create(-2, "mug", 2, 9), create(-3, "counter", 0, 5),
           create(-4, "table", 2, 9)};
  u.ops[0].entry.seen_from_camera = {0.5, 0.2, 1.0};
  u.ops[1].entry.seen_from_camera = {0.0, 0.0, 1.0};
  m.apply(u);  // ids 0..3
  MemoryUpdate rel;
  rel.update_id = "rel";
  rel.role = Role::kRelations;
  auto set = [&](ObjectId id, Relation r, ObjectId other) {
    MemoryOp op;
    op.kind = OpKind::kSetRelations;
    op.object_id = id;
    op.relations = {{r, other}};
    rel.ops.push_back(op);
  };
  set(0, Relation::kOn, 2);
  set(1, Relation::kOn, 3);
  set(2, Relation::kUphold, 0);
  set(3, Relation::kUphold, 1);
  m.apply(rel);
  const auto pick = state_from_narration(parse_narration("#C C picks the mug from the counter"), m);
  ASSERT_TRUE(pick);
  EXPECT_EQ(pick->first, 0);
  const auto other = state_from_narration(parse_narration("#C C picks the mug from the table"), m);
  ASSERT_TRUE(other);
  EXPECT_EQ(other->first, 1);
  // Mug 1 is marked in hand (a wrong pick), mug 0 is the one seen moving with the camera: the
  // put-down is mug 0's.
  m.apply(state_update_from_narration(parse_narration("#C C picks the mug from the table"), m));
  ASSERT_EQ(m.find(1)->state, ObjectState::kInHand);
  MemoryUpdate carry;
  carry.update_id = "carry";
  MemoryOp op;
  op.kind = OpKind::kUpdate;
  op.object_id = 0;
  op.base_revision = m.find(0)->reid_revision;
  op.entry = *m.find(0);
  op.entry.carried = true;
  carry.ops = {op};
  m.apply(carry);
  const auto put = state_from_narration(parse_narration("#C C places the mug on the table"), m);
  ASSERT_TRUE(put);
  EXPECT_EQ(put->first, 0);
}

}  // namespace
}  // namespace pom
