// ObjectStore: the SQLite persistence of the memory (docs/protocol.md; docs/algorithms.md, F).

#include "pom/memory/object_store.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <stdlib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "pom/memory/errors.hpp"
#include "pom/memory/limits.hpp"
#include "pom/memory/memory.hpp"
#include "pom/memory/store_reader.hpp"
#include "store_dump.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

namespace fs = std::filesystem;

// A fresh folder, removed with everything in it at the end of the test.
using test::dump;
using test::TempDir;

Feature make_feature(const std::string& model, std::size_t dim, float seed) {
  Feature f;
  f.model = model;
  for (std::size_t i = 0; i < dim; ++i) f.values.push_back(seed / float(i + 3) - 0.1f * float(i));
  return f;
}

// An entry with every field set to something that is not a default.
ObjectEntry make_entry(ObjectId id, const std::string& category) {
  ObjectEntry e;
  e.id = id;
  e.category = category;
  e.category_votes = {{category, 5 + int(id)}, {"other thing", 2}};
  e.state = static_cast<ObjectState>(id % 4);
  e.box.min = {0.1 * double(id), 1.0 / 3.0, -2.5e-7};
  e.box.max = {0.1 * double(id) + 0.7, 2.0 / 3.0, 1e300};
  e.obj_feat = make_feature("onnx:clip-vit-b32", 8, 1.0f + float(id));
  e.dino_feat = make_feature("onnx:dinov2-s", 6, 2.0f + float(id));
  e.ctx_feat = make_feature("onnx:clip-vit-b32", 8, 3.0f + float(id));
  // Values a text encoding would mangle: negative zero, a denormal, the extremes.
  e.obj_feat.values[0] = -0.0f;
  e.obj_feat.values[1] = std::numeric_limits<float>::denorm_min();
  e.obj_feat.values[2] = std::numeric_limits<float>::max();
  e.obj_feat.values[3] = std::nextafter(1.0f, 2.0f);
  e.dynamic = id % 2 == 1;
  e.observation_count = 40 + std::uint32_t(id);
  e.box_observation_count = 7 + std::uint32_t(id);
  e.first_seen_frame = 10 + id;
  e.last_seen_frame = 90 + id;
  e.first_seen_stamp = 1'700'000'000'123'456'789LL + id;
  e.last_seen_stamp = 1'700'000'009'987'654'321LL + id;
  e.revision = 1;  // a new object (a store refuses revisions above its memory version)
  return e;
}

FrameRecord make_frame(FrameId id, std::vector<ObjectId> visible) {
  FrameRecord f;
  f.frame_id = id;
  f.stamp = 1'700'000'000'000'000'000LL + id * 33'333'333LL;
  f.pose = Pose::from_tum(0.1 * double(id), -1.0 / 7.0, 1.5, 0.1, -0.2, 0.3, 0.9);
  f.ctx_feat = make_feature("onnx:clip-vit-b32", 8, 0.5f * float(id));
  for (std::size_t k = 0; k < visible.size(); ++k) {
    f.observations.push_back({int(2 * k), visible[k]});  // detection 2k became visible[k]
  }
  f.visible_ids = std::move(visible);
  return f;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_feature(const Feature& got, const Feature& want, const std::string& what) {
  EXPECT_EQ(got.model, want.model) << what;
  EXPECT_TRUE(same_bits(got.values, want.values)) << what << ": values differ";
}

void expect_entry(const ObjectEntry& got, const ObjectEntry& want) {
  const std::string what = "object " + std::to_string(want.id);
  EXPECT_EQ(got.id, want.id) << what;
  EXPECT_EQ(got.category, want.category) << what;
  EXPECT_EQ(got.category_votes, want.category_votes) << what;
  EXPECT_EQ(got.state, want.state) << what;
  EXPECT_EQ(got.related, want.related) << what;
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(same_bits(got.box.min[k], want.box.min[k])) << what << " box.min " << k;
    EXPECT_TRUE(same_bits(got.box.max[k], want.box.max[k])) << what << " box.max " << k;
  }
  expect_feature(got.obj_feat, want.obj_feat, what + " obj_feat");
  expect_feature(got.dino_feat, want.dino_feat, what + " dino_feat");
  expect_feature(got.ctx_feat, want.ctx_feat, what + " ctx_feat");
  EXPECT_EQ(got.dynamic, want.dynamic) << what;
  EXPECT_EQ(got.observation_count, want.observation_count) << what;
  EXPECT_EQ(got.box_observation_count, want.box_observation_count) << what;
  EXPECT_EQ(got.first_seen_frame, want.first_seen_frame) << what;
  EXPECT_EQ(got.last_seen_frame, want.last_seen_frame) << what;
  EXPECT_EQ(got.first_seen_stamp, want.first_seen_stamp) << what;
  EXPECT_EQ(got.last_seen_stamp, want.last_seen_stamp) << what;
  EXPECT_EQ(got.revision, want.revision) << what;
}

