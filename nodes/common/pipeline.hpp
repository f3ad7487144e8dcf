#pragma once
// Pieces the pipeline nodes share: the engine config named by a node's YAML and a replicated
// view of the memory fed by pom/object from the owner the node follows (reid and relations
// read their own writes through it).

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "convert.hpp"
#include "dds.hpp"
#include "node.hpp"
#include "pom/memory/memory.hpp"
#include "pom/memory/memory_updater.hpp"
#include "runner.hpp"

namespace pom::node {

//! The engine configuration in file `engine` (relative to the node's YAML folder; "" = the
//! built-in defaults).
UpdaterConfig engine_config(const NodeOptions& node, const std::string& engine);

//! pom/object as the owner the node follows publishes it: samples of another owner are held
//! until the roster of pom/owner places it, or dropped (claim.hpp).
class OwnerObjects {
 public:
  //! Reads pom/object through `ctx` (its data wakes the node's loop).
  explicit OwnerObjects(NodeContext& ctx);
  //! Calls on_entry(entry, version) for every entry and on_removal(id, version) for every
  //! disposal of the followed owner, in arrival order, until nothing is pending. Returns how
  //! many were passed on.
  int take(const std::function<void(const ObjectEntry&, std::uint64_t)>& on_entry,
           const std::function<void(ObjectId, std::uint64_t)>& on_removal);
  //! As take(), with the time the owner wrote each sample (its DDS source timestamp, ns since
  //! the epoch): what a viewer measures its delay from.
  int take_stamped(
      const std::function<void(const ObjectEntry&, std::uint64_t, std::int64_t)>& on_entry,
      const std::function<void(ObjectId, std::uint64_t, std::int64_t)>& on_removal);
  dds_entity_t reader() const { return reader_.get(); }

 private:
  struct Sample {
    bool removal = false;
    ObjectEntry entry;  //!< the id only, for a removal
    std::uint64_t version = 0;
    std::int64_t published_ns = 0;
  };
  Reader<pom_msgs_ObjectEntry> reader_;
  ClaimWatcher& owners_;
  HeldSamples<Sample> held_;
};

//! A node's view of the owner's memory.
class MemoryView {
 public:
  //! Reads pom/object through `ctx` (its data wakes the node's loop).
  explicit MemoryView(NodeContext& ctx);
  //! Applies every pending sample of pom/object. Returns the number taken; the ids of the
  //! entries that arrived (set, not removed) are added to `changed` when given.
  int poll(std::vector<ObjectId>* changed = nullptr);
  const Memory& memory() const { return memory_; }
  //! True when every id in `changed` is held at a memory version >= v and every id in
  //! `removed` is gone.
  bool caught_up(std::uint64_t v, const std::vector<ObjectId>& changed,
                 const std::vector<ObjectId>& removed) const;
  dds_entity_t reader() const { return objects_.reader(); }

 private:
  OwnerObjects objects_;
  Memory memory_;
  std::map<ObjectId, std::uint64_t> seen_at_;
  //! Objects the view saw disposed (ids are never reused): an id changed at version v and
  //! removed later counts as caught up (otherwise a merge right after a change stalls waiters).
  std::map<ObjectId, std::uint64_t> removed_at_;
};

}  // namespace pom::node
