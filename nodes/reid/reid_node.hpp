#pragma once
// pom_reid: Appendix C / Algorithms 2–4 as a node. For each frame (pom/frame for pose, depth and
// colour, pom/observations from lifting) it splits the memory in view into static and dynamic
// objects, re-identifies the observations, creates new objects, removes duplicates and sends
// one MemoryUpdate to the owner. It reads its own writes: before frame t+1 it waits for the ack
// of frame t and for its view (pom/object) to hold that version (and, in lossless mode, for the
// relations update of frame t), otherwise it would duplicate objects (docs/protocol.md).

#include <map>
#include <optional>

#include "convert.hpp"
#include "owner_client.hpp"
#include "pipeline.hpp"
#include "pom/memory/errors.hpp"
#include "runner.hpp"

namespace pom::node {

class Reid : public Node {
 public:
  struct Options {
    std::string engine;
    //! Wait for the relations update of frame t before frame t+1 (default: in lossless mode).
    std::optional<bool> wait_for_relations;
    int resend_ms = 1500;
  };
  static void declare(options::OptionSet& set, Options& o) {
    set.add("engine", o.engine, "engine config file (default: built-in values)");
    set.add("wait_for_relations", o.wait_for_relations,
            "wait for the relations update of each frame (default: true in lossless mode)");
    set.add("resend_ms", o.resend_ms, "resend an update not acked after this (ms)",
            options::Range::closed(1, 3600000));
  }

  Reid(NodeContext& ctx, const Options& o)
      : ctx_(ctx),
        wait_for_relations_(o.wait_for_relations.value_or(!ctx.realtime())),
        resend_after_(o.resend_ms),
        engine_(engine_config(ctx.options(), o.engine)),
        frames_(ctx.reader<pom_msgs_Frame>(topics::kFrame)),
        observations_(ctx.reader<pom_msgs_Observations>(topics::kObservations)),
        owner_(ctx, Role::kReid, std::chrono::milliseconds(o.resend_ms)),
        view_(ctx) {}

  std::chrono::milliseconds period() const override { return std::chrono::milliseconds(100); }

  void spin_once() override {
    int objects_taken = view_.poll();
    owner_.poll([&](const Ack& a) {
      if (awaiting_ && a.role == Role::kRelations && a.frame_id == awaiting_->frame_id) {
        awaiting_->relations_ack = a;
      }
    });
    frames_.take([&](const pom_msgs_Frame& m, const dds_sample_info_t&) { take_frame(m); }, 8);
    observations_.take(
        [&](const pom_msgs_Observations& m, const dds_sample_info_t&) { take_observations(m); });
    objects_taken += view_.poll();
    ctx_.health().set_memory_version(view_.memory().version());
    if (!view_synced(objects_taken)) return;
    owner_.resend_if_due();
    if (!previous_frame_done()) return;
    if (const std::optional<FrameId> id = next_frame()) handle(*id);
    ctx_.health().set_queued(pending_.size());
  }

 private:
  struct Pending {
    std::optional<FrameInput> frame;
    std::optional<ObservationSet> obs;
    bool bad = false;
    std::string why;  //!< when bad: the first reason
    StampNs stamp = 0;
  };
  //! The frame whose update was sent last, until it is complete.
  struct Awaiting {
    FrameId frame_id = -1;
    std::optional<Ack> relations_ack;
    //! Since when our ack is in and the relations update is awaited.
    std::optional<std::chrono::steady_clock::time_point> relations_wait_since;
  };

  void take_frame(const pom_msgs_Frame& m) {
    Pending& s = pending_[m.frame_id];
    s.stamp = m.stamp_ns;
    try {
      s.frame = from_msg(m);
    } catch (const InputError& e) {
      mark_bad(s, e.what());
      ctx_.health().rejected(e.what());
      ctx_.log(e.what());
    }
  }

  static void mark_bad(Pending& s, const std::string& why) {
    if (!s.bad) s.why = why;
    s.bad = true;
  }

  void take_observations(const pom_msgs_Observations& m) {
    Pending& s = pending_[m.frame_id];
    s.stamp = m.stamp_ns;
    try {
      s.obs = from_msg(m);
      for (const std::string& r : s.obs->rejected) {
        if (r.rfind("frame rejected", 0) == 0) mark_bad(s, "lifting: " + r);
      }
    } catch (const InputError& e) {
      mark_bad(s, e.what());
      ctx_.health().rejected(e.what());
    }
  }

