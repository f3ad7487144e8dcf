#include "pom/memory/store_reader.hpp"

#include <sqlite3.h>

#include "pom/memory/errors.hpp"
#include "query_guard.hpp"
#include "statement_cache.hpp"
#include "store_codec.hpp"
#include "store_row.hpp"

namespace pom {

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
  const std::string where = store::prefix(path_) + "memory_version";
  if (!step(db_, s.get(), where)) return 0;
  const store::Row r(s.get(), where, "meta");
  const std::string value = r.text(0);
  std::size_t end = 0;
  try {
    if (value.find_first_not_of("0123456789") == std::string::npos) {
      const std::uint64_t v = std::stoull(value, &end);
      if (end == value.size()) return v;
    }
  } catch (const std::exception&) {  // out of range
  }
  r.fail(0, "'" + value + "' is not a non-negative integer");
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
    store::Row r(st.get(), where, "frames");
    while (step(db_, st.get(), where)) out.push_back(store::read_frame_row(r));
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
  store::Row r(s.get(), store::prefix(path_) + "reading keyframes", "keyframes");
  r.name("frame " + std::to_string(frame));
  constexpr std::int64_t kMaxSide = 1 << 16;
  Keyframe k;
  k.intrinsics.width = int(r.integer(0, 1, kMaxSide));
  k.intrinsics.height = int(r.integer(1, 1, kMaxSide));
  k.intrinsics.fx = r.real(2);
  k.intrinsics.fy = r.real(3);
  k.intrinsics.cx = r.real(4);
  k.intrinsics.cy = r.real(5);
  if (sqlite3_column_type(s.get(), 6) != SQLITE_BLOB || sqlite3_column_bytes(s.get(), 6) == 0) {
    r.fail(6, "is not a JPEG (an empty or non-BLOB value)");
  }
  const auto* data = static_cast<const char*>(sqlite3_column_blob(s.get(), 6));
  k.jpeg.assign(data, std::size_t(sqlite3_column_bytes(s.get(), 6)));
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
                   "SELECT field, frame_id, stamp_ns, value, rowid FROM object_history "
                   "WHERE object_id = ?1 ORDER BY rowid");
  sqlite3_bind_int64(s.get(), 1, object);
  const std::string where = store::prefix(path_) + "reading object_history";
  store::Row r(s.get(), where, "object_history");
  while (step(db_, s.get(), where)) {
    r.name("rowid " + r.id_text(4));
    HistoryEvent h;
    h.object_id = object;
    h.field = r.parsed(0, [](const std::string& t) { return history_field_from_string(t); });
    h.frame = r.integer(1);
    h.stamp = r.integer(2);
    h.value = r.text(3);
    out.push_back(std::move(h));
  }
  return out;
}

}  // namespace pom
