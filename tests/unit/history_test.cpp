// The memory's history: change points of box, STATE, relations, presence, dynamic flag
// (docs/algorithms.md, History), kept by the memory and the SQLite store.
#include "pom/memory/history.hpp"

#include <gtest/gtest.h>

#include "pom/memory/memory.hpp"
#include "pom/memory/object_store.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

constexpr StampNs kSecond = 1'000'000'000;

Aabb box_at(double x) { return {{x, 0, 0}, {x + 0.1, 0.1, 0.1}}; }

// A reid batch of frame `frame` (stamp = frame seconds) with `ops`.
MemoryUpdate reid(FrameId frame, std::vector<MemoryOp> ops) {
  MemoryUpdate u;
  u.update_id = make_update_id(Role::kReid, frame, frame * kSecond);
  u.role = Role::kReid;
  u.ops = std::move(ops);
  FrameRecord r;
  r.frame_id = frame;
  r.stamp = frame * kSecond;
  u.frame = r;
  return u;
}

MemoryOp create(ObjectId placeholder, const std::string& category, const Aabb& box) {
  MemoryOp op;
  op.kind = OpKind::kCreate;
  op.object_id = placeholder;
  op.entry.category = category;
  op.entry.category_votes[category] = 1;
  op.entry.box = box;
  return op;
}

MemoryOp move(const Memory& m, ObjectId id, const Aabb& box) {
  MemoryOp op;
  op.kind = OpKind::kUpdate;
  op.object_id = id;
  op.base_revision = m.find(id)->reid_revision;
  op.entry = *m.find(id);
  op.entry.box = box;
  return op;
}

MemoryUpdate set_state(const Memory& m, ObjectId id, ObjectState s, FrameId frame) {
  MemoryUpdate u;
  u.update_id = make_update_id(Role::kState, frame, frame * kSecond);
  u.role = Role::kState;
  MemoryOp op;
  op.kind = OpKind::kSetState;
  op.object_id = id;
  op.base_revision = m.find(id)->revision;
  op.state = s;
  u.ops = {op};
  return u;
}

// A fridge opened at frame 10 and closed at 20; a mug carried from x = 0 to x = 2 at frame 15
// (small drifts of its average box at frames 5 and 6 record nothing).
Memory kitchen(ObjectStore* store = nullptr) {
  Memory m;
  auto apply = [&](const MemoryUpdate& u) {
    const PreparedUpdate p = m.prepare(u);
    if (store) store->commit(p);
    m.commit(p);
  };
  apply(reid(0, {create(-1, "fridge", box_at(5)), create(-2, "mug", box_at(0))}));
  apply(reid(5, {move(m, 1, box_at(0.01))}));
  apply(reid(6, {move(m, 1, box_at(0.02))}));
  apply(reid(10, {}));
  apply(set_state(m, 0, ObjectState::kOpen, 10));
  apply(reid(15, {move(m, 1, box_at(2))}));
  apply(reid(20, {}));
  apply(set_state(m, 0, ObjectState::kClose, 20));
  apply(reid(30, {}));
  return m;
}

TEST(History, StateSegmentsAnswerWhenTheFridgeWasLastOpen) {
  const Memory m = kitchen();
  const auto states = m.history().segments(0, HistoryField::kState);
  ASSERT_EQ(states.size(), 3u);
  EXPECT_EQ(states[0].value, "normal");
  EXPECT_EQ(states[1].value, "open");
  EXPECT_EQ(states[1].from_frame, 10);
  EXPECT_EQ(states[1].to_frame, 20);
  EXPECT_EQ(states[2].value, "close");
  EXPECT_EQ(states[2].to_frame, -1);  // still so
  const auto open = m.history().last_time(0, HistoryField::kState, "open");
  ASSERT_TRUE(open);
  EXPECT_EQ(open->from_stamp, 10 * kSecond);
  EXPECT_EQ(open->to_stamp, 20 * kSecond);
  EXPECT_FALSE(m.history().last_time(0, HistoryField::kState, "in hand"));
}

TEST(History, WhereWasTheMugAtT) {
  const Memory m = kitchen();
  const auto boxes = m.history().segments(1, HistoryField::kBox);
  ASSERT_EQ(boxes.size(), 2u) << "moves under box_step_m (5 cm) are not change points";
  auto where = [&](StampNs t) {
    return box_from_history_value(*m.history().value_at(1, HistoryField::kBox, t)).center().x();
  };
  EXPECT_NEAR(where(3 * kSecond), 0.05, 1e-3);
  EXPECT_NEAR(where(14 * kSecond), 0.05, 1e-3);
  EXPECT_NEAR(where(15 * kSecond), 2.05, 1e-3);
  EXPECT_NEAR(where(100 * kSecond), 2.05, 1e-3);
  EXPECT_FALSE(m.history().value_at(1, HistoryField::kBox, -1));
}

TEST(History, RemovalEndsEverySegmentAndMergesSayIntoWhat) {
  Memory m = kitchen();
  MemoryOp merge;
  merge.kind = OpKind::kMergeInto;
  merge.object_id = 1;
  merge.base_revision = m.find(1)->reid_revision;
  merge.into_id = 0;
  m.apply(reid(40, {merge}));
  const auto presence = m.history().segments(1, HistoryField::kPresence);
  ASSERT_EQ(presence.size(), 2u);
  EXPECT_EQ(presence[0].value, "confirmed");
  EXPECT_EQ(presence[1].value, "merged into 0");
  EXPECT_EQ(m.history().segments(1, HistoryField::kBox).back().to_frame, 40);
}

TEST(History, TheStoreKeepsItAcrossARestart) {
  const test::TempDir dir("history");
  const std::string path = dir / "memory.db";
  Memory before;
  {
    ObjectStore store(path);
    before = kitchen(&store);
  }
  ObjectStore store(path);
  Memory after;
  after.load(store.load());
  EXPECT_EQ(after.history().events(), before.history().events());
  ASSERT_TRUE(after.history().last_time(0, HistoryField::kState, "open"));
  // SQL over the table, as a tool would ask it.
  const auto rows = store.query(
      "SELECT frame_id FROM object_history WHERE object_id = 0 AND field = 'state' AND "
      "value = 'open' ORDER BY stamp_ns DESC LIMIT 1");
  ASSERT_EQ(rows.size(), 2u);  // header + one row
  EXPECT_EQ(rows[1][0], "10");
}

}  // namespace
}  // namespace pom
