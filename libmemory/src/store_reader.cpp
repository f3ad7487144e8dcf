#include "pom/memory/store_reader.hpp"

#include <sqlite3.h>

#include "pom/memory/errors.hpp"
#include "query_guard.hpp"
#include "statement_cache.hpp"
#include "store_codec.hpp"

namespace pom {

using store::column_string;
using store::prepare;
using store::Stmt;

namespace {

constexpr int kBusyTimeoutMs = 2000;  // the owner's commits are short; wait for them

}  // namespace

StoreReader::StoreReader(const std::string& path) : path_(path) {
  const int rc = sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw StoreError(store::prefix(path_) + "cannot open read-only: " + msg);
  }
  try {
    sqlite3_extended_result_codes(db_, 1);
    sqlite3_busy_timeout(db_, kBusyTimeoutMs);
    sqlite3_db_config(db_, SQLITE_DBCONFIG_DEFENSIVE, 1, nullptr);
    store::exec(db_, path_, "PRAGMA query_only = ON");
    Stmt version = prepare(db_, path_, "SELECT value FROM meta WHERE key = 'schema_version'");
    if (sqlite3_step(version.get()) != SQLITE_ROW) {
      throw StoreError(store::prefix(path_) + "not a POM object store (no meta.schema_version)");
    }
    Stmt keyframes =
        prepare(db_, path_, "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?1");
    sqlite3_bind_text(keyframes.get(), 1, "keyframes", -1, SQLITE_STATIC);
    has_keyframes_ = sqlite3_step(keyframes.get()) == SQLITE_ROW;
  } catch (const StoreError&) {
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw;
  } catch (const std::exception& e) {
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw StoreError(store::prefix(path_) + e.what());
  }
}

StoreReader::~StoreReader() { sqlite3_close_v2(db_); }

std::vector<std::vector<std::string>> StoreReader::query(const std::string& sql,
                                                         std::size_t max_rows,
                                                         double max_seconds) const {
  return store::run_read_only_query(db_, sql, max_rows, max_seconds);
}

namespace {

bool step(sqlite3* db, sqlite3_stmt* s, const std::string& where) {
  const int rc = sqlite3_step(s);
  if (rc != SQLITE_ROW && rc != SQLITE_DONE) throw StoreError(where + ": " + sqlite3_errmsg(db));
  return rc == SQLITE_ROW;
}

}  // namespace

std::uint64_t StoreReader::memory_version() const {
  Stmt s = prepare(db_, path_, "SELECT value FROM meta WHERE key = 'memory_version'");
  if (!step(db_, s.get(), store::prefix(path_) + "memory_version")) return 0;
  return std::stoull(column_string(s.get(), 0));
}

MemorySnapshot StoreReader::load() const { return store::load_snapshot(db_, path_); }

std::vector<FrameRecord> StoreReader::frames_after(FrameId after) const {
  const std::string where = store::prefix(path_) + "reading frames";
  std::vector<FrameRecord> out;
  // One read transaction: the frames and their Objects_Frames rows of one commit.
  store::exec(db_, path_, "BEGIN");
  struct EndRead {
    sqlite3* db;
    ~EndRead() { sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr); }
  } end{db_};
  {
    const std::string sql = std::string(store::kFrameSelectSql);
    const std::string filtered =
        sql.substr(0, sql.find(" ORDER BY")) + " WHERE frame_id > ?1 ORDER BY frame_id";
    Stmt st = prepare(db_, path_, filtered.c_str());
    sqlite3_bind_int64(st.get(), 1, after);
    while (step(db_, st.get(), where)) out.push_back(store::read_frame_row(st.get(), where));
  }
  Stmt st = prepare(db_, path_,
                    "SELECT frame_id, object_id FROM Objects_Frames WHERE frame_id > ?1 "
                    "ORDER BY frame_id, object_id");
  sqlite3_bind_int64(st.get(), 1, after);
  std::size_t i = 0;  // both sorted by frame_id: one merge pass
  while (step(db_, st.get(), where)) {
    const FrameId fid = sqlite3_column_int64(st.get(), 0);
    while (i < out.size() && out[i].frame_id < fid) ++i;
    if (i < out.size() && out[i].frame_id == fid) {
      out[i].visible_ids.push_back(sqlite3_column_int64(st.get(), 1));
    }
  }
  return out;
}

std::optional<Keyframe> StoreReader::keyframe(FrameId frame) const {
  if (!has_keyframes_) return std::nullopt;
  Stmt s = prepare(db_, path_,
                   "SELECT width, height, fx, fy, cx, cy, jpeg FROM keyframes WHERE frame_id = ?1");
  sqlite3_bind_int64(s.get(), 1, frame);
  if (!step(db_, s.get(), store::prefix(path_) + "reading keyframe " + std::to_string(frame))) {
    return std::nullopt;
  }
  Keyframe k;
  k.intrinsics.width = sqlite3_column_int(s.get(), 0);
  k.intrinsics.height = sqlite3_column_int(s.get(), 1);
  k.intrinsics.fx = sqlite3_column_double(s.get(), 2);
  k.intrinsics.fy = sqlite3_column_double(s.get(), 3);
  k.intrinsics.cx = sqlite3_column_double(s.get(), 4);
  k.intrinsics.cy = sqlite3_column_double(s.get(), 5);
  const auto* data = static_cast<const char*>(sqlite3_column_blob(s.get(), 6));
  k.jpeg.assign(data ? data : "", std::size_t(sqlite3_column_bytes(s.get(), 6)));
  return k;
}

std::vector<FrameId> StoreReader::keyframe_ids() const {
  std::vector<FrameId> out;
  if (!has_keyframes_) return out;
  Stmt s = prepare(db_, path_, "SELECT frame_id FROM keyframes ORDER BY frame_id");
  while (step(db_, s.get(), store::prefix(path_) + "reading keyframes")) {
    out.push_back(sqlite3_column_int64(s.get(), 0));
  }
  return out;
}

std::vector<FrameId> StoreReader::frames_of(ObjectId object) const {
  std::vector<FrameId> out;
  Stmt s = prepare(db_, path_,
                   "SELECT frame_id FROM Objects_Frames WHERE object_id = ?1 ORDER BY frame_id");
  sqlite3_bind_int64(s.get(), 1, object);
  while (step(db_, s.get(), store::prefix(path_) + "reading Objects_Frames")) {
    out.push_back(sqlite3_column_int64(s.get(), 0));
  }
  return out;
}

std::vector<HistoryEvent> StoreReader::history_of(ObjectId object) const {
  std::vector<HistoryEvent> out;
  Stmt s = prepare(db_, path_,
                   "SELECT field, frame_id, stamp_ns, value FROM object_history "
                   "WHERE object_id = ?1 ORDER BY rowid");
  sqlite3_bind_int64(s.get(), 1, object);
  const std::string where = store::prefix(path_) + "reading object_history";
  while (step(db_, s.get(), where)) {
    HistoryEvent h;
    h.object_id = object;
    h.field = history_field_from_string(column_string(s.get(), 0));
    h.frame = sqlite3_column_int64(s.get(), 1);
    h.stamp = sqlite3_column_int64(s.get(), 2);
    h.value = column_string(s.get(), 3);
    out.push_back(std::move(h));
  }
  return out;
}

}  // namespace pom
