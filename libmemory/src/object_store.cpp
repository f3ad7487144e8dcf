#include "pom/memory/object_store.hpp"

#include <sqlite3.h>
#include <strings.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

constexpr int kDefaultBusyTimeoutMs = 2000;
constexpr const char* kSlotNames[3] = {"obj", "dino", "ctx"};

// The paper's two tables (ALGORITHMS.md §10, EVA) keep exactly the paper's columns; everything
// else of an ObjectEntry lives in the lower-case tables next to them. Objects_Frames has no
// foreign key, as in the paper; the store keeps it consistent itself (merges re-point rows,
// removals delete them).
constexpr const char* kSchemaSql = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE Objects(object_id INTEGER PRIMARY KEY, category VARCHAR(255), volume FLOAT);
CREATE TABLE Objects_Frames(object_id INTEGER, frame_id INTEGER, PRIMARY KEY(object_id, frame_id));
CREATE INDEX Objects_Frames_by_frame ON Objects_Frames(frame_id, object_id);
CREATE TABLE object_details(
  object_id INTEGER PRIMARY KEY REFERENCES Objects(object_id) ON DELETE CASCADE,
  state TEXT NOT NULL CHECK(state IN ('normal', 'open', 'close', 'in hand')),
  dynamic INTEGER NOT NULL CHECK(dynamic IN (0, 1)),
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
)sql";

constexpr const char* kPomTables[] = {"meta",
                                      "Objects",
                                      "Objects_Frames",
                                      "object_details",
                                      "object_category_votes",
                                      "object_features",
                                      "object_relations",
                                      "frames",
                                      "applied_updates",
                                      "frame_observations"};

struct StmtDeleter {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Stmt = std::unique_ptr<sqlite3_stmt, StmtDeleter>;

std::string prefix(const std::string& path) { return "object store '" + path + "': "; }

Stmt prepare(sqlite3* db, const std::string& path, const char* sql) {
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db, sql, -1, &raw, nullptr) != SQLITE_OK) {
    const std::string msg = sqlite3_errmsg(db);
    sqlite3_finalize(raw);
    throw StoreError(prefix(path) + "cannot prepare '" + sql + "': " + msg);
  }
  return Stmt(raw);
}

// Little-endian float32, whatever the host order, so files move between machines.
void encode_floats(const std::vector<float>& v, std::vector<unsigned char>& out) {
  out.resize(v.size() * 4);
  for (std::size_t i = 0; i < v.size(); ++i) {
    std::uint32_t u;
    std::memcpy(&u, &v[i], 4);
    out[4 * i + 0] = static_cast<unsigned char>(u);
    out[4 * i + 1] = static_cast<unsigned char>(u >> 8);
    out[4 * i + 2] = static_cast<unsigned char>(u >> 16);
    out[4 * i + 3] = static_cast<unsigned char>(u >> 24);
  }
}

std::vector<float> decode_floats(const void* data, int bytes, std::int64_t dim,
                                 const std::string& where) {
  if (bytes < 0 || dim < 0 || static_cast<std::int64_t>(bytes) != 4 * dim) {
    throw StoreError(where + ": blob of " + std::to_string(bytes) + " bytes does not hold " +
                     std::to_string(dim) + " float32 values");
  }
  std::vector<float> v(static_cast<std::size_t>(dim));
  const auto* b = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::uint32_t u = std::uint32_t(b[4 * i]) | (std::uint32_t(b[4 * i + 1]) << 8) |
                            (std::uint32_t(b[4 * i + 2]) << 16) |
                            (std::uint32_t(b[4 * i + 3]) << 24);
    std::memcpy(&v[i], &u, 4);
  }
  return v;
}

std::string column_string(sqlite3_stmt* s, int i) {
  const auto* t = reinterpret_cast<const char*>(sqlite3_column_text(s, i));
  return t ? std::string(t, static_cast<std::size_t>(sqlite3_column_bytes(s, i))) : std::string();
}

