#pragma once
// Persistence of the memory in SQLite (WAL). The paper's tables exactly
// (Objects(object_id, category, volume), Objects_Frames(object_id, frame_id)) plus richer
// tables for everything else; a prepared batch is written in one transaction.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pom/memory/memory.hpp"

struct sqlite3;

namespace pom {

//! One connection, used by one thread (the memory owner's); not thread-safe.
class ObjectStore {
 public:
  //! Opens (creating if needed) the database at `path`; ":memory:" for a private in-memory one.
  //! Throws StoreError naming the file and SQLite's message if it cannot be opened or its schema
  //! is not POM's.
  explicit ObjectStore(const std::string& path);
  ~ObjectStore();
  ObjectStore(const ObjectStore&) = delete;
  ObjectStore& operator=(const ObjectStore&) = delete;

  //! Writes one prepared batch atomically (BEGIN IMMEDIATE ... COMMIT); on any failure rolls
  //! back and throws StoreError, leaving the file as it was. Duplicate batches are a no-op.
  void commit(const PreparedUpdate& prepared);
  //! Reads the whole memory back: entries by id (relations sorted), frames by frame_id with
  //! visible_ids sorted and unique (from Objects_Frames, so merges have re-pointed them).
  MemorySnapshot load() const;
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
  std::string path_;
  sqlite3* db_ = nullptr;
  std::unique_ptr<Statements> stmts_;
};

}  // namespace pom
