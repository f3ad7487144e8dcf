// pom_reid: Appendix C / Algorithms 2–4 as a node. For each frame (pom/frame for pose, depth and
// colour, pom/observations from lifting) it splits the memory in view into static and dynamic
// objects, re-identifies the observations, creates new objects, removes duplicates and sends
// one MemoryUpdate to the owner. It reads its own writes: before frame t+1 it waits for the ack
// of frame t and for its view (pom/object) to hold that version (and, in lossless mode, for the
// relations update of frame t), otherwise it would duplicate objects.

#include <iostream>
#include <map>
#include <optional>

#include "convert.hpp"
#include "node.hpp"
#include "pipeline.hpp"
#include "pom/memory/errors.hpp"

using namespace pom;
using namespace pom::node;

namespace {

struct Outstanding {
  std::string update_id;
  FrameId frame_id = -1;
  StampNs stamp = 0;
  MemoryUpdate update;  //!< kept to resend: an owner that restarted may never have seen it
  std::chrono::steady_clock::time_point sent;
  std::optional<Ack> ack, relations_ack;
};

}  // namespace

int main(int argc, char** argv) {
  const char* usage =
      "usage: pom_reid [--domain N] [--config FILE] [--mode lossless|realtime]\n"
      "  Re-identification and the memory update of Algorithm 4. YAML keys: engine (the engine\n"
      "  config file), wait_for_relations (default: true in lossless mode).\n";
  NodeArgs args = parse_args(argc, argv, "reid", usage);
  if (!args.rest.empty()) {
    std::cerr << "pom_reid: unknown argument " << args.rest[0] << "\n" << usage;
    return 2;
  }
  const bool realtime = args.mode == "realtime";
  const bool wait_for_relations = args.config["wait_for_relations"]
                                      ? args.config["wait_for_relations"].as<bool>()
                                      : !realtime;
  install_stop_handlers();
  try {
    MemoryUpdater engine(engine_config(args));
    Participant p(args.domain);
    const QosProfile stream = realtime ? QosProfile::kLatest : QosProfile::kStream;
    Topic t_frame(p, &pom_msgs_Frame_desc, topics::kFrame, stream);
    Topic t_obs(p, &pom_msgs_Observations_desc, topics::kObservations, stream);
    Topic t_update(p, &pom_msgs_MemoryUpdate_desc, topics::kMemoryUpdate, QosProfile::kEvents);
    Topic t_ack(p, &pom_msgs_UpdateAck_desc, topics::kUpdateAck, QosProfile::kEvents);
    Topic t_object(p, &pom_msgs_ObjectEntry_desc, topics::kObject, QosProfile::kState);
    Reader<pom_msgs_Frame> frames(p, t_frame);
    Reader<pom_msgs_Observations> observations(p, t_obs);
    Reader<pom_msgs_UpdateAck> acks(p, t_ack);
    Writer<pom_msgs_MemoryUpdate> updates(p, t_update);
    MemoryView view(p, t_object);
    Health health(p, "reid");
    WaitSet ws(p);
    for (dds_entity_t r : {frames.get(), observations.get(), acks.get(), view.reader()}) ws.attach(r);

    struct Pending {
      std::optional<FrameInput> frame;
      std::optional<ObservationSet> obs;
      bool bad = false;
      StampNs stamp = 0;
    };
    std::map<FrameId, Pending> pending;
    std::optional<Outstanding> out;
    // A (re)started reid must not compute an update on a view that does not hold the owner's
    // memory yet (it would create every object again): before the first frame it waits until
    // pom/object is matched and the transient-local history has stopped arriving (kSettle
    // without a sample), at most kSyncLimit (no owner at all: start anyway).
    constexpr auto kSettle = std::chrono::milliseconds(200);
    constexpr auto kSyncLimit = std::chrono::seconds(3);
    const auto started = std::chrono::steady_clock::now();
    std::optional<std::chrono::steady_clock::time_point> matched_at;
    auto last_object_at = started;
    bool view_synced = false;

    const auto resend_after = std::chrono::milliseconds(
        args.config["resend_ms"] ? args.config["resend_ms"].as<int>() : 1500);
    auto write = [&](const MemoryUpdate& u, FrameId frame, StampNs stamp) {
      Msg<pom_msgs_MemoryUpdate> m(&pom_msgs_MemoryUpdate_desc);
      to_msg(u, frame, stamp, *m);
      updates.write(*m);
    };
    auto send = [&](MemoryUpdate u, FrameId frame, StampNs stamp) {
      write(u, frame, stamp);
      out = Outstanding{u.update_id, frame, stamp, std::move(u), std::chrono::steady_clock::now(),
                        std::nullopt, std::nullopt};
    };

    while (!stop_requested()) {
      ws.wait(std::chrono::milliseconds(100));
      health.tick();
      int objects_taken = view.poll();
      acks.take([&](const pom_msgs_UpdateAck& m, const dds_sample_info_t&) {
        if (!out) return;
        Ack a = from_msg(m);
        if (a.update_id == out->update_id) {
          if (a.status == 2) {
            health.rejected(a.reason);
            log("reid", "update " + a.update_id + " rejected: " + a.reason);
          }
          out->ack = std::move(a);
        } else if (a.role == Role::kRelations && a.frame_id == out->frame_id) {
          out->relations_ack = std::move(a);
        }
      });
      frames.take([&](const pom_msgs_Frame& m, const dds_sample_info_t&) {
        Pending& s = pending[m.frame_id];
        s.stamp = m.stamp_ns;
        try {
          s.frame = from_msg(m);
        } catch (const InputError& e) {
          s.bad = true;
          health.rejected(e.what());
          log("reid", e.what());
        }
      }, 8);
      observations.take([&](const pom_msgs_Observations& m, const dds_sample_info_t&) {
        Pending& s = pending[m.frame_id];
        s.stamp = m.stamp_ns;
        try {
          s.obs = from_msg(m);
          for (const std::string& r : s.obs->rejected) {
            if (r.rfind("frame rejected", 0) == 0) s.bad = true;
          }
        } catch (const InputError& e) {
          s.bad = true;
          health.rejected(e.what());
        }
      });
      objects_taken += view.poll();
      health.set_memory_version(view.memory().version());
      if (!view_synced) {
        const auto now = std::chrono::steady_clock::now();
        if (objects_taken > 0) last_object_at = now;
        dds_subscription_matched_status_t st{};
        dds_get_subscription_matched_status(view.reader(), &st);
        if (st.current_count > 0 && !matched_at) matched_at = now;
        view_synced = (matched_at && now - *matched_at >= kSettle && now - last_object_at >= kSettle) ||
                      now - started >= kSyncLimit;
        if (!view_synced) continue;
        log("reid", "view holds " + std::to_string(view.memory().size()) + " objects at version " +
                        std::to_string(view.memory().version()) + (matched_at ? "" : " (no memory owner seen)"));
      }

      if (out && !out->ack && std::chrono::steady_clock::now() - out->sent > resend_after) {
        // No ack: the owner may have restarted. Updates are idempotent by id, so resend.
        log("reid", "no ack for " + out->update_id + ", sending it again");
        write(out->update, out->frame_id, out->stamp);
        out->sent = std::chrono::steady_clock::now();
      }
      if (out) {
        const bool own = out->ack && view.caught_up(out->ack->version, out->ack->changed, out->ack->removed);
        const bool rel = !wait_for_relations || (out->ack && out->ack->status == 2) ||
                         (out->relations_ack &&
                          view.caught_up(out->relations_ack->version, out->relations_ack->changed,
                                         out->relations_ack->removed));
        if (!(own && rel)) continue;
        out.reset();
      }
      // The next frame: the oldest complete one (lossless) or the newest (realtime).
      std::vector<FrameId> ready;
      for (const auto& [id, s] : pending) {
        if (s.bad || (s.frame && s.obs)) ready.push_back(id);
      }
      if (ready.empty()) continue;
      FrameId id = ready.front();
      if (realtime && ready.size() > 1) {
        id = ready.back();
        health.dropped(ready.size() - 1);
      }
      Pending s = std::move(pending[id]);
      for (auto it = pending.begin(); it != pending.end() && it->first <= id;) it = pending.erase(it);
      const auto t0 = std::chrono::steady_clock::now();
      MemoryUpdate u;
      if (s.bad) {
        // Nothing to apply, but the owner's ack lets the chain (relations, replay) move on.
        u.update_id = "reid/" + std::to_string(id) + "/" + std::to_string(s.stamp) + "/rejected";
        u.role = Role::kReid;
        u.base_version = view.memory().version();
      } else {
        try {
          FrameReport report;
          u = engine.compute_reid_update(*s.frame, std::move(s.obs->items), view.memory(), &report);
        } catch (const InputError& e) {
          health.rejected(e.what());
          u = MemoryUpdate{};
          u.update_id = "reid/" + std::to_string(id) + "/" + std::to_string(s.stamp) + "/rejected";
          u.base_version = view.memory().version();
        }
      }
      send(std::move(u), id, s.stamp);
      health.processed(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
  } catch (const std::exception& e) {
    log("reid", std::string("fatal: ") + e.what());
    return 1;
  }
  return 0;
}
