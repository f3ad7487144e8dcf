#include "pom/memory/object_store.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "pom/memory/errors.hpp"
#include "pom/memory/store_lock.hpp"
#include "query_guard.hpp"
#include "statement_cache.hpp"
#include "store_codec.hpp"
#include "store_schema.hpp"

// The store is split by concern: the schema in store_schema.cpp, rows <-> entries in
// store_codec.cpp, the loader and what it checks in store_load.cpp, the cached statements of
// commit() in statement_cache.cpp, the sandbox of query() in query_guard.cpp and the one-writer
// lock in store_lock.cpp. This file opens the store and commits and saves.

namespace pom {

using store::prepare;
using store::Stmt;

namespace {

constexpr int kDefaultBusyTimeoutMs = 2000;
constexpr const char* kFileSuffixes[] = {"", "-wal", "-shm", "-journal"};

}  // namespace

bool ObjectStore::exists(const std::string& path) {
  std::error_code ec;
  return std::filesystem::exists(path, ec) || std::filesystem::exists(path + "-wal", ec);
}

ObjectStore::ObjectStore(const std::string& path, OpenMode mode) : path_(path) {
  if (path != ":memory:" && !path.empty()) {  // "" is SQLite's private temporary database
    lock_ = std::make_unique<StoreLock>(path);
    if (mode == OpenMode::kCreateNew && exists(path)) {
      throw StoreError(store::prefix(path_) + "already holds a memory");
    }
    if (mode == OpenMode::kReplace) {
      for (const char* suffix : kFileSuffixes) {
        std::error_code ec;
        std::filesystem::remove(path + suffix, ec);
        if (ec) {
          throw StoreError(store::prefix(path_) + "cannot remove " + path + suffix + ": " +
                           ec.message());
        }
      }
    }
  }
  const int rc =
      sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw StoreError(store::prefix(path_) + "cannot open: " + msg);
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

void ObjectStore::exec(const char* sql) const { store::exec(db_, path_, sql); }

void ObjectStore::open_schema() { store::open_schema(db_, path_, kSchemaVersion); }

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
  const std::uint64_t keyframe_bytes = s.keyframe_bytes;
  try {
    if (prepared.frame) s.write_frame(*prepared.frame);
    if (s.keyframe_bytes > s.keyframe_budget) thin_keyframes();
    for (const HistoryEvent& h : prepared.history) s.write_history(h);
    for (const ActionRecord& a : prepared.actions) s.write_action(a, prepared.update_id);
    s.record_update(prepared.update_id, prepared.new_version);
    s.write_meta(prepared.new_version, prepared.next_id);
    tx.commit();
  } catch (...) {
    s.keyframe_bytes = keyframe_bytes;  // rolled back with the transaction
    throw;
  }
}

ObjectStore::Group::Group(ObjectStore& store)
    : store_(store), keyframe_bytes_(store.stmts_->keyframe_bytes) {
  Statements& s = *store_.stmts_;
  s.context = "a group of batches";
  s.run(s.begin.get(), "BEGIN IMMEDIATE");
  s.in_group = true;
}

ObjectStore::Group::~Group() {
  if (!open_) return;
  Statements& s = *store_.stmts_;
  if (!sqlite3_get_autocommit(s.db)) s.step_quietly(s.rollback.get());
  s.keyframe_bytes = keyframe_bytes_;  // rolled back with the group
  s.in_group = false;
}

void ObjectStore::Group::commit() {
  Statements& s = *store_.stmts_;
  s.context = "commit of a group of batches";
  s.run(s.commit.get(), "COMMIT");  // on failure the group stays open: the destructor rolls back
  s.in_group = false;
  open_ = false;
}

void ObjectStore::set_keyframe_budget_bytes(std::uint64_t bytes) {
  stmts_->keyframe_budget = bytes;
}

std::uint64_t ObjectStore::keyframe_bytes() const { return stmts_->keyframe_bytes; }

std::optional<StampNs> ObjectStore::last_keyframe_stamp() const {
  Stmt s = prepare(db_, path_, "SELECT max(stamp_ns) FROM keyframes");
  if (sqlite3_step(s.get()) != SQLITE_ROW || sqlite3_column_type(s.get(), 0) == SQLITE_NULL) {
    return std::nullopt;
  }
  return sqlite3_column_int64(s.get(), 0);
}

void ObjectStore::thin_keyframes() {
  // Oldest thinned first: every second keyframe from the oldest is deleted until the total is
  // at 90 % of the budget (so that thinning does not run again at the next keyframe); a pass
  // that reaches the newest starts again from the oldest. The newest keyframe is kept.
  Statements& s = *stmts_;
  const std::uint64_t target = s.keyframe_budget / 10 * 9;
  Stmt list = prepare(db_, path_, "SELECT frame_id, bytes FROM keyframes ORDER BY frame_id");
  std::vector<std::pair<std::int64_t, std::uint64_t>> kept;
  while (sqlite3_step(list.get()) == SQLITE_ROW) {
    kept.emplace_back(sqlite3_column_int64(list.get(), 0),
                      std::uint64_t(sqlite3_column_int64(list.get(), 1)));
  }
  Stmt del = prepare(db_, path_, "DELETE FROM keyframes WHERE frame_id = ?1");
  while (s.keyframe_bytes > target && kept.size() > 1) {
    std::vector<std::pair<std::int64_t, std::uint64_t>> next;
    for (std::size_t i = 0; i < kept.size(); ++i) {
      const bool drop = i % 2 == 1 && i + 1 < kept.size() && s.keyframe_bytes > target;
      if (!drop) {
        next.push_back(kept[i]);
        continue;
      }
      s.bind(del.get(), 1, std::int64_t{kept[i].first}, "thinning keyframes", Statements::kNoId);
      s.run(del.get(), "thinning keyframes");
      s.keyframe_bytes -= kept[i].second;
    }
    if (next.size() == kept.size()) {
      // Two keyframes left, both needed: the older goes.
      s.bind(del.get(), 1, std::int64_t{next.front().first}, "thinning keyframes",
             Statements::kNoId);
      s.run(del.get(), "thinning keyframes");
      s.keyframe_bytes -= next.front().second;
      next.erase(next.begin());
    }
    kept = std::move(next);
  }
}

void ObjectStore::refuse(const std::string& update_id, const std::string& reason) {
  Statements& s = *stmts_;
  s.context = "record of the refused update '" + update_id + "'";
  Statements::Transaction tx(s);
  s.refuse(update_id, reason);
  tx.commit();
}

void ObjectStore::save(const MemorySnapshot& snapshot) {
  Statements& s = *stmts_;
  s.context = "save of a snapshot";
  Statements::Transaction tx(s);
  exec(
      "DELETE FROM Objects_Frames; DELETE FROM frame_observations; DELETE FROM frames; "
      "DELETE FROM object_history; DELETE FROM keyframes; DELETE FROM actions; "
      "DELETE FROM applied_updates; DELETE FROM refused_updates; "
      "DELETE FROM object_relations; DELETE FROM object_features; "
      "DELETE FROM object_category_votes; DELETE FROM object_details; DELETE FROM Objects;");
  s.keyframe_bytes = 0;
  for (const ObjectEntry& e : snapshot.entries) s.write_entry(e);
  for (const FrameRecord& f : snapshot.frames) s.write_frame(f);
  for (const HistoryEvent& h : snapshot.history) s.write_history(h);
  // A snapshot does not say which update recorded each action.
  for (const ActionRecord& a : snapshot.actions) s.write_action(a, "");
  // A snapshot does not say at which version each update was applied; the rowid keeps the order.
  for (const std::string& id : snapshot.applied_update_ids) s.record_update(id, snapshot.version);
  for (const auto& [id, reason] : snapshot.refused_updates) s.refuse(id, reason);
  s.write_meta(snapshot.version, snapshot.next_id);
  tx.commit();
}

MemorySnapshot ObjectStore::load() const { return store::load_snapshot(db_, path_); }

std::vector<std::vector<std::string>> ObjectStore::query(const std::string& sql) const {
  return store::run_read_only_query(db_, sql, kMaxQueryRows, kMaxQuerySeconds);
}

}  // namespace pom
