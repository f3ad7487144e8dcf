#pragma once
// pom_relations: Related_Object_Update as a node. After every applied reid update it recomputes
// on / uphold / in / contain for the objects whose boxes changed and their old and new partners,
// and sends the relations batch (empty when nothing changed, so that a lossless pipeline can
// wait for it). It reads its own writes too: the next batch is computed on a view holding the
// last one.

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
        owner_(ctx, std::chrono::milliseconds(o.resend_ms)),
        view_(ctx) {}

  std::chrono::milliseconds period() const override { return std::chrono::milliseconds(100); }

  void spin_once() override {
    view_.poll();
    owner_.poll([&](const Ack& a) {
      if (a.role == Role::kReid && a.applied()) todo_.push_back(a);
    });
    view_.poll();
    owner_.resend_if_due();
    while (!todo_.empty() && owner_.settled(view_) &&
           view_.caught_up(todo_.front().version, todo_.front().changed, todo_.front().removed)) {
      update(todo_.front());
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

  NodeContext& ctx_;
  const MemoryUpdater engine_;
  OwnerClient owner_;
  MemoryView view_;
  std::deque<Ack> todo_;  //!< applied reid updates, in order
};

}  // namespace pom::node
