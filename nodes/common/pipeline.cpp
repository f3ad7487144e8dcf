#include "pipeline.hpp"

#include <filesystem>

#include "pom/memory/config.hpp"

namespace pom::node {

UpdaterConfig engine_config(const NodeArgs& args) {
  if (!args.config || !args.config["engine"]) return UpdaterConfig{};
  std::filesystem::path p = args.config["engine"].as<std::string>();
  if (p.is_relative() && !args.config_path.empty()) {
    p = std::filesystem::path(args.config_path).parent_path() / p;
  }
  return load_updater_config(p.string());
}

MemoryView::MemoryView(const Participant& p, const Topic& object_topic) : reader_(p, object_topic) {}

int MemoryView::poll() {
  int n = 0;
  int got;
  do {
    got = reader_.take(
        [&](const pom_msgs_ObjectEntry& m, const dds_sample_info_t&) {
          memory_.replicate(from_msg(m), m.memory_version);
          seen_at_[m.id] = m.memory_version;
          removed_at_.erase(m.id);
        },
        [&](const pom_msgs_ObjectEntry& m, const dds_sample_info_t&) {
          memory_.replicate_removal(m.id, m.memory_version);
          seen_at_.erase(m.id);
          removed_at_[m.id] = m.memory_version;
        },
        256);
    n += got;
  } while (got > 0);
  return n;
}

bool MemoryView::caught_up(std::uint64_t v, const std::vector<ObjectId>& changed,
                           const std::vector<ObjectId>& removed) const {
  for (ObjectId id : changed) {
    const auto it = seen_at_.find(id);
    if (it != seen_at_.end() && it->second >= v) continue;
    // Ids are never reused: a removed object will not come back, a wait for it is over.
    if (removed_at_.count(id)) continue;
    return false;
  }
  for (ObjectId id : removed) {
    if (memory_.find(id)) return false;
  }
  return true;
}

Ack from_msg(const pom_msgs_UpdateAck& m) {
  Ack a;
  a.update_id = str(m.update_id);
  a.role = Role(m.role <= 2 ? m.role : 0);
  a.frame_id = m.frame_id;
  a.stamp = m.stamp_ns;
  a.status = m.status;
  a.reason = str(m.reason);
  a.version = m.memory_version;
  a.changed.assign(m.changed._buffer, m.changed._buffer + m.changed._length);
  a.removed.assign(m.removed._buffer, m.removed._buffer + m.removed._length);
  return a;
}

}  // namespace pom::node
