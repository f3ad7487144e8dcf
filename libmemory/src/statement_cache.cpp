#include "statement_cache.hpp"

#include <string>
#include <utility>

#include "pom/memory/errors.hpp"
#include "pom/memory/limits.hpp"
#include "pom/memory/memory.hpp"
#include "store_codec.hpp"

namespace pom {
namespace store {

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

void exec(sqlite3* db, const std::string& path, const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : sqlite3_errmsg(db);
    sqlite3_free(err);
    throw StoreError(prefix(path) + msg + " (while running '" + sql + "')");
  }
}

}  // namespace store

ObjectStore::Statements::Statements(sqlite3* d, const std::string& p) : db(d), path(p) {
  auto prep = [&](const char* sql) { return store::prepare(db, path, sql); };
  begin = prep("BEGIN IMMEDIATE");
  commit = prep("COMMIT");
  rollback = prep("ROLLBACK");
  savepoint = prep("SAVEPOINT batch");
  release = prep("RELEASE batch");
  rollback_to = prep("ROLLBACK TO batch");
  upsert_object = prep(
      "INSERT INTO Objects(object_id, category, volume) VALUES(?1, ?2, ?3) "
      "ON CONFLICT(object_id) DO UPDATE SET category = excluded.category, "
      "volume = excluded.volume");
  upsert_details = prep(
      "INSERT OR REPLACE INTO object_details(object_id, state, dynamic, revision, "
      "observation_count, box_observation_count, first_seen_frame, last_seen_frame, "
      "first_seen_stamp_ns, last_seen_stamp_ns, min_x, min_y, min_z, max_x, max_y, max_z, "
      "reid_revision, status, carried, camera_x, camera_y, camera_z, absent_evidence, "
      "camera_vx, camera_vy, camera_vz) "
      "VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, "
      "?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26)");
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
  insert_history = prep(
      "INSERT INTO object_history(object_id, field, frame_id, stamp_ns, value) "
      "VALUES(?1, ?2, ?3, ?4, ?5)");
  insert_observation =
      prep("INSERT INTO frame_observations(frame_id, detection, object_id) VALUES(?1, ?2, ?3)");
  repoint_observations = prep("UPDATE frame_observations SET object_id = ?2 WHERE object_id = ?1");
  delete_object_observations = prep("DELETE FROM frame_observations WHERE object_id = ?1");
  insert_keyframe = prep(
      "INSERT OR REPLACE INTO keyframes(frame_id, stamp_ns, width, height, fx, fy, cx, cy, bytes, "
      "jpeg) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)");
  {
    Stmt total = prep("SELECT coalesce(sum(bytes), 0) FROM keyframes");
    if (sqlite3_step(total.get()) == SQLITE_ROW) {
      keyframe_bytes = std::uint64_t(sqlite3_column_int64(total.get(), 0));
    }
  }
  insert_action = prep(
      "INSERT INTO actions(update_id, stamp_ns, frame_id, verb, state, object_ids, narration, "
      "decided_by, state_by, success, object_id) "
      "VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)");
  insert_applied = prep("INSERT INTO applied_updates(update_id, version) VALUES(?1, ?2)");
  insert_refused = prep(
      "INSERT OR IGNORE INTO refused_updates(update_id, reason) SELECT ?1, ?2 "
      "WHERE NOT EXISTS (SELECT 1 FROM applied_updates WHERE update_id = ?1)");
  trim_refused = prep(
      "DELETE FROM refused_updates WHERE rowid <= "
      "(SELECT max(rowid) FROM refused_updates) - ?1");
  set_meta = prep(
      "INSERT INTO meta(key, value) VALUES(?1, ?2) "
      "ON CONFLICT(key) DO UPDATE SET value = excluded.value");
}

void ObjectStore::Statements::fail(const char* what, ObjectId id, const std::string& msg) const {
  std::string m = store::prefix(path) + context + ": " + what;
  if (id != kNoId) m += " (object " + std::to_string(id) + ")";
  throw StoreError(m + ": " + msg);
}

