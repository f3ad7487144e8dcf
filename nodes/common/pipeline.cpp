#include "pipeline.hpp"

#include "pom/memory/config.hpp"

namespace pom::node {

UpdaterConfig engine_config(const NodeOptions& node, const std::string& engine) {
  if (engine.empty()) return UpdaterConfig{};
  return load_updater_config(node.resolve(engine));
}

MemoryView::MemoryView(NodeContext& ctx)
    : reader_(ctx.reader<pom_msgs_ObjectEntry>(topics::kObject)) {}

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

}  // namespace pom::node
