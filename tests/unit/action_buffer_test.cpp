// The action buffer of Appendix D inside the consistency protocol: a record_action op is
// validated by Memory::prepare (objects exist, text bounded, state role only), kept by commit,
// written by the store in the same transaction as the STATE change, loaded back after a
// reopen, created by the upgrade of an older store, and applied once per update id.

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "pom/memory/errors.hpp"
#include "pom/memory/object_store.hpp"
#include "pom/memory/store_reader.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

MemoryUpdate two_objects() {
  MemoryUpdate u;
  u.update_id = "reid/0/0";
  for (ObjectId ph : {-1, -2}) {
    MemoryOp op;
    op.kind = OpKind::kCreate;
    op.object_id = ph;
    op.entry.category = ph == -1 ? "mug" : "counter";
    op.entry.box = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.1, 0.1, 0.1)};
    u.ops.push_back(op);
  }
  return u;
}

ActionRecord pick(FrameId frame) {
  ActionRecord a;
  a.stamp = 12'400'000'000 + frame;
  a.frame = frame;
  a.verb = "pick";
  a.state = ObjectState::kInHand;
  a.object_ids = {0, 1};
  a.narration = "#C C picks the mug from the counter";
  a.decided_by = ActionSource::kVlm;
  a.state_by = ActionSource::kRules;
  return a;
}

// The STATE change and its action, as pom_vlm_state sends them.
MemoryUpdate state_with_action(FrameId frame, const ActionRecord& a) {
  MemoryUpdate u;
  u.update_id = make_update_id(Role::kState, frame, a.stamp);
  u.role = Role::kState;
  MemoryOp set;
  set.kind = OpKind::kSetState;
  set.object_id = 0;
  set.state = a.state;
  MemoryOp rec;
  rec.kind = OpKind::kRecordAction;
  rec.action = a;
  u.ops = {set, rec};
  return u;
}

// As the owner does: prepare, the store's transaction, then the memory.
void apply(ObjectStore& store, Memory& m, const std::vector<MemoryUpdate>& updates) {
  for (const MemoryUpdate& u : updates) {
    const PreparedUpdate p = m.prepare(u);
    store.commit(p);
    m.commit(p);
  }
}

TEST(ActionBuffer, PrepareKeepsTheActionAndCommitAppendsIt) {
  Memory m;
  m.apply(two_objects());
  const PreparedUpdate p = m.prepare(state_with_action(186, pick(186)));
  ASSERT_EQ(p.actions.size(), 1u);
  ASSERT_EQ(p.upserts.size(), 1u);  // the STATE change; the action touches no entry
  EXPECT_EQ(p.upserts[0].id, 0);
  EXPECT_TRUE(m.actions().empty());  // prepare changes nothing
  m.commit(p);
  ASSERT_EQ(m.actions().size(), 1u);
  EXPECT_EQ(m.actions()[0], pick(186));
  EXPECT_EQ(m.find(0)->state, ObjectState::kInHand);
  EXPECT_EQ(m.find(1)->revision, 1u);  // named by the action, not changed by it
  // The snapshot carries the buffer to another memory.
  Memory copy;
  copy.load(m.snapshot());
  EXPECT_EQ(copy.actions(), m.actions());
}