// The shortest of %.15g / %.17g that reads back as the same double (SQLite's own text has 15
// digits and loses the last bits).
std::string real_text(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  if (std::strtod(buf, nullptr) != v) std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// ---- query(): guards for the query_db tool ------------------------------------------------

struct QueryGuard {
  std::string denied;         // first action the authorizer refused, for the message
  bool schema_write = false;  // the statement would write sqlite_master
  std::chrono::steady_clock::time_point deadline;
  bool timed_out = false;
};

const char* action_name(int action) {
  switch (action) {
    case SQLITE_CREATE_INDEX:
    case SQLITE_CREATE_TEMP_INDEX:
      return "CREATE INDEX";
    case SQLITE_CREATE_TABLE:
    case SQLITE_CREATE_TEMP_TABLE:
      return "CREATE TABLE";
    case SQLITE_CREATE_TRIGGER:
    case SQLITE_CREATE_TEMP_TRIGGER:
      return "CREATE TRIGGER";
    case SQLITE_CREATE_VIEW:
    case SQLITE_CREATE_TEMP_VIEW:
      return "CREATE VIEW";
    case SQLITE_CREATE_VTABLE:
      return "CREATE VIRTUAL TABLE";
    case SQLITE_DELETE:
      return "DELETE";
    case SQLITE_DROP_INDEX:
    case SQLITE_DROP_TEMP_INDEX:
      return "DROP INDEX";
    case SQLITE_DROP_TABLE:
    case SQLITE_DROP_TEMP_TABLE:
      return "DROP TABLE";
    case SQLITE_DROP_TRIGGER:
    case SQLITE_DROP_TEMP_TRIGGER:
      return "DROP TRIGGER";
    case SQLITE_DROP_VIEW:
    case SQLITE_DROP_TEMP_VIEW:
      return "DROP VIEW";
    case SQLITE_DROP_VTABLE:
      return "DROP VIRTUAL TABLE";
    case SQLITE_INSERT:
      return "INSERT";
    case SQLITE_UPDATE:
      return "UPDATE";
    case SQLITE_PRAGMA:
      return "PRAGMA";
    case SQLITE_TRANSACTION:
      return "a transaction statement";
    case SQLITE_SAVEPOINT:
      return "SAVEPOINT";
    case SQLITE_ATTACH:
      return "ATTACH";
    case SQLITE_DETACH:
      return "DETACH";
    case SQLITE_ALTER_TABLE:
      return "ALTER TABLE";
    case SQLITE_REINDEX:
      return "REINDEX";
    case SQLITE_ANALYZE:
      return "ANALYZE";
    case SQLITE_FUNCTION:
      return "this function";
    default:
      return "this statement";
  }
}

// Pragmas that only describe the schema, whatever their argument.
bool introspection_pragma(const char* name) {
  static const char* const kAllowed[] = {"table_info",      "table_xinfo", "table_list",
                                         "index_list",      "index_info",  "index_xinfo",
                                         "foreign_key_list"};
  if (name == nullptr) return false;
  for (const char* a : kAllowed) {
    if (strcasecmp(name, a) == 0) return true;
  }
  return false;
}

// Defence in depth behind sqlite3_stmt_readonly, which lets ATTACH, DETACH, BEGIN/COMMIT and
// some PRAGMA writes (e.g. foreign_keys=OFF) through as "read-only".
int query_authorizer(void* user, int action, const char* a1, const char* a2, const char*,
                     const char*) {
  auto* guard = static_cast<QueryGuard*>(user);
  bool allow = false;
  switch (action) {
    case SQLITE_SELECT:
    case SQLITE_READ:
    case SQLITE_RECURSIVE:
      allow = true;
      break;
    case SQLITE_FUNCTION:
      allow = a2 == nullptr || strcasecmp(a2, "load_extension") != 0;
      break;
    case SQLITE_PRAGMA:
      allow = introspection_pragma(a1);
      break;
    default:
      allow = false;
  }
  if (allow) return SQLITE_OK;
  // DDL first asks to write sqlite_master and only then names itself (DROP TABLE x): let the
  // parse go on to the statement's own action so the message can name it. Nothing runs during
  // preparation, and query() refuses any statement that met a refusal, so this is still a no.
  const bool schema_write =
      (action == SQLITE_INSERT || action == SQLITE_UPDATE || action == SQLITE_DELETE) && a1 &&
      (strcasecmp(a1, "sqlite_master") == 0 || strcasecmp(a1, "sqlite_temp_master") == 0 ||
       strcasecmp(a1, "sqlite_schema") == 0 || strcasecmp(a1, "sqlite_temp_schema") == 0);
  if (schema_write) {
    guard->schema_write = true;
    return SQLITE_OK;
  }
  if (guard->denied.empty()) {
    guard->denied = action_name(action);
    if (action == SQLITE_PRAGMA && a1) guard->denied += std::string(" ") + a1;
    if (action == SQLITE_FUNCTION && a2) guard->denied += std::string(" ") + a2 + "()";
    if (a1 && action != SQLITE_PRAGMA && action != SQLITE_FUNCTION &&
        action != SQLITE_TRANSACTION && action != SQLITE_SAVEPOINT) {
      guard->denied += std::string(" ") + a1;
    }
  }
  return SQLITE_DENY;
}

int query_progress(void* user) {
  auto* guard = static_cast<QueryGuard*>(user);
  if (std::chrono::steady_clock::now() > guard->deadline) {
    guard->timed_out = true;
    return 1;
  }
  return 0;
}

// True when only whitespace, semicolons and comments follow the first statement.
bool only_trivia(const char* p, const char* end) {
  while (p < end) {
    if (std::isspace(static_cast<unsigned char>(*p)) || *p == ';') {
      ++p;
    } else if (end - p >= 2 && p[0] == '-' && p[1] == '-') {
      while (p < end && *p != '\n') ++p;
    } else if (end - p >= 2 && p[0] == '/' && p[1] == '*') {
      const char* q = p + 2;
      while (q + 1 < end && !(q[0] == '*' && q[1] == '/')) ++q;
      if (q + 1 >= end) return true;  // an unterminated comment runs to the end
      p = q + 2;
    } else {
      return false;
    }
  }
  return true;
}

}  // namespace

// ---- cached statements --------------------------------------------------------------------

struct ObjectStore::Statements {
  sqlite3* db;
  const std::string& path;
  std::string context;              // e.g. "commit of update 'u7'", for messages
  std::vector<unsigned char> blob;  // reused encoding buffer

