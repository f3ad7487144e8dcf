#pragma once
// One writer per database (docs/protocol.md, One owner per database): the process that opens a
// store for writing holds an exclusive advisory lock on the sidecar file `<db>.lock` for as long
// as it has the store open. The lock is flock(2), so it belongs to one open file description:
// a second ObjectStore on the same file is refused in the same process as in another one (a
// POSIX fcntl lock would let the same process in twice). The kernel drops it when the holder
// dies, even by SIGKILL: a lock file left behind by a killed process never blocks a restart.
// Readers (StoreReader, WAL) take no lock and read beside the writer.

#include <string>

namespace pom {

class StoreLock {
 public:
  //! Takes the lock of the database at `db_path` (the file `<db_path>.lock`, next to the
  //! database after symbolic links are resolved) and writes this process's pid and program name
  //! into it. Throws StoreError "<db_path> is held by pid N (program)" when another open store
  //! holds it, or naming the lock file when it cannot be created.
  explicit StoreLock(const std::string& db_path);
  //! Removes the lock file and releases the lock.
  ~StoreLock();
  StoreLock(const StoreLock&) = delete;
  StoreLock& operator=(const StoreLock&) = delete;

  //! The lock file.
  const std::string& path() const { return path_; }

  //! The lock file of the database at `db_path`.
  static std::string lock_path(const std::string& db_path);

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace pom