TEST(ActionBuffer, PrepareRefusesABadActionAndTheWholeBatch) {
  Memory m;
  m.apply(two_objects());
  auto refused = [&](ActionRecord a, Role role = Role::kState) {
    MemoryUpdate u = state_with_action(5, a);
    u.role = role;
    if (role != Role::kState) u.ops.erase(u.ops.begin());
    try {
      m.prepare(u);
    } catch (const UpdateRejected& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  ActionRecord a = pick(5);
  a.object_ids = {0, 7};
  EXPECT_NE(refused(a).find("object 7, which does not exist"), std::string::npos) << refused(a);
  a.object_ids = {};
  EXPECT_NE(refused(a).find("object_ids is empty"), std::string::npos);
  a.object_ids = {0, 0};
  EXPECT_NE(refused(a).find("twice"), std::string::npos);
  a = pick(5);
  a.narration.assign(kMaxActionText + 1, 'x');
  EXPECT_NE(refused(a).find("action.narration has"), std::string::npos);
  a = pick(5);
  a.verb.clear();
  EXPECT_NE(refused(a).find("action.verb"), std::string::npos);
  a = pick(5);
  a.stamp = -1;
  EXPECT_NE(refused(a).find("action.stamp"), std::string::npos);
  EXPECT_NE(refused(pick(5), Role::kRelations).find("belongs to role state"), std::string::npos);
  EXPECT_TRUE(m.actions().empty());
  EXPECT_EQ(m.find(0)->state, ObjectState::kNormal);  // the set_state of a refused batch
}

TEST(ActionBuffer, TheStoreWritesTheActionWithTheStateAndLoadsItBack) {
  test::TempDir dir("actions");
  const std::string db = (dir.path / "memory.db").string();
  Memory m;
  {
    ObjectStore store(db);
    apply(store, m, {two_objects(), state_with_action(186, pick(186))});
    // A resent update is applied once: no second row.
    EXPECT_TRUE(m.prepare(state_with_action(186, pick(186))).duplicate);
    apply(store, m, {state_with_action(186, pick(186))});
    EXPECT_EQ(m.actions().size(), 1u);
  }
  ObjectStore reopened(db);
  const MemorySnapshot s = reopened.load();
  ASSERT_EQ(s.actions.size(), 1u);
  EXPECT_EQ(s.actions[0], pick(186));
  EXPECT_EQ(s.entries[0].state, ObjectState::kInHand);
  StoreReader reader(db);
  const auto rows = reader.query(
      "SELECT update_id, verb, state, object_ids, decided_by, state_by, success FROM actions", 10,
      1);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1], (std::vector<std::string>{"state/186/12400000186", "pick", "in hand", "[0,1]",
                                               "vlm", "rules", "unchecked"}));
  // SQL reaches the object acted on directly and the others with json_extract.
  EXPECT_EQ(reader.query("SELECT count(*) FROM actions WHERE object_id = 0", 10, 1)[1][0], "1");
  EXPECT_EQ(reader.query("SELECT json_extract(object_ids, '$[1]') FROM actions", 10, 1)[1][0], "1");
  EXPECT_EQ(reader.load().actions, s.actions);
  // save() writes the buffer of a snapshot.
  ObjectStore other((dir.path / "saved.db").string());
  other.save(s);
  EXPECT_EQ(other.load().actions, s.actions);
}

// Makes `db` look like an older store: `sql` run on it.
void age(const std::string& db, const char* sql) {
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(raw, sql, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(raw);
  sqlite3_close(raw);
}

TEST(ActionBuffer, OlderStoresGetTheTableOnOpen) {
  test::TempDir dir("actions_upgrade");
  // Version 2: neither keyframes nor actions.
  const std::string v2 = (dir.path / "v2.db").string();
  { ObjectStore store(v2); }
  age(v2,
      "DROP TABLE keyframes; DROP TABLE actions; "
      "UPDATE meta SET value = '2' WHERE key = 'schema_version'");
  {
    StoreReader before(v2);  // a reader reads it as it is: no actions
    EXPECT_TRUE(before.load().actions.empty());
  }
  // Version 3 as written before the action buffer.
  const std::string v3 = (dir.path / "v3.db").string();
  { ObjectStore store(v3); }
  age(v3, "DROP TABLE actions");
  for (const std::string& db : {v2, v3}) {
    Memory m;
    {
      ObjectStore store(db);
      apply(store, m, {two_objects(), state_with_action(3, pick(3))});
    }
    StoreReader reader(db);
    EXPECT_EQ(reader.query("SELECT value FROM meta WHERE key = 'schema_version'", 10, 1)[1][0],
              "3");
    EXPECT_EQ(reader.load().actions, m.actions()) << db;
  }
}

}  // namespace
}  // namespace pom