  Stmt begin, commit, rollback;
  Stmt upsert_object, upsert_details;
  Stmt delete_votes, insert_vote;
  Stmt delete_features, insert_feature;
  Stmt delete_relations, insert_relation;
  Stmt repoint_frames, delete_object_frames, delete_object;
  Stmt insert_frame, insert_object_frame;
  Stmt insert_observation, repoint_observations, delete_object_observations;
  Stmt insert_applied, set_meta;

  Statements(sqlite3* d, const std::string& p) : db(d), path(p) {
    auto prep = [&](const char* sql) { return prepare(db, path, sql); };
    begin = prep("BEGIN IMMEDIATE");
    commit = prep("COMMIT");
    rollback = prep("ROLLBACK");
    upsert_object = prep(
        "INSERT INTO Objects(object_id, category, volume) VALUES(?1, ?2, ?3) "
        "ON CONFLICT(object_id) DO UPDATE SET category = excluded.category, "
        "volume = excluded.volume");
    upsert_details = prep(
        "INSERT OR REPLACE INTO object_details(object_id, state, dynamic, revision, "
        "observation_count, box_observation_count, first_seen_frame, last_seen_frame, "
        "first_seen_stamp_ns, last_seen_stamp_ns, min_x, min_y, min_z, max_x, max_y, max_z, "
        "reid_revision) "
        "VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17)");
    delete_votes = prep("DELETE FROM object_category_votes WHERE object_id = ?1");
    insert_vote =
        prep("INSERT INTO object_category_votes(object_id, category, votes) VALUES(?1, ?2, ?3)");
    delete_features = prep("DELETE FROM object_features WHERE object_id = ?1");
    insert_feature = prep(
        "INSERT INTO object_features(object_id, slot, model, dim, data) "
        "VALUES(?1, ?2, ?3, ?4, ?5)");
    delete_relations = prep("DELETE FROM object_relations WHERE object_id = ?1");
    insert_relation =
        prep("INSERT INTO object_relations(object_id, relation, other_id) VALUES(?1, ?2, ?3)");
    repoint_frames = prep(
        "INSERT OR IGNORE INTO Objects_Frames(object_id, frame_id) "
        "SELECT ?2, frame_id FROM Objects_Frames WHERE object_id = ?1");
    delete_object_frames = prep("DELETE FROM Objects_Frames WHERE object_id = ?1");
    delete_object = prep("DELETE FROM Objects WHERE object_id = ?1");  // cascades
    insert_frame = prep(
        "INSERT INTO frames(frame_id, stamp_ns, tx, ty, tz, qx, qy, qz, qw, ctx_model, ctx_dim, "
        "ctx) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)");
    insert_object_frame =
        prep("INSERT OR IGNORE INTO Objects_Frames(object_id, frame_id) VALUES(?1, ?2)");
    insert_observation = prep(
        "INSERT INTO frame_observations(frame_id, detection, object_id) VALUES(?1, ?2, ?3)");
    repoint_observations =
        prep("UPDATE frame_observations SET object_id = ?2 WHERE object_id = ?1");
    delete_object_observations = prep("DELETE FROM frame_observations WHERE object_id = ?1");
    insert_applied = prep("INSERT INTO applied_updates(update_id, version) VALUES(?1, ?2)");
    set_meta = prep(
        "INSERT INTO meta(key, value) VALUES(?1, ?2) "
        "ON CONFLICT(key) DO UPDATE SET value = excluded.value");
  }

  static constexpr ObjectId kNoId = std::numeric_limits<ObjectId>::min();

  [[noreturn]] void fail(const char* what, ObjectId id, const std::string& msg) const {
    std::string m = prefix(path) + context + ": " + what;
    if (id != kNoId) m += " (object " + std::to_string(id) + ")";
    throw StoreError(m + ": " + msg);
  }

  void check_bind(int rc, const char* what, ObjectId id) const {
    if (rc != SQLITE_OK) fail(what, id, sqlite3_errmsg(db));
  }
  void bind(sqlite3_stmt* s, int i, std::int64_t v, const char* what, ObjectId id) const {
    check_bind(sqlite3_bind_int64(s, i, v), what, id);
  }
  void bind(sqlite3_stmt* s, int i, double v, const char* what, ObjectId id) const {
    check_bind(sqlite3_bind_double(s, i, v), what, id);
  }
  // The text must outlive the step (SQLITE_STATIC): every caller steps right after binding.
  void bind(sqlite3_stmt* s, int i, std::string_view v, const char* what, ObjectId id) const {
    check_bind(sqlite3_bind_text(s, i, v.data(), static_cast<int>(v.size()), SQLITE_STATIC), what,
               id);
  }
  void bind_floats(sqlite3_stmt* s, int i, const std::vector<float>& v, const char* what,
                   ObjectId id) {
    encode_floats(v, blob);
    const int rc = blob.empty() ? sqlite3_bind_zeroblob(s, i, 0)
                                : sqlite3_bind_blob(s, i, blob.data(),
                                                    static_cast<int>(blob.size()), SQLITE_STATIC);
    check_bind(rc, what, id);
  }
  void run(sqlite3_stmt* s, const char* what, ObjectId id = kNoId) const {
    if (sqlite3_step(s) != SQLITE_DONE) {
      const std::string msg = sqlite3_errmsg(db);
      sqlite3_reset(s);
      fail(what, id, msg);
    }
    sqlite3_reset(s);
  }

