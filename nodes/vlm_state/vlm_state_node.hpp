#pragma once
// pom_vlm_state: STATE updates from action narrations (Appendix D). Backend "rules" (built in):
// the narration's verb sets the STATE of the object it names (state_rules.hpp). The VLM
// backend (an OpenAI-compatible endpoint) is not implemented yet.

#include "convert.hpp"
#include "owner_client.hpp"
#include "pipeline.hpp"
#include "pom/memory/state_rules.hpp"
#include "runner.hpp"

namespace pom::node {

class VlmState : public Node {
 public:
  enum class Backend { kRules };
  struct Options {
    Backend backend = Backend::kRules;
    int resend_ms = 1500;
  };
  static void declare(options::OptionSet& set, Options& o) {
    set.add_enum("backend", o.backend, {{"rules", Backend::kRules}},
                 "how STATE is decided (rules: built-in verb rules)");
    set.add("resend_ms", o.resend_ms, "resend an update not acked after this (ms)")
        ->check(CLI::Range(1, 3600000));
  }

  VlmState(NodeContext& ctx, const Options& o)
      : ctx_(ctx),
        narrations_(ctx.reader<pom_msgs_Narration>(topics::kNarration)),
        owner_(ctx, std::chrono::milliseconds(o.resend_ms)),
        view_(ctx) {}

  void spin_once() override {
    view_.poll();
    owner_.poll();
    owner_.resend_if_due();
    narrations_.take([&](const pom_msgs_Narration& m, const dds_sample_info_t&) { narrate(m); });
  }

 private:
  void narrate(const pom_msgs_Narration& m) {
    const auto t0 = std::chrono::steady_clock::now();
    Narration n;
    n.frame = m.frame_id;
    n.stamp = m.stamp_ns;
    n.text = str(m.text);
    n.verb = str(m.verb);
    for (std::uint32_t i = 0; i < m.objects._length; ++i) {
      n.objects.push_back(str(m.objects._buffer[i]));
    }
    MemoryUpdate u = state_update_from_narration(n, view_.memory());
    if (u.ops.empty()) {
      ctx_.log("no state change for \"" + n.text + "\"");
    } else {
      owner_.send(std::move(u), n.frame, n.stamp);
    }
    ctx_.health().processed(since_ms(t0));
  }

  NodeContext& ctx_;
  Reader<pom_msgs_Narration> narrations_;
  OwnerClient owner_;
  MemoryView view_;
};

}  // namespace pom::node
