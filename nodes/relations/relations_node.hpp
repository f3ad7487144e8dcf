#pragma once
// pom_relations: Related_Object_Update as a node. After every applied reid update it recomputes
// on / uphold / in / contain for the objects whose boxes changed and their old and new partners,
// and sends the relations batch (empty when nothing changed, so that a lossless pipeline can
// wait for it). A reid update the owner refused (or a frame reid skipped) is passed on as a
// skip of that frame, acked "skipped", so that the chain never waits for a frame that will not
// come (docs/protocol.md, "Rejected frames"). It reads its own writes too: the next batch is
// computed on a view holding the last one.

#include <deque>

#include "convert.hpp"
#include "owner_client.hpp"
#include "pipeline.hpp"
#include "runner.hpp"

namespace pom::node {

class Relations : public Node {
 public:
  struct Options {
    std::string engine;
    int resend_ms = 1500;
  };
  static void declare(options::OptionSet& set, Options& o) {
    set.add("engine", o.engine, "engine config file (default: built-in values)");
    set.add("resend_ms", o.resend_ms, "resend an update not acked after this (ms)",
            options::Range::closed(1, 3600000));
  }

  Relations(NodeContext& ctx, const Options& o)
      : ctx_(ctx),
        engine_(relation_config(ctx, o)),
        owner_(ctx, Role::kRelations, std::chrono::milliseconds(o.resend_ms)),
        view_(ctx) {}

  std::chrono::milliseconds period() const override { return std::chrono::milliseconds(100); }

  void spin_once() override {
    view_.poll();
    owner_.poll([&](const Ack& a) {
      // A refused reid update of no frame (frame id -1) is nobody's frame: nothing to pass on.
      const bool passed_on = a.rejected() && a.frame_id >= 0;
      if (a.role == Role::kReid && (a.applied() || passed_on)) todo_.push_back(a);
    });
    view_.poll();
    owner_.resend_if_due();
    while (!todo_.empty() && owner_.settled(view_)) {
      const Ack& reid = todo_.front();
      if (reid.rejected()) {
        skip(reid);
      } else if (view_.caught_up(reid.version, reid.changed, reid.removed)) {
        update(reid);
      } else {
        break;
      }
      todo_.pop_front();
    }
    ctx_.health().set_memory_version(view_.memory().version());
  }

 private:
  static UpdaterConfig relation_config(NodeContext& ctx, const Options& o) {
    UpdaterConfig config = engine_config(ctx.options(), o.engine);
    config.compute_features = false;  // only the relation rules are used here
    return config;
  }

  void update(const Ack& reid) {
    const auto t0 = std::chrono::steady_clock::now();
    MemoryUpdate u = engine_.compute_relation_update(
        view_.memory(), reid.changed, make_update_id(Role::kRelations, reid.frame_id, reid.stamp));
    owner_.send(std::move(u), reid.frame_id, reid.stamp);
    ctx_.health().processed(since_ms(t0));
  }

  //! Nothing to compute for a frame whose reid update was refused or skipped: pass it on.
  void skip(const Ack& reid) {
    ctx_.health().skipped();
    owner_.skip(reid.frame_id, reid.stamp,
                std::string("reid ") + to_string(reid.status) + ": " + reid.reason);
  }

  NodeContext& ctx_;
  const MemoryUpdater engine_;
  OwnerClient owner_;
  MemoryView view_;
  std::deque<Ack> todo_;  //!< applied reid updates, in order
};

}  // namespace pom::node