  //! A (re)started reid must not compute an update on a view that does not hold the owner's
  //! memory yet (it would create every object again): before the first frame it waits until
  //! it follows a serving owner (pom/owner) and the transient-local history of pom/object has
  //! stopped arriving (kSettle without a sample): without an owner at all it starts anyway
  //! after kSyncLimit, with one after kSyncLimitWithOwner (a memory of 100,000 objects takes
  //! seconds to arrive; starting on a part of it would create the rest again).
  bool view_synced(int objects_taken) {
    if (synced_) return true;
    constexpr auto kSettle = std::chrono::milliseconds(200);
    constexpr auto kSyncLimit = std::chrono::seconds(3);
    constexpr auto kSyncLimitWithOwner = std::chrono::seconds(60);
    const auto now = std::chrono::steady_clock::now();
    if (objects_taken > 0) last_object_at_ = now;
    dds_subscription_matched_status_t st{};
    dds_get_subscription_matched_status(view_.reader(), &st);
    if (st.current_count > 0 && ctx_.owners().roster().followed() && !matched_at_) {
      matched_at_ = now;
    }
    synced_ = (matched_at_ && now - *matched_at_ >= kSettle && now - last_object_at_ >= kSettle) ||
              now - started_ >= (matched_at_ ? kSyncLimitWithOwner : kSyncLimit);
    if (synced_) {
      ctx_.log("view holds " + std::to_string(view_.memory().size()) + " objects at version " +
               std::to_string(view_.memory().version()) +
               (matched_at_ ? "" : " (no memory owner seen)"));
    }
    return synced_;
  }

  //! Our last update is acked and in the view, and so is the relations update of its frame
  //! (when waiting for it; not after a rejection or a skip, which relations only passes on).
  bool previous_frame_done() {
    if (!awaiting_) return true;
    if (!owner_.settled(view_)) return false;
    const Ack& own = *owner_.last_ack();
    const std::optional<Ack>& rel = awaiting_->relations_ack;
    const bool relations_done = !wait_for_relations_ || own.rejected() ||
                                (rel && view_.caught_up(rel->version, rel->changed, rel->removed));
    if (!relations_done) {
      repeat_if_relations_overdue();
      return false;
    }
    awaiting_.reset();
    return true;
  }

  //! Acks are volatile: a relations node that matched the owner after our ack went out (it
  //! started late, or restarted) never saw it and will not compute the frame's relations.
  //! After resend_ms without them our update goes out again; the owner answers the duplicate
  //! with the first ack's content, which relations then takes.
  void repeat_if_relations_overdue() {
    const auto now = std::chrono::steady_clock::now();
    if (!awaiting_->relations_wait_since) awaiting_->relations_wait_since = now;
    if (now - *awaiting_->relations_wait_since < resend_after_) return;
    ctx_.log("no relations update for frame " + std::to_string(awaiting_->frame_id) + " after " +
             std::to_string(resend_after_.count()) + " ms");
    owner_.repeat_last();
    awaiting_->relations_wait_since = now;
  }

  //! The next frame: the oldest complete one (lossless) or the newest (realtime).
  std::optional<FrameId> next_frame() {
    std::vector<FrameId> ready;
    for (const auto& [id, s] : pending_) {
      if (s.bad || (s.frame && s.obs)) ready.push_back(id);
    }
    if (ready.empty()) return std::nullopt;
    FrameId id = ready.front();
    if (ctx_.realtime()) {
      id = ready.back();
      ctx_.health().processing_frame(id);  // the frames in between are counted as dropped
    }
    return id;
  }

  void handle(FrameId id) {
    Pending s = std::move(pending_[id]);
    for (auto it = pending_.begin(); it != pending_.end() && it->first <= id;) {
      it = pending_.erase(it);
    }
    const auto t0 = std::chrono::steady_clock::now();
    awaiting_ = Awaiting{id, std::nullopt, std::nullopt};
    if (!s.bad) {
      try {
        FrameReport report;
        owner_.send(
            engine_.compute_reid_update(*s.frame, std::move(s.obs->items), view_.memory(), &report),
            id, s.stamp);
        ctx_.health().processed(since_ms(t0));
        return;
      } catch (const InputError& e) {
        ctx_.health().rejected(e.what());
        s.why = e.what();
      }
    }
    // Nothing to apply: a skip, acked "skipped", lets the chain (relations, replay) move on.
    owner_.skip(id, s.stamp, s.why);
    ctx_.health().processed(since_ms(t0));
  }

  NodeContext& ctx_;
  const bool wait_for_relations_;
  const std::chrono::milliseconds resend_after_;
  MemoryUpdater engine_;
  Reader<pom_msgs_Frame> frames_;
  Reader<pom_msgs_Observations> observations_;
  OwnerClient owner_;
  MemoryView view_;
  std::map<FrameId, Pending> pending_;
  std::optional<Awaiting> awaiting_;
  bool synced_ = false;
  const std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  std::optional<std::chrono::steady_clock::time_point> matched_at_;
  std::chrono::steady_clock::time_point last_object_at_ = started_;
};

}  // namespace pom::node