void expect_frame(const FrameRecord& got, const FrameRecord& want) {
  const std::string what = "frame " + std::to_string(want.frame_id);
  EXPECT_EQ(got.frame_id, want.frame_id) << what;
  EXPECT_EQ(got.stamp, want.stamp) << what;
  for (int k = 0; k < 3; ++k) EXPECT_TRUE(same_bits(got.pose.t[k], want.pose.t[k])) << what;
  // R goes through a quaternion: exact to rounding only.
  EXPECT_LT((got.pose.R - want.pose.R).cwiseAbs().maxCoeff(), 1e-12) << what;
  expect_feature(got.ctx_feat, want.ctx_feat, what + " ctx_feat");
  EXPECT_EQ(got.visible_ids, want.visible_ids) << what;
  EXPECT_EQ(got.observations, want.observations) << what;
}

void expect_snapshot(const MemorySnapshot& got, const MemorySnapshot& want) {
  ASSERT_EQ(got.entries.size(), want.entries.size());
  for (std::size_t i = 0; i < want.entries.size(); ++i)
    expect_entry(got.entries[i], want.entries[i]);
  ASSERT_EQ(got.frames.size(), want.frames.size());
  for (std::size_t i = 0; i < want.frames.size(); ++i) expect_frame(got.frames[i], want.frames[i]);
  EXPECT_EQ(got.version, want.version);
  EXPECT_EQ(got.next_id, want.next_id);
  EXPECT_EQ(got.applied_update_ids, want.applied_update_ids);
}

PreparedUpdate make_batch(const std::string& id, std::uint64_t version, ObjectId next_id) {
  PreparedUpdate p;
  p.update_id = id;
  p.new_version = version;
  p.next_id = next_id;
  return p;
}

// The journal mode as another connection sees it (it is stored in the file).
std::string journal_mode(const std::string& path) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &s, nullptr);
  std::string mode;
  if (sqlite3_step(s) == SQLITE_ROW)
    mode = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
  sqlite3_finalize(s);
  sqlite3_close(db);
  return mode;
}

std::string scalar(const ObjectStore& store, const std::string& sql) {
  const auto rows = store.query(sql);
  EXPECT_EQ(rows.size(), 2u) << sql;
  return rows.size() == 2 && !rows[1].empty() ? rows[1][0] : "";
}

// The memory of the round-trip tests: three objects in two frames.
MemorySnapshot three_objects() {
  MemorySnapshot s;
  s.entries = {make_entry(0, "table"), make_entry(1, "mug"), make_entry(2, "chair")};
  // Relations name objects of the memory (the store refuses others); 2 has none.
  s.entries[0].related = {{Relation::kUphold, 1}};
  s.entries[1].related = {{Relation::kOn, 0}, {Relation::kContain, 2}};
  s.entries[1].dino_feat = {};  // and one with an unset slot
  s.frames = {make_frame(10, {0, 1}), make_frame(20, {0, 1, 2})};
  s.frames[1].ctx_feat = {};  // a frame without a ctx feature
  s.version = 2;
  s.next_id = 3;
  s.applied_update_ids = {"reid-10", "reid-20"};
  return s;
}

