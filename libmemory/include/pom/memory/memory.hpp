#pragma once
// The authoritative in-process memory: the object map, the version counter, the temporal memory
// and a spatial index. Updates are validated as a whole (prepare) and then applied without
// failure (commit), so a persistent store can write the prepared batch in between and the two
// never disagree.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "pom/memory/bounded_map.hpp"
#include "pom/memory/history.hpp"
#include "pom/memory/memory_update.hpp"
#include "pom/memory/spatial_index.hpp"

namespace pom {

//! A validated batch with every resulting value computed; what a store persists.
struct PreparedUpdate {
  std::string update_id;
  Role role = Role::kReid;
  bool duplicate = false;  //!< update_id was applied before: nothing to do
  std::uint64_t new_version = 0;
  std::vector<ObjectEntry> upserts;  //!< final entries (revision already bumped), by id
  std::vector<ObjectId> removals;
  std::vector<std::pair<ObjectId, ObjectId>> merged_into;  //!< (removed, survivor)
  std::vector<std::pair<ObjectId, ObjectId>> assigned;     //!< (placeholder, new id)
  std::optional<FrameRecord> frame;  //!< with placeholders resolved, removed ids re-pointed
  ObjectId next_id = 0;              //!< id counter after the batch
  //! Change points of the batch, at its frame (a reid batch) or the memory's latest frame.
  std::vector<HistoryEvent> history;
  std::vector<ActionRecord> actions;  //!< new entries of the action buffer, in op order
};

struct ApplyResult {
  bool duplicate = false;
  std::uint64_t version = 0;
  std::vector<std::pair<ObjectId, ObjectId>> assigned;
  std::vector<ObjectId> changed;  //!< created or modified
  std::vector<ObjectId> removed;
};

//! What a store loads back.
struct MemorySnapshot {
  std::vector<ObjectEntry> entries;
  std::vector<FrameRecord> frames;
  std::uint64_t version = 0;
  ObjectId next_id = 0;
  std::vector<std::string> applied_update_ids;
  std::vector<HistoryEvent> history;  //!< in the order they were made
  std::vector<ActionRecord> actions;  //!< the action buffer, in the order recorded
  //! Update ids the owner refused, with why, oldest first (Memory::remember_rejection).
  std::vector<std::pair<std::string, std::string>> refused_updates;
};

class Memory {
 public:
  explicit Memory(SpatialIndexConfig index_config = {});

  const ObjectEntry* find(ObjectId id) const;
  std::size_t size() const { return entries_.size(); }
  std::uint64_t version() const { return version_; }
  ObjectId next_id() const { return next_id_; }
  //! Entries in id order.
  const std::map<ObjectId, ObjectEntry>& entries() const { return entries_; }
  const std::vector<FrameRecord>& frames() const { return frames_; }
  //! The dynamic list D, in id order.
  const std::set<ObjectId>& dynamic_ids() const { return dynamic_; }
  //! Entries not confirmed yet (TrackStatus::kTentative), in id order.
  const std::set<ObjectId>& tentative_ids() const { return tentative_; }
  //! Entries in hand (STATE) or seen moving with the camera (carried), in id order: wherever
  //! the memory's box says, they are not at rest there.
  const std::set<ObjectId>& held_ids() const { return held_; }
  const SpatialIndex& index() const { return index_; }
  //! Per-object change points of box, STATE, relations, presence and the dynamic flag (the
  //! owner's memory; a replica fed by replicate() keeps none).
  const History& history() const { return history_; }
  bool was_applied(const std::string& update_id) const;
  //! The action buffer of Appendix D (kRecordAction ops), in the order recorded (the owner's
  //! memory and a loaded one; a replica fed by replicate() keeps none).
  const std::vector<ActionRecord>& actions() const { return actions_; }

  //! Validates `update` against the current memory and computes its result. Throws
  //! UpdateRejected (naming the op and the rule: unknown object, stale revision, role does not
  //! own the op, placeholder reused, an id refused before, ...) or InputError (non-finite box
  //! or feature, unknown feature model for a slot). Never changes the memory. An update with
  //! no ops and no frame (a writer found nothing to change) is prepared as a batch that only
  //! records its id: committed, it keeps the memory version, and a resend is a duplicate.
  PreparedUpdate prepare(const MemoryUpdate& update) const;
  //! Remembers that `update_id` was refused with `reason`: prepare() refuses the same id again
  //! with that reason, whatever its ops now say (a resent or recomputed update of an input the
  //! owner already answered changes nothing). The last kMaxRememberedRejections ids are kept,
  //! and are in snapshot() (the owner also records them in its store: ObjectStore::refuse).
  void remember_rejection(const std::string& update_id, const std::string& reason);
  static constexpr std::size_t kMaxRememberedRejections = 100000;
  //! Applies a batch returned by prepare() on this memory, unchanged since. Does not throw.
  //! Earlier frame records follow merges (a merged id becomes its survivor) and removals, as
  //! the store's Objects_Frames rows do.
  ApplyResult commit(const PreparedUpdate& prepared);
  //! prepare + commit.
  ApplyResult apply(const MemoryUpdate& update) { return commit(prepare(update)); }

  //! Replica side (a node's view of the owner's memory, fed by the ObjectEntry topic): sets or
  //! removes one entry as the owner published it at memory version `version`.
  void replicate(const ObjectEntry& entry, std::uint64_t version);
  void replicate_removal(ObjectId id, std::uint64_t version);

  //! Replaces the whole content (e.g. from a store on start).
  void load(MemorySnapshot snapshot);
  MemorySnapshot snapshot() const;

 private:
  std::map<ObjectId, ObjectEntry> entries_;
  std::set<ObjectId> dynamic_;
  std::set<ObjectId> tentative_;
  std::set<ObjectId> held_;
  std::vector<FrameRecord> frames_;
  std::set<FrameId> frame_ids_;
  std::set<std::string> applied_;
  //! update id -> reason, the newest kMaxRememberedRejections
  BoundedMap<std::string, std::string> rejected_{kMaxRememberedRejections};
  //! other id -> objects whose related list names it (to drop references on removal)
  std::map<ObjectId, std::set<ObjectId>> referenced_by_;
  void set_entry(ObjectEntry e);
  void erase_entry(ObjectId id);
  SpatialIndex index_;
  History history_;
  std::vector<ActionRecord> actions_;
  FrameId clock_frame_ = -1;  //!< the latest frame applied: when a non-reid batch happens
  StampNs clock_stamp_ = 0;
  std::uint64_t version_ = 0;
  ObjectId next_id_ = 0;
};

}  // namespace pom