  void write_entry(const ObjectEntry& e) {
    const ObjectId id = e.id;
    sqlite3_stmt* s = upsert_object.get();
    bind(s, 1, std::int64_t{id}, "Objects", id);
    bind(s, 2, std::string_view(e.category), "Objects", id);
    bind(s, 3, e.box.volume(), "Objects", id);
    run(s, "writing Objects", id);

    s = upsert_details.get();
    const char* w = "writing object_details";
    bind(s, 1, std::int64_t{id}, w, id);
    bind(s, 2, to_string(e.state), w, id);
    bind(s, 3, std::int64_t{e.dynamic ? 1 : 0}, w, id);
    bind(s, 4, static_cast<std::int64_t>(e.revision), w, id);
    bind(s, 5, std::int64_t{e.observation_count}, w, id);
    bind(s, 6, std::int64_t{e.box_observation_count}, w, id);
    bind(s, 7, std::int64_t{e.first_seen_frame}, w, id);
    bind(s, 8, std::int64_t{e.last_seen_frame}, w, id);
    bind(s, 9, std::int64_t{e.first_seen_stamp}, w, id);
    bind(s, 10, std::int64_t{e.last_seen_stamp}, w, id);
    for (int k = 0; k < 3; ++k) {
      bind(s, 11 + k, e.box.min[k], w, id);
      bind(s, 14 + k, e.box.max[k], w, id);
    }
    bind(s, 17, static_cast<std::int64_t>(e.reid_revision), w, id);
    run(s, w, id);

    bind(delete_votes.get(), 1, std::int64_t{id}, "object_category_votes", id);
    run(delete_votes.get(), "clearing object_category_votes", id);
    for (const auto& [category, votes] : e.category_votes) {
      s = insert_vote.get();
      bind(s, 1, std::int64_t{id}, "object_category_votes", id);
      bind(s, 2, std::string_view(category), "object_category_votes", id);
      bind(s, 3, std::int64_t{votes}, "object_category_votes", id);
      run(s, "writing object_category_votes", id);
    }

    bind(delete_features.get(), 1, std::int64_t{id}, "object_features", id);
    run(delete_features.get(), "clearing object_features", id);
    const Feature* feats[3] = {&e.obj_feat, &e.dino_feat, &e.ctx_feat};
    for (int k = 0; k < 3; ++k) {
      const Feature& f = *feats[k];
      if (f.model.empty() && f.values.empty()) continue;  // an unset slot has no row
      s = insert_feature.get();
      bind(s, 1, std::int64_t{id}, "object_features", id);
      bind(s, 2, std::string_view(kSlotNames[k]), "object_features", id);
      bind(s, 3, std::string_view(f.model), "object_features", id);
      bind(s, 4, static_cast<std::int64_t>(f.values.size()), "object_features", id);
      bind_floats(s, 5, f.values, "object_features", id);
      run(s, "writing object_features", id);
    }

    bind(delete_relations.get(), 1, std::int64_t{id}, "object_relations", id);
    run(delete_relations.get(), "clearing object_relations", id);
    for (const RelatedObject& r : e.related) {
      s = insert_relation.get();
      bind(s, 1, std::int64_t{id}, "object_relations", id);
      bind(s, 2, to_string(r.relation), "object_relations", id);
      bind(s, 3, std::int64_t{r.other_id}, "object_relations", id);
      run(s, "writing object_relations", id);
    }
  }

  void remove_object(ObjectId id) {
    bind(delete_object.get(), 1, std::int64_t{id}, "Objects", id);
    run(delete_object.get(), "deleting from Objects", id);
    bind(delete_object_frames.get(), 1, std::int64_t{id}, "Objects_Frames", id);
    run(delete_object_frames.get(), "deleting from Objects_Frames", id);
    bind(delete_object_observations.get(), 1, std::int64_t{id}, "frame_observations", id);
    run(delete_object_observations.get(), "deleting from frame_observations", id);
  }

  void repoint(ObjectId removed, ObjectId survivor) {
    sqlite3_stmt* s = repoint_frames.get();
    bind(s, 1, std::int64_t{removed}, "Objects_Frames", removed);
    bind(s, 2, std::int64_t{survivor}, "Objects_Frames", removed);
    run(s, "re-pointing Objects_Frames to the survivor", removed);
    s = repoint_observations.get();
    bind(s, 1, std::int64_t{removed}, "frame_observations", removed);
    bind(s, 2, std::int64_t{survivor}, "frame_observations", removed);
    run(s, "re-pointing frame_observations to the survivor", removed);
    bind(delete_object_frames.get(), 1, std::int64_t{removed}, "Objects_Frames", removed);
    run(delete_object_frames.get(), "deleting from Objects_Frames", removed);
  }