// The same memory, written the way the owner writes it: batch by batch.
void commit_three_objects(ObjectStore& store) {
  const MemorySnapshot s = three_objects();
  PreparedUpdate a = make_batch("reid-10", 1, 2);
  a.upserts = {s.entries[0], s.entries[1]};
  a.assigned = {{-1, 0}, {-2, 1}};
  a.frame = s.frames[0];
  store.commit(a);
  PreparedUpdate b = make_batch("reid-20", 2, 3);
  b.upserts = {s.entries[2]};
  b.frame = s.frames[1];
  store.commit(b);
}

TEST(ObjectStore, CommittedBatchesRoundTripBitExactly) {
  ObjectStore store(":memory:");
  commit_three_objects(store);
  expect_snapshot(store.load(), three_objects());
}

TEST(ObjectStore, ReopenedFileHoldsTheSameMemory) {
  TempDir dir("object_store");
  const std::string path = dir / "memory.db";
  {
    ObjectStore store(path);
    commit_three_objects(store);
  }
  ObjectStore reopened(path);
  EXPECT_EQ(reopened.path(), path);
  expect_snapshot(reopened.load(), three_objects());
  EXPECT_EQ(journal_mode(path), "wal");
}

TEST(ObjectStore, SaveReplacesEverything) {
  TempDir dir("object_store");
  const std::string path = dir / "memory.db";
  ObjectStore store(path);
  commit_three_objects(store);

  MemorySnapshot other;
  other.entries = {make_entry(5, "lamp")};
  other.frames = {make_frame(3, {5})};
  other.version = 17;
  other.next_id = 9;
  other.applied_update_ids = {"z-last", "a-first"};  // order is kept, not sorted
  store.save(other);
  expect_snapshot(store.load(), other);
  EXPECT_EQ(scalar(store, "SELECT count(*) FROM Objects_Frames"), "1");

  // And back; save(load()) keeps the memory (the pose quaternion may move by an ulp).
  store.save(three_objects());
  store.save(store.load());
  expect_snapshot(StoreReader(path).load(), three_objects());  // through another connection
}

TEST(ObjectStore, PaperTablesHaveExactlyThePapersColumns) {
  ObjectStore store(":memory:");
  // PRAGMA table_info: cid, name, type, notnull, dflt_value, pk.
  const auto objects = store.query("PRAGMA table_info(Objects)");
  ASSERT_EQ(objects.size(), 4u);
  EXPECT_EQ(objects[0][1], "name");
  EXPECT_EQ(objects[1][1], "object_id");
  EXPECT_EQ(objects[1][2], "INTEGER");
  EXPECT_EQ(objects[1][5], "1");
  EXPECT_EQ(objects[2][1], "category");
  EXPECT_EQ(objects[2][2], "VARCHAR(255)");
  EXPECT_EQ(objects[3][1], "volume");
  EXPECT_EQ(objects[3][2], "FLOAT");

  const auto frames = store.query("PRAGMA table_info('Objects_Frames')");
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[1][1], "object_id");
  EXPECT_EQ(frames[1][2], "INTEGER");
  EXPECT_EQ(frames[1][5], "1");  // first column of the primary key
  EXPECT_EQ(frames[2][1], "frame_id");
  EXPECT_EQ(frames[2][2], "INTEGER");
  EXPECT_EQ(frames[2][5], "2");

  // volume = box volume, category = the entry's.
  commit_three_objects(store);
  const ObjectEntry e = make_entry(1, "mug");
  EXPECT_EQ(std::stod(scalar(store, "SELECT volume FROM Objects WHERE object_id = 1")),
            e.box.volume());
  EXPECT_EQ(scalar(store, "SELECT category FROM Objects WHERE object_id = 1"), "mug");
}

