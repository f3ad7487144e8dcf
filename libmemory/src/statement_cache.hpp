#pragma once
// Private to the object store: prepared-statement handles and the statements commit() and
// save() run, prepared once per store (commit() runs every frame).

#include <sqlite3.h>

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "pom/memory/object_store.hpp"

namespace pom {
namespace store {

struct StmtDeleter {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Stmt = std::unique_ptr<sqlite3_stmt, StmtDeleter>;

//! "object store 'PATH': ", the start of every message of the store.
std::string prefix(const std::string& path);
//! Prepares `sql` on `db`; throws StoreError naming the SQL and SQLite's message.
Stmt prepare(sqlite3* db, const std::string& path, const char* sql);
//! Runs `sql` (one or more statements) on `db`; throws StoreError naming it.
void exec(sqlite3* db, const std::string& path, const char* sql);

}  // namespace store

struct ObjectStore::Statements {
  using Stmt = store::Stmt;

  sqlite3* db;
  const std::string& path;
  std::string context;              // e.g. "commit of update 'u7'", for messages
  std::vector<unsigned char> blob;  // reused encoding buffer

  Stmt begin, commit, rollback;
  Stmt savepoint, release, rollback_to;  // one batch inside an ObjectStore::Group
  bool in_group = false;
  Stmt upsert_object, upsert_details;
  Stmt delete_votes, insert_vote;
  Stmt delete_features, insert_feature;
  Stmt delete_relations, insert_relation;
  Stmt repoint_frames, delete_object_frames, delete_object;
  Stmt insert_frame, insert_object_frame;
  Stmt insert_observation, repoint_observations, delete_object_observations;
  Stmt insert_applied, set_meta;
  Stmt insert_refused, trim_refused;
  Stmt insert_history;
  Stmt insert_keyframe;
  Stmt insert_action;
  std::uint64_t keyframe_budget = ObjectStore::kDefaultKeyframeBudget;
  std::uint64_t keyframe_bytes = 0;  // what the keyframes table holds (read at open)

  Statements(sqlite3* d, const std::string& p);

  static constexpr ObjectId kNoId = std::numeric_limits<ObjectId>::min();

  [[noreturn]] void fail(const char* what, ObjectId id, const std::string& msg) const;
  void check_bind(int rc, const char* what, ObjectId id) const;
  void bind(sqlite3_stmt* s, int i, std::int64_t v, const char* what, ObjectId id) const;
  void bind(sqlite3_stmt* s, int i, double v, const char* what, ObjectId id) const;
  // The text must outlive the step (SQLITE_STATIC): every caller steps right after binding.
  void bind(sqlite3_stmt* s, int i, std::string_view v, const char* what, ObjectId id) const;
  void bind_floats(sqlite3_stmt* s, int i, const std::vector<float>& v, const char* what,
                   ObjectId id);
  void run(sqlite3_stmt* s, const char* what, ObjectId id = kNoId) const;

  // Rows of an entry and of a frame record (store_codec.cpp).
  void write_entry(const ObjectEntry& e);
  void write_history(const HistoryEvent& e);
  void write_frame(const FrameRecord& f);
  //! One row of the action buffer; `update_id` is the batch that recorded it.
  void write_action(const ActionRecord& a, const std::string& update_id);

  void remove_object(ObjectId id);
  void repoint(ObjectId removed, ObjectId survivor);
  void write_meta(std::uint64_t version, ObjectId next_id);
  void record_update(const std::string& update_id, std::uint64_t version);
  //! A refused update id and why (an id applied or refused before is left alone); the table
  //! keeps the newest Memory::kMaxRememberedRejections.
  void refuse(const std::string& update_id, const std::string& reason);

  // BEGIN IMMEDIATE ... COMMIT, rolled back when left without commit() (an exception); inside
  // an ObjectStore::Group a savepoint of the group's transaction instead.
  class Transaction {
   public:
    explicit Transaction(Statements& s) : s_(s), nested_(s.in_group) {
      if (nested_) {
        s_.run(s_.savepoint.get(), "SAVEPOINT");
      } else {
        s_.run(s_.begin.get(), "BEGIN IMMEDIATE");
      }
    }
    ~Transaction() {
      if (done_) return;
      // Some errors (SQLITE_FULL, IOERR, ...) already rolled back; ROLLBACK would then fail.
      if (sqlite3_get_autocommit(s_.db)) return;
      if (nested_) {
        s_.step_quietly(s_.rollback_to.get());
        s_.step_quietly(s_.release.get());
      } else {
        s_.step_quietly(s_.rollback.get());
      }
    }
    Transaction(const Transaction&) = delete;
    Transaction& operator=(const Transaction&) = delete;
    void commit() {
      if (nested_) {
        s_.run(s_.release.get(), "RELEASE");
      } else {
        s_.run(s_.commit.get(), "COMMIT");
      }
      done_ = true;
    }

   private:
    Statements& s_;
    const bool nested_;
    bool done_ = false;
  };
  //! Steps a statement whose failure has nowhere to go (rollbacks in destructors).
  void step_quietly(sqlite3_stmt* s) const {
    sqlite3_step(s);
    sqlite3_reset(s);
  }
};

}  // namespace pom
