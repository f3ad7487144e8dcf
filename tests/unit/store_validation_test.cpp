// The store validates what it loads (docs/protocol.md, What the store checks on load): a real
// store, written by the pipeline over the demo scene, is broken one way at a time with plain
// SQL, as a hand edit, another tool or a second writer would; each is refused by
// ObjectStore::load and StoreReader::load with a StoreCorrupt naming the table, the row and the
// column, and the failed load leaves the file as it was.

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "demo_scene.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/memory_updater.hpp"
#include "pom/memory/object_store.hpp"
#include "pom/memory/store_reader.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

// The demo scene processed once into a store (features, relations, history, keyframes).
struct Written {
  TempDir dir{"store_validation"};
  std::string db = dir / "memory.db";
  MemorySnapshot snapshot;
  Written() {
    const test::DemoSequence seq = test::make_demo_sequence(160, 120, 20);
    MemoryUpdater updater(UpdaterConfig{});
    Memory memory;
    {
      ObjectStore store(db);
      for (const FrameInput& f : seq.frames) updater.process(f, memory, &store);
    }
    snapshot = memory.snapshot();
  }
};

const Written& written() {
  static const Written w;
  return w;
}

std::string bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A copy of the written store in `dir`, with `sql` run on it by a plain connection (check
// constraints off, as a tool that does not know them would write).
std::string broken(const TempDir& dir, const std::string& sql) {
  const std::string path = dir / "memory.db";
  fs::copy_file(written().db, path, fs::copy_options::overwrite_existing);
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  const std::string all = "PRAGMA ignore_check_constraints = ON; " + sql;
  EXPECT_EQ(sqlite3_exec(db, all.c_str(), nullptr, nullptr, &err), SQLITE_OK)
      << sql << ": " << (err ? err : "");
  sqlite3_free(err);
  EXPECT_EQ(sqlite3_changes(db) > 0 || sql.rfind("INSERT", 0) == 0, true) << sql;
  sqlite3_exec(db, "PRAGMA wal_checkpoint(TRUNCATE)", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  return path;
}

// Loads `path` with both loaders; each must refuse it with a message holding every one of
// `words`, and leave the file byte for byte as it was. Returns the writer's message.
std::string expect_refused(const std::string& path, const std::vector<std::string>& words) {
  const std::string before = bytes_of(path);
  std::string message;
  try {
    ObjectStore(path).load();
    ADD_FAILURE() << "ObjectStore loaded it";
  } catch (const StoreCorrupt& e) {
    message = e.what();
  }
  std::string reader_message;
  try {
    StoreReader(path).load();
    ADD_FAILURE() << "StoreReader loaded it";
  } catch (const StoreCorrupt& e) {
    reader_message = e.what();
  }
  for (const std::string& w : words) {
    EXPECT_NE(message.find(w), std::string::npos) << "'" << w << "' not in: " << message;
    EXPECT_NE(reader_message.find(w), std::string::npos)
        << "'" << w << "' not in: " << reader_message;
  }
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_EQ(bytes_of(path), before) << "the failed load changed the file";
  return message;
}

// The object the tests break: the first one of the written memory, and one of its relations.
ObjectId first_id() { return written().snapshot.entries.front().id; }
std::string first() { return std::to_string(first_id()); }
const ObjectEntry& related_one() {
  for (const ObjectEntry& e : written().snapshot.entries) {
    if (!e.related.empty() && !e.obj_feat.empty()) return e;
  }
  throw std::runtime_error("the demo memory has no related object with features");
}

TEST(StoreValidation, TheWrittenStoreLoadsAsItWasWritten) {
  const Written& w = written();
  ASSERT_GE(w.snapshot.entries.size(), 5u);
  ASSERT_FALSE(related_one().related.empty());
  const MemorySnapshot loaded = StoreReader(w.db).load();
  EXPECT_EQ(loaded.version, w.snapshot.version);
  EXPECT_EQ(loaded.entries.size(), w.snapshot.entries.size());
  EXPECT_EQ(loaded.frames.size(), w.snapshot.frames.size());
  EXPECT_EQ(loaded.applied_update_ids.size(), w.snapshot.applied_update_ids.size());
}

TEST(StoreValidation, TextInARealColumnIsRefused) {
  TempDir d("store_validation");
  expect_refused(broken(d, "UPDATE object_details SET min_x = 'abc' WHERE object_id = " + first()),
                 {"table object_details", "object " + first(), "column min_x",
                  "TEXT 'abc' where a REAL belongs"});
  expect_refused(broken(d, "UPDATE frames SET tx = 'north' WHERE frame_id = 5"),
                 {"table frames", "frame 5", "column tx", "TEXT 'north'"});
  // A REAL where an INTEGER belongs, the same.
  expect_refused(
      broken(d, "UPDATE object_details SET observation_count = 2.5 WHERE object_id = " + first()),
      {"table object_details", "column observation_count", "REAL 2.5 where an INTEGER belongs"});
  expect_refused(broken(d, "UPDATE meta SET value = '12abc' WHERE key = 'next_id'"),
                 {"table meta", "key 'next_id'", "column value", "'12abc'"});
}

TEST(StoreValidation, InfiniteBoxIsRefused) {
  TempDir d("store_validation");
  expect_refused(
      broken(d, "UPDATE object_details SET max_y = 9e999 WHERE object_id = " + first()),
      {"table object_details", "object " + first(), "column max_y", "REAL inf", "not finite"});
}

TEST(StoreValidation, BoxWithMinAboveMaxIsRefused) {
  TempDir d("store_validation");
  expect_refused(
      broken(d, "UPDATE object_details SET min_z = max_z + 1 WHERE object_id = " + first()),
      {"table object_details", "object " + first(), "column max_z", "is below min_z"});
}

TEST(StoreValidation, NullOrEmptyCategoryIsRefused) {
  TempDir d("store_validation");
  expect_refused(broken(d, "UPDATE Objects SET category = NULL WHERE object_id = " + first()),
                 {"table Objects", "object " + first(), "column category", "NULL"});
  expect_refused(broken(d, "UPDATE Objects SET category = '' WHERE object_id = " + first()),
                 {"table Objects", "column category", "is empty"});
  expect_refused(
      broken(d, "UPDATE Objects SET category = printf('%200s', 'x') WHERE object_id = " + first()),
      {"table Objects", "column category", "200 bytes (at most 128)"});
}

TEST(StoreValidation, UnknownStateIsRefused) {
  TempDir d("store_validation");
  expect_refused(
      broken(d, "UPDATE object_details SET state = 'flying' WHERE object_id = " + first()),
      {"table object_details", "object " + first(), "column state", "'flying'"});
}

TEST(StoreValidation, TruncatedFeatureBlobIsRefused) {
  TempDir d("store_validation");
  const std::string id = std::to_string(related_one().id);
  expect_refused(
      broken(d,
             "UPDATE object_features SET data = substr(data, 1, length(data) - 4) "
             "WHERE slot = 'obj' AND object_id = " +
                 id),
      {"table object_features", "object " + id + " slot 'obj'", "column data", "does not hold"});
  // A feature whose model is not named, and a non-finite value, the same.
  expect_refused(
      broken(d, "UPDATE object_features SET model = '' WHERE slot = 'obj' AND object_id = " + id),
      {"table object_features", "column model", "is empty"});
  expect_refused(
      broken(d,
             "UPDATE object_features SET data = CAST(x'0000807f' || substr(data, 5) AS BLOB) "
             "WHERE slot = 'obj' AND object_id = " +
                 id),
      {"table object_features", "column data", "value 0 is not finite"});
}

TEST(StoreValidation, InconsistentVersionsAreRefused) {
  TempDir d("store_validation");
  const std::uint64_t version = written().snapshot.version;
  // An object changed at a version the memory never reached.
  expect_refused(broken(d, "UPDATE object_details SET revision = " + std::to_string(version + 10) +
                               ", reid_revision = 1 WHERE object_id = " + first()),
                 {"table object_details", "object " + first(), "column revision",
                  "is above meta.memory_version " + std::to_string(version)});
  // An applied update recorded at a version above the memory's.
  expect_refused(broken(d, "UPDATE applied_updates SET version = " + std::to_string(version + 1) +
                               " WHERE rowid = 3"),
                 {"table applied_updates", "rowid 3", "column version", "is above"});
}

TEST(StoreValidation, ARefusedIdThatWasAppliedOrAnEndlessReasonIsRefused) {
  TempDir d("store_validation");
  const std::string applied = written().snapshot.applied_update_ids.front();
  expect_refused(broken(d, "INSERT INTO refused_updates(update_id, reason) VALUES ('" + applied +
                               "', 'stale')"),
                 {"table refused_updates", "rowid 1", "update '" + applied + "'",
                  "column update_id", "is also in applied_updates"});
  expect_refused(broken(d,
                        "INSERT INTO refused_updates(update_id, reason) VALUES ('reid/9/9', "
                        "printf('%.5000c', 'x'))"),
                 {"table refused_updates", "update 'reid/9/9'", "column reason",
                  "is 5000 bytes, more than 4096"});
  expect_refused(broken(d, "INSERT INTO refused_updates(update_id, reason) VALUES ('', 'why')"),
                 {"table refused_updates", "rowid 1", "column update_id"});
}

TEST(StoreValidation, ReferencesToMissingRowsAreRefused) {
  TempDir d("store_validation");
  const ObjectEntry& e = related_one();
  const std::string id = std::to_string(e.id);
  expect_refused(broken(d,
                        "UPDATE object_relations SET other_id = 9999 WHERE rowid = (SELECT "
                        "min(rowid) FROM object_relations WHERE object_id = " +
                            id + ")"),
                 {"table object_relations", "object " + id, "column other_id",
                  "object 9999 is not in Objects"});
  expect_refused(
      broken(d, "INSERT INTO Objects_Frames(object_id, frame_id) VALUES (9999, 3)"),
      {"table Objects_Frames", "object 9999, frame 3", "column object_id", "not in Objects"});
  expect_refused(
      broken(d, "INSERT INTO Objects_Frames(object_id, frame_id) VALUES (" + id + ", 100000)"),
      {"table Objects_Frames", "column frame_id", "frame 100000 is not in frames"});
  expect_refused(broken(d, "DELETE FROM object_details WHERE object_id = " + id),
                 {"table object_details", "no row for object " + id});
}

}  // namespace
}  // namespace pom