TEST(ObjectStore, MergeRepointsFramesAndRemovalDeletesEverything) {
  TempDir dir("object_store");
  const std::string path = dir / "memory.db";
  ObjectStore store(path);
  PreparedUpdate first = make_batch("reid-1", 1, 4);
  for (ObjectId id = 0; id < 4; ++id) first.upserts.push_back(make_entry(id, "cup"));
  first.frame = make_frame(10, {0, 1, 2, 3});
  store.commit(first);
  PreparedUpdate second = make_batch("reid-2", 2, 4);
  second.frame = make_frame(11, {1, 2});
  store.commit(second);

  // Object 1 is a duplicate of 0, object 2 is gone, 0 changes, and frame 12 sees 0 and 3.
  PreparedUpdate third = make_batch("reid-3", 3, 4);
  ObjectEntry survivor = make_entry(0, "cup");
  survivor.observation_count += 10;
  survivor.revision += 1;
  survivor.related = {{Relation::kOn, 3}};
  third.upserts = {survivor};
  third.merged_into = {{1, 0}};
  third.removals = {1, 2};
  third.frame = make_frame(12, {0, 3});
  store.commit(third);

  const MemorySnapshot got = store.load();
  ASSERT_EQ(got.entries.size(), 2u);
  expect_entry(got.entries[0], survivor);
  expect_entry(got.entries[1], make_entry(3, "cup"));
  ASSERT_EQ(got.frames.size(), 3u);
  EXPECT_EQ(got.frames[0].visible_ids, (std::vector<ObjectId>{0, 3}));  // 1 -> 0, 2 dropped
  EXPECT_EQ(got.frames[1].visible_ids, (std::vector<ObjectId>{0}));     // 1 -> 0
  EXPECT_EQ(got.frames[2].visible_ids, (std::vector<ObjectId>{0, 3}));
  // Detections follow the same rule: 1 -> 0, those of 2 are gone.
  EXPECT_EQ(got.frames[0].observations, (std::vector<FrameObservation>{{0, 0}, {2, 0}, {6, 3}}));
  EXPECT_EQ(got.frames[1].observations, (std::vector<FrameObservation>{{0, 0}}));
  EXPECT_EQ(got.version, 3u);
  EXPECT_EQ(got.applied_update_ids, (std::vector<std::string>{"reid-1", "reid-2", "reid-3"}));

  for (const char* table : {"Objects", "Objects_Frames", "object_details", "object_category_votes",
                            "object_features", "object_relations"}) {
    EXPECT_EQ(
        scalar(store, std::string("SELECT count(*) FROM ") + table + " WHERE object_id IN (1, 2)"),
        "0")
        << table;
  }
  EXPECT_EQ(StoreReader(path).load().entries.size(), 2u);
}

TEST(ObjectStore, DuplicateBatchIsANoOp) {
  TempDir dir("object_store");
  const std::string path = dir / "memory.db";
  ObjectStore store(path);
  commit_three_objects(store);
  const std::vector<std::string> before = dump(path);

  PreparedUpdate again = make_batch("reid-20", 99, 50);
  again.duplicate = true;
  again.upserts = {make_entry(7, "ghost")};
  again.removals = {0};
  again.frame = make_frame(30, {7});
  store.commit(again);
  EXPECT_EQ(dump(path), before);
  expect_snapshot(store.load(), three_objects());
}