  void write_frame(const FrameRecord& f) {
    sqlite3_stmt* s = insert_frame.get();
    const char* w = "writing frames";
    const Eigen::Quaterniond q(f.pose.R);
    bind(s, 1, std::int64_t{f.frame_id}, w, kNoId);
    bind(s, 2, std::int64_t{f.stamp}, w, kNoId);
    bind(s, 3, f.pose.t.x(), w, kNoId);
    bind(s, 4, f.pose.t.y(), w, kNoId);
    bind(s, 5, f.pose.t.z(), w, kNoId);
    bind(s, 6, q.x(), w, kNoId);
    bind(s, 7, q.y(), w, kNoId);
    bind(s, 8, q.z(), w, kNoId);
    bind(s, 9, q.w(), w, kNoId);
    if (f.ctx_feat.model.empty() && f.ctx_feat.values.empty()) {
      for (int i = 10; i <= 12; ++i) check_bind(sqlite3_bind_null(s, i), w, kNoId);
    } else {
      bind(s, 10, std::string_view(f.ctx_feat.model), w, kNoId);
      bind(s, 11, static_cast<std::int64_t>(f.ctx_feat.values.size()), w, kNoId);
      bind_floats(s, 12, f.ctx_feat.values, w, kNoId);
    }
    if (sqlite3_step(s) != SQLITE_DONE) {
      const std::string msg = sqlite3_errmsg(db);
      sqlite3_reset(s);
      fail(("writing frame " + std::to_string(f.frame_id)).c_str(), kNoId, msg);
    }
    sqlite3_reset(s);
    for (ObjectId v : f.visible_ids) {
      s = insert_object_frame.get();
      bind(s, 1, std::int64_t{v}, "Objects_Frames", v);
      bind(s, 2, std::int64_t{f.frame_id}, "Objects_Frames", v);
      run(s, "writing Objects_Frames", v);
    }
    for (const FrameObservation& o : f.observations) {
      s = insert_observation.get();
      bind(s, 1, std::int64_t{f.frame_id}, "frame_observations", o.object_id);
      bind(s, 2, std::int64_t{o.detection}, "frame_observations", o.object_id);
      bind(s, 3, std::int64_t{o.object_id}, "frame_observations", o.object_id);
      run(s, "writing frame_observations", o.object_id);
    }
  }

  void write_meta(std::uint64_t version, ObjectId next_id) {
    const std::string v = std::to_string(version);
    const std::string n = std::to_string(next_id);
    for (const auto& [key, value] :
         {std::pair<const char*, const std::string*>{"memory_version", &v}, {"next_id", &n}}) {
      bind(set_meta.get(), 1, std::string_view(key), "meta", kNoId);
      bind(set_meta.get(), 2, std::string_view(*value), "meta", kNoId);
      run(set_meta.get(), "writing meta");
    }
  }

  // BEGIN IMMEDIATE ... COMMIT, rolled back when left without commit() (an exception).
  class Transaction {
   public:
    explicit Transaction(Statements& s) : s_(s) { s_.run(s_.begin.get(), "BEGIN IMMEDIATE"); }
    ~Transaction() {
      if (done_) return;
      // Some errors (SQLITE_FULL, IOERR, ...) already rolled back; ROLLBACK would then fail.
      if (!sqlite3_get_autocommit(s_.db)) {
        sqlite3_step(s_.rollback.get());
        sqlite3_reset(s_.rollback.get());
      }
    }
    Transaction(const Transaction&) = delete;
    Transaction& operator=(const Transaction&) = delete;
    void commit() {
      s_.run(s_.commit.get(), "COMMIT");
      done_ = true;
    }

   private:
    Statements& s_;
    bool done_ = false;
  };

  void record_update(const std::string& update_id, std::uint64_t version) {
    if (update_id.empty()) return;  // nothing to recognise a resend by
    bind(insert_applied.get(), 1, std::string_view(update_id), "applied_updates", kNoId);
    bind(insert_applied.get(), 2, static_cast<std::int64_t>(version), "applied_updates", kNoId);
    run(insert_applied.get(), "recording the update_id in applied_updates");
  }
};

// ---- ObjectStore --------------------------------------------------------------------------

ObjectStore::ObjectStore(const std::string& path) : path_(path) {
  const int rc =
      sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw StoreError(prefix(path_) + "cannot open: " + msg);
  }
  try {
    sqlite3_extended_result_codes(db_, 1);
    sqlite3_busy_timeout(db_, kDefaultBusyTimeoutMs);
    // No writable_schema, no journal file tricks through SQL (SQLite >= 3.26).
    sqlite3_db_config(db_, SQLITE_DBCONFIG_DEFENSIVE, 1, nullptr);
    exec("PRAGMA foreign_keys = ON");
    open_schema();
    stmts_ = std::make_unique<Statements>(db_, path_);
  } catch (...) {
    stmts_.reset();
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw;
  }
}

ObjectStore::~ObjectStore() {
  stmts_.reset();  // statements before the connection
  sqlite3_close_v2(db_);
}

void ObjectStore::set_busy_timeout_ms(int ms) { sqlite3_busy_timeout(db_, ms); }

void ObjectStore::exec(const char* sql) const {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    throw StoreError(prefix(path_) + msg + " (while running '" + sql + "')");
  }
}

