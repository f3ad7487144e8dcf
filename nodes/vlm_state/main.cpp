// pom_vlm_state: STATE updates from action narrations (Appendix D). Backend "rules" (built in):
// the narration's verb sets the STATE of the object it names (state_rules.hpp). The VLM
// backend (an OpenAI-compatible endpoint) is not implemented yet.

#include <iostream>

#include "convert.hpp"
#include "node.hpp"
#include "pipeline.hpp"
#include "pom/memory/state_rules.hpp"

using namespace pom;
using namespace pom::node;

int main(int argc, char** argv) {
  const char* usage =
      "usage: pom_vlm_state [--domain N] [--config FILE]\n"
      "  Sets STATE (open, close, in hand, normal) from pom/narration with built-in verb rules.\n";
  NodeArgs args = parse_args(argc, argv, "vlm_state", usage);
  if (!args.rest.empty()) {
    std::cerr << "pom_vlm_state: unknown argument " << args.rest[0] << "\n" << usage;
    return 2;
  }
  const std::string backend = args.config["backend"] ? args.config["backend"].as<std::string>() : "rules";
  if (backend != "rules") {
    std::cerr << "pom_vlm_state: backend '" << backend << "' is not available (only 'rules')\n";
    return 2;
  }
  install_stop_handlers();
  try {
    Participant p(args.domain);
    Topic t_narr(p, &pom_msgs_Narration_desc, topics::kNarration, QosProfile::kEvents);
    Topic t_update(p, &pom_msgs_MemoryUpdate_desc, topics::kMemoryUpdate, QosProfile::kEvents);
    Topic t_object(p, &pom_msgs_ObjectEntry_desc, topics::kObject, QosProfile::kState);
    Reader<pom_msgs_Narration> narrations(p, t_narr);
    Writer<pom_msgs_MemoryUpdate> updates(p, t_update);
    MemoryView view(p, t_object);
    Health health(p, "vlm_state");
    WaitSet ws(p);
    ws.attach(narrations.get());
    ws.attach(view.reader());
    while (!stop_requested()) {
      ws.wait(std::chrono::milliseconds(200));
      health.tick();
      view.poll();
      narrations.take([&](const pom_msgs_Narration& m, const dds_sample_info_t&) {
        const auto t0 = std::chrono::steady_clock::now();
        Narration n;
        n.frame = m.frame_id;
        n.stamp = m.stamp_ns;
        n.text = str(m.text);
        n.verb = str(m.verb);
        for (std::uint32_t i = 0; i < m.objects._length; ++i) n.objects.push_back(str(m.objects._buffer[i]));
        const MemoryUpdate u = state_update_from_narration(n, view.memory());
        if (u.ops.empty()) {
          log("vlm_state", "no state change for \"" + n.text + "\"");
        } else {
          Msg<pom_msgs_MemoryUpdate> msg(&pom_msgs_MemoryUpdate_desc);
          to_msg(u, n.frame, n.stamp, *msg);
          updates.write(*msg);
        }
        health.processed(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      });
    }
  } catch (const std::exception& e) {
    log("vlm_state", std::string("fatal: ") + e.what());
    return 1;
  }
  return 0;
}