// Refused update ids survive a reopen, in the order refused, so that a restarted owner refuses a
// resend the same way; an applied id is never recorded as refused, a long reason is cut, and
// the table keeps the newest Memory::kMaxRememberedRejections.
TEST(ObjectStore, RefusedIdsAreKeptAcrossAReopen) {
  TempDir dir("object_store");
  const std::string path = dir / "memory.db";
  {
    ObjectStore store(path);
    commit_three_objects(store);
    store.refuse("state/3/300", "update 'state/3/300' (state): no such object 9");
    store.refuse("reid-20", "applied, so never refused");
    store.refuse("state/3/300", "a second reason is not kept");
    store.refuse("relations/4/400", std::string(10000, 'x'));
  }
  const MemorySnapshot s = StoreReader(path).load();
  ASSERT_EQ(s.refused_updates.size(), 2u);
  EXPECT_EQ(s.refused_updates[0].first, "state/3/300");
  EXPECT_EQ(s.refused_updates[0].second, "update 'state/3/300' (state): no such object 9");
  EXPECT_EQ(s.refused_updates[1].first, "relations/4/400");
  EXPECT_EQ(s.refused_updates[1].second, std::string(kMaxRefusalReason, 'x'));

  // A memory loaded from it refuses the id again with the first reason, whatever the ops.
  Memory m;
  m.load(s);
  MemoryUpdate again;
  again.update_id = "state/3/300";
  again.role = Role::kState;
  try {
    m.prepare(again);
    ADD_FAILURE() << "a refused id was prepared after the reload";
  } catch (const UpdateRejected& e) {
    EXPECT_NE(std::string(e.what()).find("was refused before: update 'state/3/300' (state): no "
                                         "such object 9"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(m.snapshot().refused_updates, s.refused_updates);

  // save() writes them as they are; the table keeps the newest kMaxRememberedRejections.
  ObjectStore store(path);
  store.save(m.snapshot());
  EXPECT_EQ(store.load().refused_updates, s.refused_updates);
  {
    ObjectStore::Group g(store);
    for (std::size_t i = 0; i < Memory::kMaxRememberedRejections; ++i) {
      store.refuse("reid/" + std::to_string(i) + "/0", "late");
    }
    g.commit();
  }
  const MemorySnapshot full = store.load();
  ASSERT_EQ(full.refused_updates.size(), Memory::kMaxRememberedRejections);
  EXPECT_EQ(full.refused_updates.front().first, "reid/0/0");  // the two oldest went first
  EXPECT_EQ(full.refused_updates.back().first,
            "reid/" + std::to_string(Memory::kMaxRememberedRejections - 1) + "/0");
}

// A batch that fails after some of its rows were written must leave nothing of itself.
TEST(ObjectStore, FailingBatchLeavesTheFileAsItWas) {
  TempDir dir("object_store");
  const std::string path = dir / "memory.db";
  ObjectStore store(path);
  commit_three_objects(store);
  const std::vector<std::string> before = dump(path);

  {  // The second upsert has a NaN in its box: object_details.min_x is NOT NULL.
    PreparedUpdate bad = make_batch("reid-30", 3, 5);
    bad.upserts = {make_entry(0, "table"), make_entry(3, "sofa"), make_entry(4, "bed")};
    bad.upserts[0].observation_count = 1000;
    bad.upserts[2].box.min.x() = std::nan("");
    bad.removals = {1};
    bad.frame = make_frame(30, {0, 3});
    try {
      store.commit(bad);
      ADD_FAILURE() << "a NaN box was committed";
    } catch (const StoreError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(path), std::string::npos) << msg;
      EXPECT_NE(msg.find("reid-30"), std::string::npos) << msg;
      EXPECT_NE(msg.find("object 4"), std::string::npos) << msg;
      EXPECT_NE(msg.find("NOT NULL"), std::string::npos) << msg;
    }
  }
  EXPECT_EQ(dump(path), before);
  {  // The same relation twice breaks object_relations' primary key.
    PreparedUpdate bad = make_batch("reid-31", 3, 4);
    bad.upserts = {make_entry(3, "sofa"), make_entry(2, "chair")};
    bad.upserts[1].related = {{Relation::kOn, 0}, {Relation::kOn, 0}};
    bad.frame = make_frame(31, {2, 3});
    EXPECT_THROW(store.commit(bad), StoreError);
  }
  EXPECT_EQ(dump(path), before);
  expect_snapshot(store.load(), three_objects());

  // Nothing is left half-open: the next good batch commits.
  PreparedUpdate good = make_batch("reid-32", 3, 4);
  good.upserts = {make_entry(3, "sofa")};
  good.frame = make_frame(32, {3});
  store.commit(good);
  EXPECT_EQ(store.load().entries.size(), 4u);
}

TEST(ObjectStore, BatchFailsWhileAnotherConnectionHoldsTheWriteLock) {
  TempDir dir("object_store");
  const std::string path = dir / "memory.db";
  ObjectStore store(path);
  commit_three_objects(store);
  const std::vector<std::string> before = dump(path);

  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  store.set_busy_timeout_ms(50);
  PreparedUpdate batch = make_batch("reid-30", 3, 4);
  batch.upserts = {make_entry(3, "sofa")};
  batch.frame = make_frame(30, {3});
  try {
    store.commit(batch);
    ADD_FAILURE() << "committed while another connection held the write lock";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("locked"), std::string::npos) << e.what();
  }
  ASSERT_EQ(sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(other);
  EXPECT_EQ(dump(path), before);

  store.commit(batch);  // the lock is gone: the same batch now goes through
  EXPECT_EQ(store.load().version, 3u);
}

// pom_offline writes the batches of one frame as a group: all of them reach the file, or none.
TEST(ObjectStore, GroupedBatchesReachTheFileTogetherOrNotAtAll) {
  TempDir dir("object_store");
  const std::string path = dir / "memory.db";
  ObjectStore store(path);
  commit_three_objects(store);
  const std::vector<std::string> before = dump(path);
  auto two_batches = [&] {
    PreparedUpdate a = make_batch("reid-30", 3, 4);
    a.upserts = {make_entry(3, "sofa")};
    a.frame = make_frame(30, {3});
    store.commit(a);
    PreparedUpdate b = make_batch("rel-30", 4, 4);
    ObjectEntry sofa = make_entry(3, "sofa");
    sofa.revision = 2;
    sofa.related = {{Relation::kOn, 0}};
    b.upserts = {sofa};
    store.commit(b);
  };
  {
    ObjectStore::Group group(store);
    two_batches();
    EXPECT_EQ(StoreReader(path).memory_version(), 2u);  // nothing visible before the end
  }  // left without commit(): both are rolled back
  EXPECT_EQ(dump(path), before);
  {
    ObjectStore::Group group(store);
    two_batches();
    group.commit();
  }
  const MemorySnapshot s = StoreReader(path).load();
  EXPECT_EQ(s.version, 4u);
  ASSERT_EQ(s.entries.size(), 4u);
  EXPECT_EQ(s.entries[3].related, (std::vector<RelatedObject>{{Relation::kOn, 0}}));

  // A batch that fails inside a group is undone alone; the group goes on.
  ObjectStore::Group group(store);
  PreparedUpdate bad = make_batch("reid-31", 5, 5);
  bad.upserts = {make_entry(4, "bed")};
  bad.upserts[0].box.min.x() = std::nan("");
  EXPECT_THROW(store.commit(bad), StoreError);
  PreparedUpdate good = make_batch("reid-32", 5, 5);
  good.upserts = {make_entry(4, "bed")};
  store.commit(good);
  group.commit();
  EXPECT_EQ(StoreReader(path).load().entries.size(), 5u);
}

TEST(ObjectStore, HostileSqlIsRefusedAndChangesNothing) {
  TempDir dir("object_store");
  const std::string path = dir / "memory.db";
  const std::string attached = dir / "x";
  ObjectStore store(path);
  commit_three_objects(store);
  const std::vector<std::string> before = dump(path);

  const std::vector<std::string> hostile = {
      "DROP TABLE Objects",
      "SELECT 1; DELETE FROM Objects",
      "SELECT 1;DELETE FROM Objects;",
      "ATTACH DATABASE '" + attached + "' AS x",
      "DETACH DATABASE main",
      "PRAGMA journal_mode=DELETE",
      "PRAGMA journal_mode",
      "PRAGMA foreign_keys=OFF",
      "PRAGMA writable_schema=ON",
      "INSERT INTO Objects(object_id, category, volume) VALUES (99, 'x', 1)",
      "REPLACE INTO Objects(object_id, category, volume) VALUES (0, 'x', 1)",
      "UPDATE Objects SET category = 'x'",
      "DELETE FROM Objects",
      "WITH gone AS (SELECT 1) DELETE FROM object_features",
      "CREATE TABLE t(x)",
      "CREATE TEMP TABLE t(x)",
      "CREATE TEMP VIEW v AS SELECT 1",
      "ALTER TABLE Objects RENAME TO Stuff",
      "BEGIN",
      "BEGIN IMMEDIATE",
      "SAVEPOINT s",
      "VACUUM",
      "VACUUM INTO '" + (dir / "copy.db") + "'",
      "REINDEX",
      "ANALYZE",
      "SELECT load_extension('/tmp/evil.so')",
      "SELECT * FROM Objects; -- fine\nDROP TABLE frames",
      "",
      "   -- only a comment",
      "SELEC category FROM Objects",
  };
  for (const std::string& sql : hostile) {
    try {
      store.query(sql);
      ADD_FAILURE() << "accepted: " << sql;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("refused"), std::string::npos) << e.what();
    }
  }
  // The messages say why.
  auto message = [&](const std::string& sql) {
    try {
      store.query(sql);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("SELECT 1; DELETE FROM Objects").find("one statement"), std::string::npos);
  EXPECT_NE(message("DROP TABLE Objects").find("DROP TABLE Objects"), std::string::npos);
  EXPECT_NE(message("DELETE FROM Objects").find("DELETE Objects"), std::string::npos);
  EXPECT_NE(message("PRAGMA foreign_keys=OFF").find("PRAGMA foreign_keys"), std::string::npos);
  EXPECT_NE(message("SELECT * FROM pragma_table_info('Objects')").find("schema"),
            std::string::npos);  // the table-valued pragmas are refused; PRAGMA table_info works
  EXPECT_NE(message("ATTACH DATABASE 'q' AS q").find("ATTACH"), std::string::npos);
  EXPECT_NE(message("SELEC 1").find("syntax error"), std::string::npos);

  EXPECT_EQ(dump(path), before);
  EXPECT_FALSE(fs::exists(attached));
  EXPECT_FALSE(fs::exists(dir / "copy.db"));
  expect_snapshot(store.load(), three_objects());

  // No transaction was left open and foreign keys still cascade.
  PreparedUpdate remove = make_batch("reid-30", 3, 3);
  remove.removals = {2};
  store.commit(remove);
  EXPECT_EQ(scalar(store, "SELECT count(*) FROM object_features WHERE object_id = 2"), "0");
  EXPECT_EQ(scalar(store, "SELECT count(*) FROM object_details WHERE object_id = 2"), "0");

  EXPECT_EQ(journal_mode(path), "wal");
}

TEST(ObjectStore, ReadOnlyQueriesWork) {
  ObjectStore store(":memory:");
  commit_three_objects(store);
  PreparedUpdate more = make_batch("reid-30", 3, 4);
  more.upserts = {make_entry(3, "mug")};
  store.commit(more);

  const auto rows =
      store.query("SELECT category, COUNT(*) FROM Objects GROUP BY category ORDER BY category;  ");
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"category", "COUNT(*)"}));
  EXPECT_EQ(rows[1], (std::vector<std::string>{"chair", "1"}));
  EXPECT_EQ(rows[2], (std::vector<std::string>{"mug", "2"}));
  EXPECT_EQ(rows[3], (std::vector<std::string>{"table", "1"}));

  // The paper's kind of question: objects seen in a frame, with the details joined in.
  const auto seen = store.query(
      "SELECT o.object_id, o.category, d.state FROM Objects_Frames f JOIN Objects o USING "
      "(object_id) JOIN object_details d USING (object_id) WHERE f.frame_id = 10 "
      "ORDER BY o.object_id");
  ASSERT_EQ(seen.size(), 3u);
  EXPECT_EQ(seen[1], (std::vector<std::string>{"0", "table", "normal"}));
  EXPECT_EQ(seen[2], (std::vector<std::string>{"1", "mug", "open"}));

  EXPECT_EQ(store.query("SELECT NULL AS n, x'0102' AS b")[1],
            (std::vector<std::string>{"NULL", "<blob of 2 bytes>"}));
  EXPECT_EQ(scalar(store, "/* comment */ SELECT max(object_id) FROM Objects -- trailing"), "3");

  // Rows are capped, with a note.
  const auto many = store.query(
      "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c LIMIT 20000) "
      "SELECT x, x * 2 FROM c");
  ASSERT_EQ(many.size(), ObjectStore::kMaxQueryRows + 2);
  EXPECT_EQ(many[ObjectStore::kMaxQueryRows][0], std::to_string(ObjectStore::kMaxQueryRows));
  EXPECT_NE(many.back()[0].find("truncated"), std::string::npos);
  EXPECT_EQ(many.back().size(), 2u);
}