void ObjectStore::open_schema() {
  // Inspect before touching anything: a file that is not POM's must not even be switched to WAL.
  auto count_tables = [&] {
    Stmt s = prepare(db_, path_, "SELECT count(*) FROM sqlite_master WHERE type = 'table'");
    if (sqlite3_step(s.get()) != SQLITE_ROW) {
      throw StoreError(prefix(path_) + "cannot read the schema: " + sqlite3_errmsg(db_));
    }
    return sqlite3_column_int64(s.get(), 0);
  };
  auto check_pom = [&] {
    sqlite3_stmt* raw = nullptr;
    const char* sql = "SELECT value FROM meta WHERE key = 'schema_version'";
    std::string version;
    if (sqlite3_prepare_v2(db_, sql, -1, &raw, nullptr) == SQLITE_OK) {
      Stmt s(raw);
      if (sqlite3_step(s.get()) == SQLITE_ROW) version = column_string(s.get(), 0);
    } else {
      sqlite3_finalize(raw);
    }
    if (version.empty()) {
      throw StoreError(prefix(path_) +
                       "not a POM object store (a database without POM's meta.schema_version)");
    }
    if (version != std::to_string(kSchemaVersion)) {
      throw StoreError(prefix(path_) + "schema_version " + version +
                       " is not the one this build reads (" + std::to_string(kSchemaVersion) + ")");
    }
    for (const char* table : kPomTables) {
      Stmt s =
          prepare(db_, path_, "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?1");
      sqlite3_bind_text(s.get(), 1, table, -1, SQLITE_STATIC);
      if (sqlite3_step(s.get()) != SQLITE_ROW) {
        throw StoreError(prefix(path_) + "not a complete POM object store: table '" + table +
                         "' is missing");
      }
    }
  };

  if (count_tables() != 0) check_pom();

  // journal_mode=WAL persists in the file; synchronous=NORMAL is safe with WAL (a power cut can
  // lose the last commits, never corrupt the file).
  exec("PRAGMA journal_mode = WAL");
  exec("PRAGMA synchronous = NORMAL");

  exec("BEGIN IMMEDIATE");
  try {
    if (count_tables() == 0) {  // again under the write lock: another process may have won
      exec(kSchemaSql);
      const std::string meta = "INSERT INTO meta(key, value) VALUES ('schema_version', '" +
                               std::to_string(kSchemaVersion) +
                               "'), ('memory_version', '0'), ('next_id', '0')";
      exec(meta.c_str());
    } else {
      check_pom();
    }
    exec("COMMIT");
  } catch (...) {
    if (!sqlite3_get_autocommit(db_)) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

void ObjectStore::commit(const PreparedUpdate& prepared) {
  if (prepared.duplicate) return;
  Statements& s = *stmts_;
  s.context = "commit of update '" + prepared.update_id + "'";
  Statements::Transaction tx(s);
  for (const ObjectEntry& e : prepared.upserts) s.write_entry(e);
  for (const auto& [removed, survivor] : prepared.merged_into) {
    s.repoint(removed, survivor);
    s.remove_object(removed);
  }
  for (ObjectId id : prepared.removals) s.remove_object(id);
  if (prepared.frame) s.write_frame(*prepared.frame);
  s.record_update(prepared.update_id, prepared.new_version);
  s.write_meta(prepared.new_version, prepared.next_id);
  tx.commit();
}

void ObjectStore::save(const MemorySnapshot& snapshot) {
  Statements& s = *stmts_;
  s.context = "save of a snapshot";
  Statements::Transaction tx(s);
  exec(
      "DELETE FROM Objects_Frames; DELETE FROM frame_observations; DELETE FROM frames; "
      "DELETE FROM applied_updates; "
      "DELETE FROM object_relations; DELETE FROM object_features; "
      "DELETE FROM object_category_votes; DELETE FROM object_details; DELETE FROM Objects;");
  for (const ObjectEntry& e : snapshot.entries) s.write_entry(e);
  for (const FrameRecord& f : snapshot.frames) s.write_frame(f);
  // A snapshot does not say at which version each update was applied; the rowid keeps the order.
  for (const std::string& id : snapshot.applied_update_ids) s.record_update(id, snapshot.version);
  s.write_meta(snapshot.version, snapshot.next_id);
  tx.commit();
}

MemorySnapshot ObjectStore::load() const {
  const std::string where = prefix(path_) + "load";
  auto step = [&](sqlite3_stmt* st) {
    const int rc = sqlite3_step(st);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) {
      throw StoreError(where + ": " + sqlite3_errmsg(db_));
    }
    return rc == SQLITE_ROW;
  };

  // One read transaction, so that the snapshot is of one commit.
  exec("BEGIN");
  struct EndRead {
    sqlite3* db;
    ~EndRead() {
      if (!sqlite3_get_autocommit(db)) sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr);
    }
  } end_read{db_};

  MemorySnapshot out;
  try {
    std::map<ObjectId, std::size_t> index;
    {
      Stmt st = prepare(db_, path_,
                        "SELECT o.object_id, o.category, d.state, d.dynamic, d.revision, "
                        "d.observation_count, d.box_observation_count, d.first_seen_frame, "
                        "d.last_seen_frame, d.first_seen_stamp_ns, d.last_seen_stamp_ns, "
                        "d.min_x, d.min_y, d.min_z, d.max_x, d.max_y, d.max_z, "
                        "d.object_id IS NULL, d.reid_revision FROM Objects o LEFT JOIN object_details d "
                        "ON d.object_id = o.object_id ORDER BY o.object_id");
      sqlite3_stmt* s = st.get();
      while (step(s)) {
        ObjectEntry e;
        e.id = sqlite3_column_int64(s, 0);
        if (sqlite3_column_int(s, 17) != 0) {
          throw StoreError(where + ": object " + std::to_string(e.id) +
                           " has no object_details row");
        }
        e.category = column_string(s, 1);
        e.state = object_state_from_string(column_string(s, 2));
        e.dynamic = sqlite3_column_int64(s, 3) != 0;
        e.revision = static_cast<std::uint64_t>(sqlite3_column_int64(s, 4));
        e.observation_count = static_cast<std::uint32_t>(sqlite3_column_int64(s, 5));
        e.box_observation_count = static_cast<std::uint32_t>(sqlite3_column_int64(s, 6));
        e.first_seen_frame = sqlite3_column_int64(s, 7);
        e.last_seen_frame = sqlite3_column_int64(s, 8);
        e.first_seen_stamp = sqlite3_column_int64(s, 9);
        e.last_seen_stamp = sqlite3_column_int64(s, 10);
        for (int k = 0; k < 3; ++k) {
          e.box.min[k] = sqlite3_column_double(s, 11 + k);
          e.box.max[k] = sqlite3_column_double(s, 14 + k);
        }
        e.reid_revision = static_cast<std::uint64_t>(sqlite3_column_int64(s, 18));
        index[e.id] = out.entries.size();
        out.entries.push_back(std::move(e));
      }
    }
    auto entry_of = [&](ObjectId id, const char* table) -> ObjectEntry& {
      const auto it = index.find(id);
      if (it == index.end()) {
        throw StoreError(where + ": " + table + " has a row of object " + std::to_string(id) +
                         ", which is not in Objects");
      }
      return out.entries[it->second];
    };
    {
      Stmt st = prepare(db_, path_,
                        "SELECT object_id, category, votes FROM object_category_votes "
                        "ORDER BY object_id, category");
      while (step(st.get())) {
        ObjectEntry& e = entry_of(sqlite3_column_int64(st.get(), 0), "object_category_votes");
        e.category_votes[column_string(st.get(), 1)] =
            static_cast<int>(sqlite3_column_int64(st.get(), 2));
      }
    }
    {
      Stmt st =
          prepare(db_, path_, "SELECT object_id, slot, model, dim, data FROM object_features");
      sqlite3_stmt* s = st.get();
      while (step(s)) {
        const ObjectId id = sqlite3_column_int64(s, 0);
        ObjectEntry& e = entry_of(id, "object_features");
        const std::string slot = column_string(s, 1);
        Feature* f = slot == "obj"    ? &e.obj_feat
                     : slot == "dino" ? &e.dino_feat
                     : slot == "ctx"  ? &e.ctx_feat
                                      : nullptr;
        if (f == nullptr) {
          throw StoreError(where + ": object " + std::to_string(id) + " has a feature in slot '" +
                           slot + "'");
        }
        f->model = column_string(s, 2);
        const void* data = sqlite3_column_blob(s, 4);
        const int bytes = sqlite3_column_bytes(s, 4);
        f->values = decode_floats(data, bytes, sqlite3_column_int64(s, 3),
                                  where + ": object " + std::to_string(id) + " " + slot);
      }
    }
    {
      Stmt st = prepare(db_, path_, "SELECT object_id, relation, other_id FROM object_relations");
      while (step(st.get())) {
        ObjectEntry& e = entry_of(sqlite3_column_int64(st.get(), 0), "object_relations");
        e.related.push_back(
            {relation_from_string(column_string(st.get(), 1)), sqlite3_column_int64(st.get(), 2)});
      }
      for (ObjectEntry& e : out.entries) std::sort(e.related.begin(), e.related.end());
    }
    {
      Stmt st = prepare(db_, path_,
                        "SELECT frame_id, stamp_ns, tx, ty, tz, qx, qy, qz, qw, ctx_model, "
                        "ctx_dim, ctx FROM frames ORDER BY frame_id");
      sqlite3_stmt* s = st.get();
      while (step(s)) {
        FrameRecord f;
        f.frame_id = sqlite3_column_int64(s, 0);
        f.stamp = sqlite3_column_int64(s, 1);
        f.pose.t = {sqlite3_column_double(s, 2), sqlite3_column_double(s, 3),
                    sqlite3_column_double(s, 4)};
        const Eigen::Quaterniond q(sqlite3_column_double(s, 8), sqlite3_column_double(s, 5),
                                   sqlite3_column_double(s, 6), sqlite3_column_double(s, 7));
        f.pose.R = q.normalized().toRotationMatrix();
        if (sqlite3_column_type(s, 9) != SQLITE_NULL || sqlite3_column_type(s, 11) != SQLITE_NULL) {
          f.ctx_feat.model = column_string(s, 9);
          f.ctx_feat.values = decode_floats(
              sqlite3_column_blob(s, 11), sqlite3_column_bytes(s, 11), sqlite3_column_int64(s, 10),
              where + ": frame " + std::to_string(f.frame_id) + " ctx");
        }
        out.frames.push_back(std::move(f));
      }
    }
    {
      Stmt st = prepare(db_, path_,
                        "SELECT frame_id, object_id FROM Objects_Frames "
                        "ORDER BY frame_id, object_id");
      std::size_t i = 0;  // both sorted by frame_id: one merge pass
      while (step(st.get())) {
        const FrameId fid = sqlite3_column_int64(st.get(), 0);
        while (i < out.frames.size() && out.frames[i].frame_id < fid) ++i;
        if (i < out.frames.size() && out.frames[i].frame_id == fid) {
          out.frames[i].visible_ids.push_back(sqlite3_column_int64(st.get(), 1));
        }
      }
    }
    {
      Stmt st = prepare(db_, path_,
                        "SELECT frame_id, detection, object_id FROM frame_observations "
                        "ORDER BY frame_id, detection");
      std::size_t i = 0;
      while (step(st.get())) {
        const FrameId fid = sqlite3_column_int64(st.get(), 0);
        while (i < out.frames.size() && out.frames[i].frame_id < fid) ++i;
        if (i < out.frames.size() && out.frames[i].frame_id == fid) {
          out.frames[i].observations.push_back(
              {int(sqlite3_column_int64(st.get(), 1)), sqlite3_column_int64(st.get(), 2)});
        }
      }
    }
    {
      Stmt st = prepare(db_, path_, "SELECT key, value FROM meta");
      while (step(st.get())) {
        const std::string key = column_string(st.get(), 0);
        const std::string value = column_string(st.get(), 1);
        try {
          if (key == "memory_version") out.version = std::stoull(value);
          if (key == "next_id") out.next_id = std::stoll(value);
        } catch (const std::exception&) {
          throw StoreError(where + ": meta." + key + " = '" + value + "' is not an integer");
        }
      }
    }
    {
      Stmt st =
          prepare(db_, path_, "SELECT update_id FROM applied_updates ORDER BY version, rowid");
      while (step(st.get())) out.applied_update_ids.push_back(column_string(st.get(), 0));
    }
  } catch (const InputError& e) {  // a state or relation name this build does not know
    throw StoreError(where + ": " + e.what());
  }
  return out;
}

