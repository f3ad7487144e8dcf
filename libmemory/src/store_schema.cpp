#include "store_schema.hpp"

#include <string>
#include <utility>

#include "pom/memory/errors.hpp"
#include "statement_cache.hpp"
#include "store_codec.hpp"

namespace pom {
namespace store {
namespace {

// The paper's two tables (EVA; docs/algorithms.md, F) keep exactly the paper's columns; everything
// else of an ObjectEntry lives in the lower-case tables next to them. Objects_Frames has no
// foreign key, as in the paper; the store keeps it consistent itself (merges re-point rows,
// removals delete them).
// Added in schema version 3 (a version 2 store gets it on open): the keyframe JPEGs of the
// temporal memory with the camera of each, thinned to a byte budget by the store.
#define KEYFRAMES_SQL                                                                    \
  "CREATE TABLE keyframes(frame_id INTEGER PRIMARY KEY, stamp_ns INTEGER NOT NULL, "     \
  "width INTEGER NOT NULL CHECK(width > 0), height INTEGER NOT NULL CHECK(height > 0), " \
  "fx REAL NOT NULL, fy REAL NOT NULL, cx REAL NOT NULL, cy REAL NOT NULL, "             \
  "bytes INTEGER NOT NULL, jpeg BLOB NOT NULL CHECK(length(jpeg) = bytes));"
constexpr const char* kKeyframesSql = KEYFRAMES_SQL;
// Added in schema version 3 as well (a version 2 store gets it on open): the action buffer of
// Appendix D, one row per recorded action in the order recorded (rowid). object_ids is a JSON
// array of every object named (json_extract reaches them; the query sandbox refuses the
// json_each table); object_id repeats its first, the object acted on, for plain SQL.
#define ACTIONS_SQL                                                                            \
  "CREATE TABLE actions(update_id TEXT NOT NULL, stamp_ns INTEGER NOT NULL, "                  \
  "frame_id INTEGER NOT NULL, verb TEXT NOT NULL, "                                            \
  "state TEXT NOT NULL CHECK(state IN ('normal', 'open', 'close', 'in hand')), "               \
  "object_id INTEGER NOT NULL, "                                                               \
  "object_ids TEXT NOT NULL CHECK(json_valid(object_ids) AND json_type(object_ids) = 'array' " \
  "AND json_extract(object_ids, '$[0]') = object_id), "                                        \
  "narration TEXT NOT NULL, "                                                                  \
  "decided_by TEXT NOT NULL CHECK(decided_by IN ('rules', 'vlm', 'agent')), "                  \
  "state_by TEXT NOT NULL CHECK(state_by IN ('rules', 'vlm')), "                               \
  "success TEXT NOT NULL CHECK(success IN ('unchecked', 'yes', 'no', 'assumed')));"            \
  "CREATE INDEX actions_by_stamp ON actions(stamp_ns);"                                        \
  "CREATE INDEX actions_by_object ON actions(object_id);"
constexpr const char* kActionsSql = ACTIONS_SQL;
// Added to schema version 3 too (an older store gets it on open): the update ids the owner
// refused, with why, so that a restarted owner refuses a resend of them the same way.
#define REFUSED_SQL \
  "CREATE TABLE refused_updates(update_id TEXT PRIMARY KEY, reason TEXT NOT NULL);"
constexpr const char* kRefusedSql = REFUSED_SQL;

constexpr const char* kSchemaSql = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE Objects(object_id INTEGER PRIMARY KEY, category VARCHAR(255), volume FLOAT);
CREATE TABLE Objects_Frames(object_id INTEGER, frame_id INTEGER, PRIMARY KEY(object_id, frame_id));
CREATE INDEX Objects_Frames_by_frame ON Objects_Frames(frame_id, object_id);
CREATE TABLE object_details(
  object_id INTEGER PRIMARY KEY REFERENCES Objects(object_id) ON DELETE CASCADE,
  state TEXT NOT NULL CHECK(state IN ('normal', 'open', 'close', 'in hand')),
  dynamic INTEGER NOT NULL CHECK(dynamic IN (0, 1)),
  status TEXT NOT NULL CHECK(status IN ('tentative', 'confirmed', 'absent')),
  carried INTEGER NOT NULL CHECK(carried IN (0, 1)),
  camera_x REAL NOT NULL, camera_y REAL NOT NULL, camera_z REAL NOT NULL,
  camera_vx REAL NOT NULL, camera_vy REAL NOT NULL, camera_vz REAL NOT NULL,
  absent_evidence INTEGER NOT NULL,
  revision INTEGER NOT NULL,
  reid_revision INTEGER NOT NULL,
  observation_count INTEGER NOT NULL,
  box_observation_count INTEGER NOT NULL,
  first_seen_frame INTEGER NOT NULL,
  last_seen_frame INTEGER NOT NULL,
  first_seen_stamp_ns INTEGER NOT NULL,
  last_seen_stamp_ns INTEGER NOT NULL,
  min_x REAL NOT NULL, min_y REAL NOT NULL, min_z REAL NOT NULL,
  max_x REAL NOT NULL, max_y REAL NOT NULL, max_z REAL NOT NULL);
CREATE TABLE object_category_votes(
  object_id INTEGER NOT NULL REFERENCES Objects(object_id) ON DELETE CASCADE,
  category TEXT NOT NULL,
  votes INTEGER NOT NULL,
  PRIMARY KEY(object_id, category));
CREATE TABLE object_features(
  object_id INTEGER NOT NULL REFERENCES Objects(object_id) ON DELETE CASCADE,
  slot TEXT NOT NULL CHECK(slot IN ('obj', 'dino', 'ctx')),
  model TEXT NOT NULL,
  dim INTEGER NOT NULL CHECK(dim >= 0),
  data BLOB NOT NULL CHECK(typeof(data) = 'blob' AND length(data) = 4 * dim),
  PRIMARY KEY(object_id, slot));
CREATE TABLE object_relations(
  object_id INTEGER NOT NULL REFERENCES Objects(object_id) ON DELETE CASCADE,
  relation TEXT NOT NULL CHECK(relation IN ('on', 'uphold', 'in', 'contain')),
  other_id INTEGER NOT NULL,
  PRIMARY KEY(object_id, relation, other_id));
CREATE TABLE frames(
  frame_id INTEGER PRIMARY KEY,
  stamp_ns INTEGER NOT NULL,
  tx REAL NOT NULL, ty REAL NOT NULL, tz REAL NOT NULL,
  qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL, qw REAL NOT NULL,
  ctx_model TEXT,
  ctx_dim INTEGER,
  ctx BLOB,
  CHECK(ctx IS NULL OR (typeof(ctx) = 'blob' AND length(ctx) = 4 * ctx_dim)));
CREATE TABLE applied_updates(update_id TEXT PRIMARY KEY, version INTEGER NOT NULL);
CREATE TABLE frame_observations(
  frame_id INTEGER NOT NULL,
  detection INTEGER NOT NULL,
  object_id INTEGER NOT NULL,
  PRIMARY KEY(frame_id, detection));
CREATE INDEX frame_observations_by_object ON frame_observations(object_id);
CREATE TABLE object_history(
  object_id INTEGER NOT NULL,
  field TEXT NOT NULL CHECK(field IN ('box', 'state', 'relations', 'presence', 'dynamic')),
  frame_id INTEGER NOT NULL,
  stamp_ns INTEGER NOT NULL,
  value TEXT NOT NULL);
CREATE INDEX object_history_by_object ON object_history(object_id, field, stamp_ns);
)sql" KEYFRAMES_SQL ACTIONS_SQL REFUSED_SQL;

constexpr const char* kPomTables[] = {"meta",
                                      "Objects",
                                      "Objects_Frames",
                                      "object_details",
                                      "object_category_votes",
                                      "object_features",
                                      "object_relations",
                                      "frames",
                                      "applied_updates",
                                      "frame_observations",
                                      "object_history",
                                      "keyframes",
                                      "actions",
                                      "refused_updates"};

}  // namespace

void open_schema(sqlite3* db, const std::string& path, int schema_version) {
  // Inspect before touching anything: a file that is not POM's must not even be switched to WAL.
  auto count_tables = [&] {
    Stmt s = prepare(db, path, "SELECT count(*) FROM sqlite_master WHERE type = 'table'");
    if (sqlite3_step(s.get()) != SQLITE_ROW) {
      throw StoreError(prefix(path) + "cannot read the schema: " + sqlite3_errmsg(db));
    }
    return sqlite3_column_int64(s.get(), 0);
  };
  auto has_table = [&](const char* table) {
    Stmt s = prepare(db, path, "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?1");
    sqlite3_bind_text(s.get(), 1, table, -1, SQLITE_STATIC);
    return sqlite3_step(s.get()) == SQLITE_ROW;
  };
  // The tables added to a store made before them (version 2, or an early version 3).
  auto add_missing_tables = [&] {
    for (auto [table, sql] :
         {std::pair{"keyframes", kKeyframesSql}, std::pair{"actions", kActionsSql},
          std::pair{"refused_updates", kRefusedSql}}) {
      if (!has_table(table)) exec(db, path, sql);
    }
  };
  // Version 2 stores (before keyframes and actions) are upgraded in place under the write lock.
  constexpr int kUpgradableVersion = 2;
  auto check_pom = [&](bool upgrade) {
    sqlite3_stmt* raw = nullptr;
    const char* sql = "SELECT value FROM meta WHERE key = 'schema_version'";
    std::string version;
    if (sqlite3_prepare_v2(db, sql, -1, &raw, nullptr) == SQLITE_OK) {
      Stmt s(raw);
      if (sqlite3_step(s.get()) == SQLITE_ROW) version = column_string(s.get(), 0);
    } else {
      sqlite3_finalize(raw);
    }
    if (version.empty()) {
      throw StoreError(prefix(path) +
                       "not a POM object store (a database without POM's meta.schema_version)");
    }
    if (version == std::to_string(kUpgradableVersion) && schema_version == 3) {
      if (!upgrade) return;  // checked again, and upgraded, under the write lock
      // Only what is missing: a version 2 file may already hold a table of version 3.
      add_missing_tables();
      exec(db, path, "UPDATE meta SET value = '3' WHERE key = 'schema_version'");
    } else if (version != std::to_string(schema_version)) {
      throw StoreError(prefix(path) + "schema_version " + version +
                       " is not the one this build reads (" + std::to_string(schema_version) + ")");
    } else if (!has_table("actions") || !has_table("refused_updates")) {
      // A version 3 store made before the action buffer or the refused ids: it gets the
      // tables, as a version 2 one.
      if (!upgrade) return;
      add_missing_tables();
    }
    for (const char* table : kPomTables) {
      if (!has_table(table)) {
        throw StoreError(prefix(path) + "not a complete POM object store: table '" + table +
                         "' is missing");
      }
    }
  };

  if (count_tables() != 0) check_pom(false);

  // journal_mode=WAL persists in the file; synchronous=NORMAL is safe with WAL (a power cut can
  // lose the last commits, never corrupt the file).
  exec(db, path, "PRAGMA journal_mode = WAL");
  exec(db, path, "PRAGMA synchronous = NORMAL");

  exec(db, path, "BEGIN IMMEDIATE");
  try {
    if (count_tables() == 0) {  // again under the write lock: another process may have won
      exec(db, path, kSchemaSql);
      const std::string meta = "INSERT INTO meta(key, value) VALUES ('schema_version', '" +
                               std::to_string(schema_version) +
                               "'), ('memory_version', '0'), ('next_id', '0')";
      exec(db, path, meta.c_str());
    } else {
      check_pom(true);
    }
    exec(db, path, "COMMIT");
  } catch (...) {
    if (!sqlite3_get_autocommit(db)) sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

}  // namespace store
}  // namespace pom