TEST(ObjectStore, CorruptFileIsAStoreError) {
  TempDir dir("object_store");
  const std::string path = dir / "junk.db";
  {
    std::ofstream out(path, std::ios::binary);
    std::mt19937 rng(7);
    for (int i = 0; i < 64 * 1024; ++i) out.put(static_cast<char>(rng()));
  }
  try {
    ObjectStore store(path);
    ADD_FAILURE() << "opened random bytes";
  } catch (const StoreError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("not a database"), std::string::npos) << msg;
  }
  EXPECT_EQ(fs::file_size(path), 64u * 1024u);  // untouched

  EXPECT_THROW(ObjectStore(dir / "no/such/folder/x.db"), StoreError);
}

TEST(ObjectStore, ForeignDatabaseIsRefusedAndLeftAlone) {
  TempDir dir("object_store");
  const std::string path = dir / "other.db";
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE Objects(id INT); INSERT INTO Objects VALUES (1)",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  const std::vector<std::string> before = dump(path);
  try {
    ObjectStore store(path);
    ADD_FAILURE() << "opened a database that is not POM's";
  } catch (const StoreError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("not a POM object store"), std::string::npos) << msg;
  }
  EXPECT_EQ(dump(path), before);
  EXPECT_FALSE(fs::exists(path + "-wal"));  // not even switched to WAL

  // A POM file of another schema version is refused too.
  const std::string newer = dir / "newer.db";
  { ObjectStore store(newer); }
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(newer.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "UPDATE meta SET value = '99' WHERE key = 'schema_version'", nullptr,
                           nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  try {
    ObjectStore store(newer);
    ADD_FAILURE() << "opened schema_version 99";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("schema_version 99"), std::string::npos) << e.what();
  }
}

