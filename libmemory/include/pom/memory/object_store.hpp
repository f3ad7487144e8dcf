#pragma once
// Persistence of the memory in SQLite (WAL). The paper's tables exactly
// (Objects(object_id, category, volume), Objects_Frames(object_id, frame_id)) plus richer
// tables for everything else; a prepared batch is written in one transaction. One writer per
// file: an open store holds the file's StoreLock (store_lock.hpp). What it loads is checked
// (docs/protocol.md, What the store checks on load).

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pom/memory/memory.hpp"

struct sqlite3;

namespace pom {

class StoreLock;

//! One connection, used by one thread (the memory owner's); not thread-safe.
class ObjectStore {
 public:
  //! What the constructor does with a file that already holds a memory.
  enum class OpenMode {
    kOpenOrCreate,  //!< continues it (a missing file is created): the memory owner's way
    kCreateNew,     //!< refuses it with StoreError ("already holds a memory")
    kReplace,       //!< deletes it (with its -wal and -shm), under the lock, and starts empty
  };

  //! Opens (creating if needed) the database at `path`; ":memory:" for a private in-memory one.
  //! First takes the file's StoreLock: a store another ObjectStore has open, in this process or
  //! another, is refused with StoreError "<path> is held by pid N (program)". Throws StoreError
  //! naming the file and SQLite's message if it cannot be opened or its schema is not POM's.
  explicit ObjectStore(const std::string& path, OpenMode mode = OpenMode::kOpenOrCreate);
  ~ObjectStore();
  ObjectStore(const ObjectStore&) = delete;
  ObjectStore& operator=(const ObjectStore&) = delete;

  //! A database file (or the WAL of one) is at `path`.
  static bool exists(const std::string& path);

  //! Makes the commits made while it lives one transaction: on disk they happen all together or
  //! not at all (pom_offline groups the batches of a frame, so that a killed run stops at a
  //! frame boundary). Destroyed without commit() it rolls them all back; the caller's Memory is
  //! then ahead of the file and must be reloaded. load() cannot run inside a group.
  class Group {
   public:
    explicit Group(ObjectStore& store);
    ~Group();
    Group(const Group&) = delete;
    Group& operator=(const Group&) = delete;
    void commit();

   private:
    ObjectStore& store_;
    std::uint64_t keyframe_bytes_;
    bool open_ = true;
  };

  //! Writes one prepared batch atomically (BEGIN IMMEDIATE ... COMMIT); on any failure rolls
  //! back and throws StoreError, leaving the file as it was. Duplicate batches are a no-op.
  void commit(const PreparedUpdate& prepared);
  //! Reads the whole memory back: entries by id (relations sorted), frames by frame_id with
  //! visible_ids sorted and unique (from Objects_Frames, so merges have re-pointed them).
  //! Every row is checked as it is read (types, finite boxes with min <= max, known names, blob
  //! sizes, references, versions); a file that breaks a rule gives nothing but a StoreCorrupt
  //! naming the table, the row and the column.
  MemorySnapshot load() const;
  //! Records that update `update_id` was refused, with why (cut at kMaxRefusalReason bytes),
  //! in table refused_updates, which keeps the newest Memory::kMaxRememberedRejections; load()
  //! gives them back, so that a restarted owner refuses a resend of it the same way. An id
  //! recorded before, or applied, is left as it is. Throws StoreError.
  void refuse(const std::string& update_id, const std::string& reason);
  //! Replaces the whole content by `snapshot` in one transaction.
  void save(const MemorySnapshot& snapshot);

  //! Runs a read-only SQL query (the query_db tool) and returns the rows as text; the first row
  //! holds the column names. Anything but a single read-only statement is refused with
  //! InputError (sqlite3_stmt_readonly), so hostile SQL cannot change the memory.
  //! NULL is "NULL", a BLOB is "<blob of N bytes>". At most kMaxQueryRows rows are returned;
  //! when there were more, one last row holds a note in its first cell.
  std::vector<std::vector<std::string>> query(const std::string& sql) const;

  //! On-disk budget of the keyframe JPEGs (the `keyframes` table). When a commit takes the
  //! total over it, the store thins the oldest keyframes first (every second one from the
  //! oldest, again as needed) down to 90 % of it, in the same transaction. 0 = keep none.
  void set_keyframe_budget_bytes(std::uint64_t bytes);
  std::uint64_t keyframe_bytes() const;  //!< bytes of JPEG the store holds now
  //! Stamp of the newest keyframe the store holds (where a resumed run's cadence goes on).
  std::optional<StampNs> last_keyframe_stamp() const;

  const std::string& path() const { return path_; }
  //! How long a write waits for another connection's lock before failing (default 2000 ms).
  void set_busy_timeout_ms(int ms);

  static constexpr int kSchemaVersion = 3;             //!< meta.schema_version of this code
  static constexpr std::size_t kMaxQueryRows = 10000;  //!< cap of query() (without the header)
  static constexpr double kMaxQuerySeconds = 10.0;     //!< query() is interrupted after this
  static constexpr std::uint64_t kDefaultKeyframeBudget = 256ull << 20;  //!< 256 MiB

 private:
  struct Statements;  // prepared once per store: commit() runs every frame
  void exec(const char* sql) const;
  void open_schema();
  void thin_keyframes();
  std::unique_ptr<StoreLock> lock_;  // released after the connection is closed
  std::string path_;
  sqlite3* db_ = nullptr;
  std::unique_ptr<Statements> stmts_;
};

}  // namespace pom