void ObjectStore::Statements::check_bind(int rc, const char* what, ObjectId id) const {
  if (rc != SQLITE_OK) fail(what, id, sqlite3_errmsg(db));
}
void ObjectStore::Statements::bind(sqlite3_stmt* s, int i, std::int64_t v, const char* what,
                                   ObjectId id) const {
  check_bind(sqlite3_bind_int64(s, i, v), what, id);
}
void ObjectStore::Statements::bind(sqlite3_stmt* s, int i, double v, const char* what,
                                   ObjectId id) const {
  check_bind(sqlite3_bind_double(s, i, v), what, id);
}
void ObjectStore::Statements::bind(sqlite3_stmt* s, int i, std::string_view v, const char* what,
                                   ObjectId id) const {
  check_bind(sqlite3_bind_text(s, i, v.data(), static_cast<int>(v.size()), SQLITE_STATIC), what,
             id);
}
void ObjectStore::Statements::bind_floats(sqlite3_stmt* s, int i, const std::vector<float>& v,
                                          const char* what, ObjectId id) {
  store::encode_floats(v, blob);
  const int rc = blob.empty() ? sqlite3_bind_zeroblob(s, i, 0)
                              : sqlite3_bind_blob(s, i, blob.data(), static_cast<int>(blob.size()),
                                                  SQLITE_STATIC);
  check_bind(rc, what, id);
}
void ObjectStore::Statements::run(sqlite3_stmt* s, const char* what, ObjectId id) const {
  if (sqlite3_step(s) != SQLITE_DONE) {
    const std::string msg = sqlite3_errmsg(db);
    sqlite3_reset(s);
    fail(what, id, msg);
  }
  sqlite3_reset(s);
}

void ObjectStore::Statements::remove_object(ObjectId id) {
  bind(delete_object.get(), 1, std::int64_t{id}, "Objects", id);
  run(delete_object.get(), "deleting from Objects", id);
  bind(delete_object_frames.get(), 1, std::int64_t{id}, "Objects_Frames", id);
  run(delete_object_frames.get(), "deleting from Objects_Frames", id);
  bind(delete_object_observations.get(), 1, std::int64_t{id}, "frame_observations", id);
  run(delete_object_observations.get(), "deleting from frame_observations", id);
}

void ObjectStore::Statements::repoint(ObjectId removed, ObjectId survivor) {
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

void ObjectStore::Statements::write_meta(std::uint64_t version, ObjectId next_id) {
  const std::string v = std::to_string(version);
  const std::string n = std::to_string(next_id);
  for (const auto& [key, value] :
       {std::pair<const char*, const std::string*>{"memory_version", &v}, {"next_id", &n}}) {
    bind(set_meta.get(), 1, std::string_view(key), "meta", kNoId);
    bind(set_meta.get(), 2, std::string_view(*value), "meta", kNoId);
    run(set_meta.get(), "writing meta");
  }
}

void ObjectStore::Statements::record_update(const std::string& update_id, std::uint64_t version) {
  if (update_id.empty()) return;  // nothing to recognise a resend by
  bind(insert_applied.get(), 1, std::string_view(update_id), "applied_updates", kNoId);
  bind(insert_applied.get(), 2, static_cast<std::int64_t>(version), "applied_updates", kNoId);
  run(insert_applied.get(), "recording the update_id in applied_updates");
}

void ObjectStore::Statements::refuse(const std::string& update_id, const std::string& reason) {
  if (update_id.empty()) return;
  const std::string_view why = std::string_view(reason).substr(0, kMaxRefusalReason);
  bind(insert_refused.get(), 1, std::string_view(update_id), "refused_updates", kNoId);
  bind(insert_refused.get(), 2, why, "refused_updates", kNoId);
  run(insert_refused.get(), "recording the refused update_id");
  bind(trim_refused.get(), 1, static_cast<std::int64_t>(Memory::kMaxRememberedRejections),
       "refused_updates", kNoId);
  run(trim_refused.get(), "keeping the newest refused update ids");
}

void ObjectStore::Statements::write_history(const HistoryEvent& e) {
  sqlite3_stmt* s = insert_history.get();
  const char* w = "writing object_history";
  bind(s, 1, std::int64_t{e.object_id}, w, e.object_id);
  bind(s, 2, to_string(e.field), w, e.object_id);
  bind(s, 3, std::int64_t{e.frame}, w, e.object_id);
  bind(s, 4, std::int64_t{e.stamp}, w, e.object_id);
  bind(s, 5, std::string_view(e.value), w, e.object_id);
  run(s, w, e.object_id);
}

}  // namespace pom
