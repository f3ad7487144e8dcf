#include "pom/memory/object_store.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "pom/memory/errors.hpp"
#include "query_guard.hpp"
#include "statement_cache.hpp"
#include "store_codec.hpp"
#include "store_schema.hpp"

// The store is split by concern: the schema in store_schema.cpp, rows <-> entries in
// store_codec.cpp, the cached statements of commit() in statement_cache.cpp and the sandbox of
// query() in query_guard.cpp. This file opens the store and commits, saves and loads.

namespace pom {

using store::column_string;
using store::decode_floats;
using store::prepare;
using store::Stmt;

namespace {

constexpr int kDefaultBusyTimeoutMs = 2000;

}  // namespace

ObjectStore::ObjectStore(const std::string& path) : path_(path) {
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

void ObjectStore::set_keyframe_budget_bytes(std::uint64_t bytes) {
  stmts_->keyframe_budget = bytes;
}

std::uint64_t ObjectStore::keyframe_bytes() const { return stmts_->keyframe_bytes; }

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

void ObjectStore::save(const MemorySnapshot& snapshot) {
  Statements& s = *stmts_;
  s.context = "save of a snapshot";
  Statements::Transaction tx(s);
  exec(
      "DELETE FROM Objects_Frames; DELETE FROM frame_observations; DELETE FROM frames; "
      "DELETE FROM object_history; DELETE FROM keyframes; DELETE FROM actions; "
      "DELETE FROM applied_updates; "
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
  s.write_meta(snapshot.version, snapshot.next_id);
  tx.commit();
}

MemorySnapshot ObjectStore::load() const { return store::load_snapshot(db_, path_); }

MemorySnapshot store::load_snapshot(sqlite3* db_, const std::string& path_) {
  const std::string where = store::prefix(path_) + "load";
  auto step = [&](sqlite3_stmt* st) {
    const int rc = sqlite3_step(st);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) {
      throw StoreError(where + ": " + sqlite3_errmsg(db_));
    }
    return rc == SQLITE_ROW;
  };

  // One read transaction, so that the snapshot is of one commit.
  store::exec(db_, path_, "BEGIN");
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
      Stmt st = prepare(db_, path_, store::kEntrySelectSql);
      sqlite3_stmt* s = st.get();
      while (step(s)) {
        ObjectEntry e = store::read_entry_row(s, where);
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
        Feature* f = store::feature_slot(e, slot);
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
      Stmt st = prepare(db_, path_, store::kFrameSelectSql);
      sqlite3_stmt* s = st.get();
      while (step(s)) {
        FrameRecord f = store::read_frame_row(s, where);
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
      // In the order they were written (rowid), which is the order they were made.
      Stmt st = prepare(db_, path_,
                        "SELECT object_id, field, frame_id, stamp_ns, value FROM object_history "
                        "ORDER BY rowid");
      while (step(st.get())) {
        HistoryEvent h;
        h.object_id = sqlite3_column_int64(st.get(), 0);
        h.field = history_field_from_string(column_string(st.get(), 1));
        h.frame = sqlite3_column_int64(st.get(), 2);
        h.stamp = sqlite3_column_int64(st.get(), 3);
        h.value = column_string(st.get(), 4);
        out.history.push_back(std::move(h));
      }
    }
    {
      // A read-only reader may open a version 2 store, which has no action buffer.
      Stmt has = prepare(db_, path_,
                         "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'actions'");
      if (step(has.get())) {
        Stmt st = prepare(db_, path_, store::kActionSelectSql);
        while (step(st.get())) out.actions.push_back(store::read_action_row(st.get(), where));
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
  return store::run_read_only_query(db_, sql, kMaxQueryRows, kMaxQuerySeconds);
}

}  // namespace pom
