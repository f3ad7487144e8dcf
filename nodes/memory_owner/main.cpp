// pom_memory_owner: the single writer of the memory (DESIGN.md, "Consistency"). Applies
// MemoryUpdates in one total order, all or nothing, in one SQLite transaction each; publishes the
// changed entries on the keyed transient-local pom/object topic (dispose on removal), the frame
// records, and an UpdateAck for every update. On start it reloads the database and republishes.

#include <chrono>
#include <iostream>
#include <string>

#include "convert.hpp"
#include "node.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/memory.hpp"
#include "pom/memory/object_store.hpp"

using namespace pom;
using namespace pom::node;

namespace {

constexpr const char* kUsage =
    "usage: pom_memory_owner --db FILE [--domain N] [--dds-config FILE] [--config FILE]\n"
    "  The memory owner: applies memory updates from reid, relations and vlm_state, persists\n"
    "  them in FILE (SQLite) and publishes the memory on pom/object.\n";

void publish_entry(const Writer<pom_msgs_ObjectEntry>& w, const ObjectEntry& e, std::uint64_t v) {
  Msg<pom_msgs_ObjectEntry> m(&pom_msgs_ObjectEntry_desc);
  to_msg(e, v, *m);
  w.write(*m);
}

}  // namespace

int main(int argc, char** argv) {
  NodeArgs args = parse_args(argc, argv, "memory_owner", kUsage);
  std::string db;
  for (std::size_t i = 0; i < args.rest.size(); ++i) {
    if (args.rest[i] == "--db" && i + 1 < args.rest.size()) {
      db = args.rest[++i];
    } else {
      std::cerr << "pom_memory_owner: unknown argument " << args.rest[i] << "\n" << kUsage;
      return 2;
    }
  }
  if (db.empty() && args.config["db"]) db = args.config["db"].as<std::string>();
  if (db.empty()) {
    std::cerr << "pom_memory_owner: --db is required\n" << kUsage;
    return 2;
  }
  install_stop_handlers();
  try {
    ObjectStore store(db);
    Memory memory;
    memory.load(store.load());
    Participant p(args.domain);
    Topic t_update(p, &pom_msgs_MemoryUpdate_desc, topics::kMemoryUpdate, QosProfile::kEvents);
    Topic t_ack(p, &pom_msgs_UpdateAck_desc, topics::kUpdateAck, QosProfile::kEvents);
    Topic t_object(p, &pom_msgs_ObjectEntry_desc, topics::kObject, QosProfile::kState);
    Topic t_record(p, &pom_msgs_FrameRecord_desc, topics::kFrameRecord, QosProfile::kEvents);
    Reader<pom_msgs_MemoryUpdate> updates(p, t_update);
    Writer<pom_msgs_UpdateAck> acks(p, t_ack);
    Writer<pom_msgs_ObjectEntry> objects(p, t_object);
    Writer<pom_msgs_FrameRecord> records(p, t_record);
    Health health(p, "memory_owner");
    WaitSet ws(p);
    ws.attach(updates.get());
    for (const auto& [id, e] : memory.entries()) publish_entry(objects, e, memory.version());
    health.set_memory_version(memory.version());
    log("memory_owner", "serving " + std::to_string(memory.size()) + " objects at version " +
                            std::to_string(memory.version()) + " from " + db + " on domain " +
                            std::to_string(args.domain));

    while (!stop_requested()) {
      ws.wait(std::chrono::milliseconds(200));
      health.tick();
      updates.take([&](const pom_msgs_MemoryUpdate& m, const dds_sample_info_t&) {
        const auto t0 = std::chrono::steady_clock::now();
        Msg<pom_msgs_UpdateAck> ack(&pom_msgs_UpdateAck_desc);
        ack->update_id = dup(str(m.update_id));
        ack->role = m.role;
        ack->frame_id = m.frame_id;
        ack->stamp_ns = m.stamp_ns;
        ack->reason = dup("");
        try {
          const MemoryUpdate u = from_msg(m);
          if (u.ops.empty() && !u.frame) {  // nothing to apply (e.g. relations found no change)
            ack->status = 0;
          } else {
            const PreparedUpdate prepared = memory.prepare(u);
            if (prepared.duplicate) {
              ack->status = 1;
            } else {
              store.commit(prepared);  // throws before the memory changes
              const ApplyResult r = memory.commit(prepared);
              for (ObjectId id : r.changed) publish_entry(objects, *memory.find(id), r.version);
              for (ObjectId id : r.removed) {
                Msg<pom_msgs_ObjectEntry> key(&pom_msgs_ObjectEntry_desc);
                to_msg(ObjectEntry{}, r.version, *key);
                key->id = id;
                objects.dispose(*key);
              }
              if (prepared.frame) {
                Msg<pom_msgs_FrameRecord> rec(&pom_msgs_FrameRecord_desc);
                to_msg(*prepared.frame, *rec);
                records.write(*rec);
              }
              to_msg(r, *ack);  // assigned, changed and removed ids
              ack->status = 0;
            }
          }
        } catch (const std::exception& e) {  // InputError, UpdateRejected, StoreError
          ack->status = 2;
          dds_free(ack->reason);
          ack->reason = dup(e.what());
          health.rejected(e.what());
          log("memory_owner", std::string("rejected update '") + str(m.update_id) + "': " + e.what());
        }
        ack->memory_version = memory.version();
        acks.write(*ack);
        health.set_memory_version(memory.version());
        health.processed(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      });
    }
    log("memory_owner", "stopping at version " + std::to_string(memory.version()));
  } catch (const std::exception& e) {
    log("memory_owner", std::string("fatal: ") + e.what());
    return 1;
  }
  return 0;
}
