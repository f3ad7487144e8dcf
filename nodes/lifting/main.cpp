// pom_lifting: Appendix B as a node. Joins each frame with its detections, lifts every
// detection to a world box (mask ∩ depth, ray trim, AABB; box-only detections are segmented
// from depth) and takes the crop and frame features; publishes pom/observations.

#include <iostream>
#include <map>
#include <optional>

#include "convert.hpp"
#include "node.hpp"
#include "pipeline.hpp"
#include "pom/memory/errors.hpp"

using namespace pom;
using namespace pom::node;

int main(int argc, char** argv) {
  const char* usage =
      "usage: pom_lifting [--domain N] [--config FILE] [--mode lossless|realtime] [--detections topic|frame]\n"
      "  Lifts detections to world boxes and features (Appendix B). The YAML may name the engine\n"
      "  config (engine: memory.yaml) and where detections come from (detections: topic|frame).\n";
  NodeArgs args = parse_args(argc, argv, "lifting", usage);
  std::string source = args.config["detections"] ? args.config["detections"].as<std::string>() : "topic";
  for (std::size_t i = 0; i < args.rest.size(); ++i) {
    if (args.rest[i] == "--detections" && i + 1 < args.rest.size()) {
      source = args.rest[++i];
    } else {
      std::cerr << "pom_lifting: unknown argument " << args.rest[i] << "\n" << usage;
      return 2;
    }
  }
  if (source != "topic" && source != "frame") {
    std::cerr << "pom_lifting: --detections must be topic or frame\n";
    return 2;
  }
  install_stop_handlers();
  try {
    MemoryUpdater engine(engine_config(args));
    Participant p(args.domain);
    const bool realtime = args.mode == "realtime";
    const QosProfile stream = realtime ? QosProfile::kLatest : QosProfile::kStream;
    Topic t_frame(p, &pom_msgs_Frame_desc, topics::kFrame, stream);
    Topic t_det(p, &pom_msgs_Detections_desc, topics::kDetections, stream);
    Topic t_obs(p, &pom_msgs_Observations_desc, topics::kObservations, stream);
    Reader<pom_msgs_Frame> frames(p, t_frame);
    std::optional<Reader<pom_msgs_Detections>> detections;
    if (source == "topic") detections.emplace(p, t_det);
    Writer<pom_msgs_Observations> out(p, t_obs);
    Health health(p, "lifting");
    WaitSet ws(p);
    ws.attach(frames.get());
    if (detections) ws.attach(detections->get());

    struct Pending {
      std::optional<FrameInput> frame;
      std::optional<std::vector<Detection>> detections;
      std::string error;
    };
    std::map<FrameId, Pending> pending;
    auto publish_rejected = [&](FrameId id, StampNs stamp, const std::string& why) {
      ObservationSet o;
      o.frame_id = id;
      o.stamp = stamp;
      o.rejected.push_back("frame rejected: " + why);
      Msg<pom_msgs_Observations> m(&pom_msgs_Observations_desc);
      to_msg(o, *m);
      out.write(*m);
    };
    while (!stop_requested()) {
      ws.wait(std::chrono::milliseconds(200));
      health.tick();
      frames.take([&](const pom_msgs_Frame& m, const dds_sample_info_t&) {
        try {
          FrameInput f = from_msg(m);
          Pending& slot = pending[f.frame_id];
          if (source == "frame") slot.detections = f.detections;
          slot.frame = std::move(f);
        } catch (const InputError& e) {
          health.rejected(e.what());
          log("lifting", e.what());
          publish_rejected(m.frame_id, m.stamp_ns, e.what());
          pending.erase(m.frame_id);
        }
      }, 8);
      if (detections) {
        detections->take([&](const pom_msgs_Detections& m, const dds_sample_info_t&) {
          try {
            pending[m.frame_id].detections = from_msg(m.items, 0, 0);  // masks box-sized for now
          } catch (const InputError& e) {
            health.rejected(e.what());
            pending[m.frame_id].detections = std::vector<Detection>{};
            pending[m.frame_id].error = e.what();
          }
        });
      }
      // Complete frames: in order (lossless) or only the newest (realtime, the rest dropped).
      std::vector<FrameId> ready;
      for (const auto& [id, s] : pending) {
        if (s.frame && s.detections) ready.push_back(id);
      }
      if (realtime && ready.size() > 1) {
        for (std::size_t i = 0; i + 1 < ready.size(); ++i) pending.erase(ready[i]);
        health.dropped(ready.size() - 1);
        ready.erase(ready.begin(), ready.end() - 1);
      }
      for (FrameId id : ready) {
        Pending s = std::move(pending[id]);
        pending.erase(id);
        // Anything older that never completed is abandoned.
        while (!pending.empty() && pending.begin()->first < id) {
          pending.erase(pending.begin());
          health.dropped();
        }
        const auto t0 = std::chrono::steady_clock::now();
        FrameInput f = std::move(*s.frame);
        f.detections = std::move(*s.detections);
        try {
          expand_masks(f.detections, f.intrinsics.width, f.intrinsics.height);
          FrameReport report;
          ObservationSet o;
          o.frame_id = f.frame_id;
          o.stamp = f.stamp;
          o.items = engine.observe(f, report);
          o.ctx_feat = o.items.empty() ? engine.frame_feature(f.rgb) : o.items.front().ctx_feat;
          for (const auto& [why, n] : report.rejected)
            for (int k = 0; k < n; ++k) o.rejected.push_back(why);
          Msg<pom_msgs_Observations> m(&pom_msgs_Observations_desc);
          to_msg(o, *m);
          out.write(*m);
          health.processed(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        } catch (const InputError& e) {
          health.rejected(e.what());
          log("lifting", e.what());
          publish_rejected(f.frame_id, f.stamp, e.what());
        }
      }
    }
  } catch (const std::exception& e) {
    log("lifting", std::string("fatal: ") + e.what());
    return 1;
  }
  return 0;
}