std::vector<std::vector<std::string>> ObjectStore::query(const std::string& sql) const {
  QueryGuard guard;
  guard.deadline = std::chrono::steady_clock::now() +
                   std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>(kMaxQuerySeconds));
  // Installed for preparation (where the authorizer runs) and stepping (the time limit).
  struct Hooks {
    sqlite3* db;
    Hooks(sqlite3* d, QueryGuard* g) : db(d) {
      sqlite3_set_authorizer(db, query_authorizer, g);
      sqlite3_progress_handler(db, 1000, query_progress, g);
    }
    ~Hooks() {
      sqlite3_set_authorizer(db, nullptr, nullptr);
      sqlite3_progress_handler(db, 0, nullptr, nullptr);
    }
  };
  Stmt stmt;
  {
    Hooks hooks(db_, &guard);
    sqlite3_stmt* raw = nullptr;
    const char* tail = nullptr;
    const int rc = sqlite3_prepare_v2(db_, sql.c_str(), static_cast<int>(sql.size()), &raw, &tail);
    stmt.reset(raw);
    if (!guard.denied.empty()) {
      throw InputError("query refused: " + guard.denied +
                       " is not allowed, the database is read-only for queries");
    }
    if (guard.schema_write) {
      throw InputError(
          "query refused: changing the schema is not allowed, the database is "
          "read-only for queries");
    }
    if (rc != SQLITE_OK) throw InputError(std::string("query refused: ") + sqlite3_errmsg(db_));
    if (!stmt) throw InputError("query refused: the SQL holds no statement");
    if (tail != nullptr && !only_trivia(tail, sql.c_str() + sql.size())) {
      throw InputError("query refused: only one statement is allowed, but more SQL follows '" +
                       std::string(sql.c_str(), tail) + "'");
    }
    if (!sqlite3_stmt_readonly(stmt.get())) {
      throw InputError(
          "query refused: the statement would change the database; queries are "
          "read-only");
    }

    std::vector<std::vector<std::string>> rows;
    const int n = sqlite3_column_count(stmt.get());
    rows.emplace_back();
    for (int i = 0; i < n; ++i) {
      const char* name = sqlite3_column_name(stmt.get(), i);
      rows.back().push_back(name ? name : "");
    }
    for (;;) {
      const int step = sqlite3_step(stmt.get());
      if (step == SQLITE_DONE) break;
      if (step != SQLITE_ROW) {
        if (guard.timed_out) {
          throw InputError("query stopped: it ran longer than " +
                           std::to_string(static_cast<int>(kMaxQuerySeconds)) + " s");
        }
        throw InputError(std::string("query failed: ") + sqlite3_errmsg(db_));
      }
      if (rows.size() > kMaxQueryRows) {  // header + kMaxQueryRows rows already
        std::vector<std::string> note(static_cast<std::size_t>(std::max(n, 1)));
        note[0] = "(truncated: more than " + std::to_string(kMaxQueryRows) + " rows)";
        rows.push_back(std::move(note));
        break;
      }
      std::vector<std::string> row;
      row.reserve(static_cast<std::size_t>(n));
      for (int i = 0; i < n; ++i) {
        switch (sqlite3_column_type(stmt.get(), i)) {
          case SQLITE_NULL:
            row.emplace_back("NULL");
            break;
          case SQLITE_FLOAT:
            row.push_back(real_text(sqlite3_column_double(stmt.get(), i)));
            break;
          case SQLITE_BLOB:
            row.push_back("<blob of " + std::to_string(sqlite3_column_bytes(stmt.get(), i)) +
                          " bytes>");
            break;
          default:
            row.push_back(column_string(stmt.get(), i));
        }
      }
      rows.push_back(std::move(row));
    }
    stmt.reset();  // ends the read transaction before the hooks go
    return rows;
  }
}

}  // namespace pom
