#include "pipeline.hpp"

#include "pom/memory/config.hpp"

namespace pom::node {

UpdaterConfig engine_config(const NodeOptions& node, const std::string& engine) {
  if (engine.empty()) return UpdaterConfig{};
  return load_updater_config(node.resolve(engine));
}

OwnerObjects::OwnerObjects(NodeContext& ctx)
    : reader_(ctx.reader<pom_msgs_ObjectEntry>(topics::kObject)), owners_(ctx.owners()) {}

int OwnerObjects::take(const std::function<void(const ObjectEntry&, std::uint64_t)>& on_entry,
                       const std::function<void(ObjectId, std::uint64_t)>& on_removal) {
  return take_stamped(
      [&](const ObjectEntry& e, std::uint64_t version, std::int64_t) { on_entry(e, version); },
      [&](ObjectId id, std::uint64_t version, std::int64_t) { on_removal(id, version); });
}

int OwnerObjects::take_stamped(
    const std::function<void(const ObjectEntry&, std::uint64_t, std::int64_t)>& on_entry,
    const std::function<void(ObjectId, std::uint64_t, std::int64_t)>& on_removal) {
  int n = 0;
  const auto deliver = [&](const Sample& s) {
    if (s.removal) {
      on_removal(s.entry.id, s.version, s.published_ns);
    } else {
      on_entry(s.entry, s.version, s.published_ns);
    }
    ++n;
  };
  const auto now = std::chrono::steady_clock::now();
  owners_.poll();
  held_.release(owners_.roster(), now, deliver);
  int got;
  do {
    got = reader_.take(
        [&](const pom_msgs_ObjectEntry& m, const dds_sample_info_t& info) {
          held_.offer(owners_.roster(), m.owner,
                      Sample{false, from_msg(m), m.memory_version, info.source_timestamp}, now,
                      deliver);
        },
        [&](const pom_msgs_ObjectEntry& m, const dds_sample_info_t& info) {
          Sample s{true, ObjectEntry{}, m.memory_version, info.source_timestamp};
          s.entry.id = m.id;
          held_.offer(owners_.roster(), m.owner, std::move(s), now, deliver);
        },
        256);
  } while (got > 0);
  return n;
}

MemoryView::MemoryView(NodeContext& ctx) : objects_(ctx) {}

int MemoryView::poll(std::vector<ObjectId>* changed) {
  return objects_.take(
      [&](const ObjectEntry& e, std::uint64_t version) {
        if (changed) changed->push_back(e.id);
        memory_.replicate(e, version);
        seen_at_[e.id] = version;
        removed_at_.erase(e.id);
      },
      [&](ObjectId id, std::uint64_t version) {
        memory_.replicate_removal(id, version);
        seen_at_.erase(id);
        removed_at_[id] = version;
      });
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
