// pom_relations: Related_Object_Update as a node. After every applied reid update it recomputes
// on / uphold / in / contain for the objects whose boxes changed and their old and new partners,
// and sends the relations batch (empty when nothing changed, so that a lossless pipeline can
// wait for it).

#include <deque>
#include <optional>
#include <iostream>

#include "convert.hpp"
#include "node.hpp"
#include "pipeline.hpp"

using namespace pom;
using namespace pom::node;

int main(int argc, char** argv) {
  const char* usage =
      "usage: pom_relations [--domain N] [--config FILE]\n"
      "  Relation update (on, uphold, in, contain) after each reid update. YAML: engine.\n";
  NodeArgs args = parse_args(argc, argv, "relations", usage);
  if (!args.rest.empty()) {
    std::cerr << "pom_relations: unknown argument " << args.rest[0] << "\n" << usage;
    return 2;
  }
  install_stop_handlers();
  try {
    UpdaterConfig config = engine_config(args);
    config.compute_features = false;  // only the relation rules are used here
    const MemoryUpdater engine(config);
    Participant p(args.domain);
    Topic t_update(p, &pom_msgs_MemoryUpdate_desc, topics::kMemoryUpdate, QosProfile::kEvents);
    Topic t_ack(p, &pom_msgs_UpdateAck_desc, topics::kUpdateAck, QosProfile::kEvents);
    Topic t_object(p, &pom_msgs_ObjectEntry_desc, topics::kObject, QosProfile::kState);
    Reader<pom_msgs_UpdateAck> acks(p, t_ack);
    Writer<pom_msgs_MemoryUpdate> updates(p, t_update);
    MemoryView view(p, t_object);
    Health health(p, "relations");
    WaitSet ws(p);
    ws.attach(acks.get());
    ws.attach(view.reader());
    std::deque<Ack> todo;  // applied reid updates, in order
    // It reads its own writes too: the next batch is computed on a view holding the last one.
    std::string outstanding;
    std::optional<Ack> own;
    MemoryUpdate last;  // resent when the owner does not answer (it may have restarted)
    FrameId last_frame = -1;
    StampNs last_stamp = 0;
    auto sent_at = std::chrono::steady_clock::now();
    auto write = [&](const MemoryUpdate& u, FrameId f, StampNs s) {
      Msg<pom_msgs_MemoryUpdate> m(&pom_msgs_MemoryUpdate_desc);
      to_msg(u, f, s, *m);
      updates.write(*m);
      sent_at = std::chrono::steady_clock::now();
    };
    while (!stop_requested()) {
      ws.wait(std::chrono::milliseconds(100));
      health.tick();
      view.poll();
      acks.take([&](const pom_msgs_UpdateAck& m, const dds_sample_info_t&) {
        Ack a = from_msg(m);
        if (a.role == Role::kReid && a.status != 2) {
          todo.push_back(std::move(a));
        } else if (a.role == Role::kRelations && a.update_id == outstanding) {
          if (a.status == 2) health.rejected(a.reason);
          own = std::move(a);
        }
      });
      view.poll();
      if (!outstanding.empty() && !own &&
          std::chrono::steady_clock::now() - sent_at > std::chrono::milliseconds(1500)) {
        log("relations", "no ack for " + outstanding + ", sending it again");
        write(last, last_frame, last_stamp);
      }
      while (!todo.empty() && view.caught_up(todo.front().version, todo.front().changed, todo.front().removed)) {
        if (!outstanding.empty()) {
          if (!own || !view.caught_up(own->version, own->changed, own->removed)) break;
          outstanding.clear();
          own.reset();
        }
        const auto t0 = std::chrono::steady_clock::now();
        const Ack a = std::move(todo.front());
        todo.pop_front();
        const MemoryUpdate u = engine.compute_relation_update(
            view.memory(), a.changed,
            "relations/" + std::to_string(a.frame_id) + "/" + std::to_string(a.stamp));
        write(u, a.frame_id, a.stamp);
        outstanding = u.update_id;
        last = u;
        last_frame = a.frame_id;
        last_stamp = a.stamp;
        health.processed(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      }
      health.set_memory_version(view.memory().version());
    }
  } catch (const std::exception& e) {
    log("relations", std::string("fatal: ") + e.what());
    return 1;
  }
  return 0;
}
