#pragma once
// Persistence of the memory in SQLite (WAL). The paper's tables exactly
// (Objects(object_id, category, volume), Objects_Frames(object_id, frame_id)) plus richer
// tables for everything else; a prepared batch is written in one transaction.

#include <memory>
#include <string>
#include <vector>

#include "pom/memory/memory.hpp"

struct sqlite3;

namespace pom {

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
  //! Reads the whole memory back.
  MemorySnapshot load() const;
  //! Replaces the whole content by `snapshot` in one transaction.
  void save(const MemorySnapshot& snapshot);

  //! Runs a read-only SQL query (the query_db tool) and returns the rows as text; the first row
  //! holds the column names. Anything but a single read-only statement is refused with
  //! InputError (sqlite3_stmt_readonly), so hostile SQL cannot change the memory.
  std::vector<std::vector<std::string>> query(const std::string& sql) const;

  const std::string& path() const { return path_; }

 private:
  void exec(const char* sql) const;
  std::string path_;
  sqlite3* db_ = nullptr;
};

}  // namespace pom
