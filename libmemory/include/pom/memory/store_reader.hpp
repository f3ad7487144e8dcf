#pragma once
// A read-only connection to a memory owner's SQLite store, for readers beside the owner (the
// tool server): the query_db sandbox, keyframes, the frames an object was seen in, its history.
// It never writes: the file is opened SQLITE_OPEN_READONLY, with PRAGMA query_only on top.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "pom/memory/history.hpp"
#include "pom/memory/memory.hpp"
#include "pom/memory/memory_update.hpp"

struct sqlite3;

namespace pom {

//! One connection, used by one thread at a time (a caller with threads keeps one per thread).
class StoreReader {
 public:
  //! Opens the store at `path` read-only. Throws StoreError naming the file when it cannot be
  //! opened or is not a POM store (a store of the previous schema is read as far as it goes:
  //! it has no keyframes).
  explicit StoreReader(const std::string& path);
  ~StoreReader();
  StoreReader(const StoreReader&) = delete;
  StoreReader& operator=(const StoreReader&) = delete;

  //! One read-only statement (the query_db tool): rows as text, the first row the column names;
  //! at most `max_rows` rows (a last row then notes the cut), stopped with InputError after
  //! `max_seconds`. Anything but a single read-only statement is refused with InputError.
  std::vector<std::vector<std::string>> query(const std::string& sql, std::size_t max_rows,
                                              double max_seconds) const;

  std::uint64_t memory_version() const;
  //! The whole memory (as ObjectStore::load), in one read transaction.
  MemorySnapshot load() const;
  //! Frame records with frame_id > `after`, in frame order, with visible ids (no observations,
  //! no keyframes): how a late reader catches up with the temporal memory.
  std::vector<FrameRecord> frames_after(FrameId after) const;
  //! The keyframe of `frame`, if the store (still) holds one.
  std::optional<Keyframe> keyframe(FrameId frame) const;
  //! Frame ids of the kept keyframes, ascending.
  std::vector<FrameId> keyframe_ids() const;
  //! Frames `object` was seen in (Objects_Frames), ascending.
  std::vector<FrameId> frames_of(ObjectId object) const;
  //! The history rows of `object`, oldest first.
  std::vector<HistoryEvent> history_of(ObjectId object) const;

  const std::string& path() const { return path_; }

 private:
  std::string path_;
  sqlite3* db_ = nullptr;
  bool has_keyframes_ = false;
};

}  // namespace pom