// Two hundred frames of twenty objects with three 256-float features each (a typical run; the
// cost of a commit is measured by bench_update's BM_FrameUpdateWithStore).
TEST(ObjectStore, TwoHundredFramesOfTwentyObjectsLoadBack) {
  TempDir dir("object_store");
  ObjectStore store(dir / "memory.db");
  constexpr int kObjects = 20;
  constexpr int kFrames = 200;
  for (int f = 0; f < kFrames; ++f) {
    PreparedUpdate p = make_batch("reid-" + std::to_string(f), std::uint64_t(f) + 1, kObjects);
    std::vector<ObjectId> visible;
    for (ObjectId id = 0; id < kObjects; ++id) {
      ObjectEntry e = make_entry(id, "thing");
      e.obj_feat = make_feature("onnx:clip-vit-b32", 256, float(f + id));
      e.dino_feat = make_feature("onnx:dinov2-s", 256, float(f - id));
      e.ctx_feat = make_feature("onnx:clip-vit-b32", 256, float(f * id));
      e.revision = std::uint64_t(f);
      p.upserts.push_back(std::move(e));
      visible.push_back(id);
    }
    p.frame = make_frame(f, visible);
    p.frame->ctx_feat = make_feature("onnx:clip-vit-b32", 256, float(f));
    store.commit(p);
  }
  const MemorySnapshot s = store.load();
  ASSERT_EQ(s.entries.size(), std::size_t(kObjects));
  ASSERT_EQ(s.frames.size(), std::size_t(kFrames));
  EXPECT_EQ(s.version, std::uint64_t(kFrames));
  EXPECT_EQ(s.entries[3].obj_feat, make_feature("onnx:clip-vit-b32", 256, float(kFrames - 1 + 3)));
  EXPECT_EQ(s.frames[150].visible_ids.size(), std::size_t(kObjects));
  EXPECT_EQ(store.query("SELECT COUNT(*) FROM Objects_Frames")[1][0],
            std::to_string(kObjects * kFrames));
}

}  // namespace
}  // namespace pom
