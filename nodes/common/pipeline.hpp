#pragma once
// Pieces the pipeline nodes share: the engine config named by a node's YAML, a replicated view
// of the memory fed by pom/object, and waiting on acks (reid reads its own writes).

#include <map>
#include <optional>
#include <set>
#include <string>

#include "convert.hpp"
#include "dds.hpp"
#include "node.hpp"
#include "pom/memory/memory.hpp"
#include "pom/memory/memory_updater.hpp"

namespace pom::node {

//! The engine configuration: the file named by the node YAML's `engine:` key (relative to the
//! YAML's folder), else the built-in defaults.
UpdaterConfig engine_config(const NodeArgs& args);

//! A node's view of the owner's memory.
class MemoryView {
 public:
  MemoryView(const Participant& p, const Topic& object_topic);
  //! Applies every pending sample of pom/object. Returns the number taken.
  int poll();
  const Memory& memory() const { return memory_; }
  //! True when every id in `changed` is held at a memory version >= v and every id in
  //! `removed` is gone.
  bool caught_up(std::uint64_t v, const std::vector<ObjectId>& changed,
                 const std::vector<ObjectId>& removed) const;
  dds_entity_t reader() const { return reader_.get(); }

 private:
  Reader<pom_msgs_ObjectEntry> reader_;
  Memory memory_;
  std::map<ObjectId, std::uint64_t> seen_at_;
  //! Objects the view saw disposed (ids are never reused): an id changed at version v and
  //! removed later counts as caught up (otherwise a merge right after a change stalls waiters).
  std::map<ObjectId, std::uint64_t> removed_at_;
};

struct Ack {
  std::string update_id;
  Role role = Role::kReid;
  FrameId frame_id = -1;
  StampNs stamp = 0;
  int status = 0;  //!< 0 applied, 1 duplicate, 2 rejected
  std::string reason;
  std::uint64_t version = 0;
  std::vector<ObjectId> changed, removed;
};
Ack from_msg(const pom_msgs_UpdateAck& m);

}  // namespace pom::node
