#pragma once
// pom_vlm_state: the VLM-based memory update of Appendix D as a node. Each narration on
// pom/narration is decided by pom::actions::ActionDecider (nouns by an LLM or the parser,
// association and STATE by a VLM over the frame with id markers or by the built-in rules, the
// agent's own actions validated by the VLM) and sent to the memory owner as one state-role
// MemoryUpdate: the set_state and the record_action of the action buffer, in one batch.
//
// With a VLM configured the node keeps the last frame_keep_s seconds of pom/frame (at most
// max_frames) to find the frame of a narration; a narration waits up to frame_wait_ms for its
// frame and is then decided without one (by the rules).
//
// It also gives each newly confirmed object its initial STATE (the engine config's
// state.starts_closed: a fridge starts `close`), as pom_offline does (initial_state_update).

#include <deque>
#include <memory>
#include <set>

#include "convert.hpp"
#include "owner_client.hpp"
#include "pipeline.hpp"
#include "pom/actions/action_decider.hpp"
#include "pom/llm/openai_chat_client.hpp"
#include "pom/memory/errors.hpp"
#include "runner.hpp"

namespace pom::node {

class VlmState : public Node {
 public:
  struct Options {
    std::string engine;  //!< the engine config, for its state section ("": built-in values)
    actions::DeciderConfig decider;
    int resend_ms = 1500;
    llm::ChatConfig llm;         //!< the noun extractor ("" base_url: the parser)
    llm::ChatConfig vlm;         //!< association, STATE and validation ("" base_url: none)
    double frame_keep_s = 3.0;   //!< frames kept for the VLM, seconds back from the newest
    int max_frames = 90;         //!< and at most this many (3 s at 30 Hz)
    double frame_match_s = 0.5;  //!< no frame of the narration's id: the nearest within this
    int frame_wait_ms = 1000;    //!< how long a narration waits for its frame
  };
  static void declare(options::OptionSet& set, Options& o) {
    set.add_enum("backend", o.decider.backend,
                 {{"rules", actions::Backend::kRules}, {"vlm", actions::Backend::kVlm}},
                 "who associates narrations with objects and decides STATE (rules: built-in; "
                 "vlm: the vlm endpoint over the frame with id markers)");
    set.add("resend_ms", o.resend_ms, "resend an update not acked after this (ms)",
            options::Range::closed(1, 3600000));
    set.add("engine", o.engine,
            "engine config file, for the initial STATE of its state section (default: built-in "
            "values)");
    set.add("frame_keep_s", o.frame_keep_s, "seconds of pom/frame kept for the VLM",
            options::Range::closed(0.1, 60));
    set.add("max_frames", o.max_frames, "frames kept for the VLM at most",
            options::Range::closed(1, 1000));
    set.add("frame_match_s", o.frame_match_s,
            "a narration without a frame of its id takes the nearest frame within this (s)",
            options::Range::closed(0, 10));
    set.add("frame_wait_ms", o.frame_wait_ms, "how long a narration waits for its frame (ms)",
            options::Range::closed(0, 60000));
    set.add("max_image_width", o.decider.max_image_width,
            "the marked frame sent to the VLM is scaled down to this width (px)",
            options::Range::closed(32, kMaxImageSide));
    set.config_extra([&o](options::YamlSection& root) {
      options::YamlSection l = root.child("llm");
      llm::read_chat_config(l, o.llm);
      options::YamlSection v = root.child("vlm");
      llm::read_chat_config(v, o.vlm);
    });
    set.check([&o] {
      if (o.decider.backend == actions::Backend::kVlm && o.vlm.base_url.empty()) {
        throw options::OptionError("backend: vlm needs vlm.base_url in the config file");
      }
    });
  }

  VlmState(NodeContext& ctx, const Options& o)
      : ctx_(ctx),
        options_(o),
        decider_(o.decider, backend(o.llm), backend(o.vlm)),
        initial_state_(engine_config(ctx.options(), o.engine).initial_state),
        narrations_(ctx.reader<pom_msgs_Narration>(topics::kNarration)),
        owner_(ctx, Role::kState, std::chrono::milliseconds(o.resend_ms)),
        view_(ctx) {
    // Frames are large: read only when a VLM will look at them.
    if (decider_.wants_frames()) {
      frames_reader_ =
          std::make_unique<Reader<pom_msgs_Frame>>(ctx.reader<pom_msgs_Frame>(topics::kFrame));
    }
    ctx.log(std::string("backend ") +
            (o.decider.backend == actions::Backend::kVlm ? "vlm" : "rules") +
            "; nouns: " + (o.llm.base_url.empty() ? "parser" : "llm " + o.llm.base_url) +
            "; vlm: " + (o.vlm.base_url.empty() ? "none" : o.vlm.base_url));
  }

  void spin_once() override {
    std::vector<ObjectId> changed;
    view_.poll(&changed);
    set_initial_states(changed);
    owner_.poll();
    owner_.resend_if_due();
    if (frames_reader_) take_frames();
    narrations_.take([&](const pom_msgs_Narration& m, const dds_sample_info_t&) {
      try {
        pending_.push_back({from_narration_msg(m), std::chrono::steady_clock::now()});
      } catch (const InputError& e) {
        ctx_.health().rejected(e.what());
        ctx_.log(std::string("narration refused: ") + e.what());
      }
    });
    decide_ready();
  }

 private:
  struct Pending {
    Narration narration;
    std::chrono::steady_clock::time_point received;
  };

  static std::shared_ptr<llm::ChatBackend> backend(const llm::ChatConfig& c) {
    if (c.base_url.empty()) return nullptr;
    return std::make_shared<llm::OpenAiChatClient>(c);
  }

  static Narration from_narration_msg(const pom_msgs_Narration& m) {
    Narration n;
    n.frame = m.frame_id;
    n.stamp = m.stamp_ns;
    n.text = str(m.text);
    n.verb = str(m.verb);
    for (std::uint32_t i = 0; i < m.objects._length; ++i) {
      n.objects.push_back(str(m.objects._buffer[i]));
    }
    n.object_ids.assign(m.object_ids._buffer, m.object_ids._buffer + m.object_ids._length);
    check_narration(n, "narration of frame " + std::to_string(m.frame_id));
    return n;
  }

  void take_frames() {
    frames_reader_->take([&](const pom_msgs_Frame& m, const dds_sample_info_t&) {
      try {
        FrameInput f = from_msg(m);
        if (f.rgb.empty()) return;
        frames_.push_back({f.frame_id, f.stamp, std::move(f.rgb), f.intrinsics, f.pose});
      } catch (const InputError& e) {
        ctx_.health().rejected(e.what());
      }
    });
    // Bounded: the last frame_keep_s seconds, at most max_frames.
    while (!frames_.empty() &&
           (frames_.size() > std::size_t(options_.max_frames) ||
            double(frames_.back().stamp - frames_.front().stamp) * 1e-9 > options_.frame_keep_s)) {
      frames_.pop_front();
    }
  }

  //! The frame of the narration's id, else the nearest in time within frame_match_s.
  const actions::FrameView* frame_of(const Narration& n) const {
    const actions::FrameView* best = nullptr;
    for (const actions::FrameView& f : frames_) {
      if (f.frame_id == n.frame) return &f;
      const double dt = std::abs(double(f.stamp - n.stamp)) * 1e-9;
      if (dt <= options_.frame_match_s &&
          (!best || dt < std::abs(double(best->stamp - n.stamp)) * 1e-9)) {
        best = &f;
      }
    }
    return best;
  }

  //! Newly confirmed objects of a starts_closed category get `close`, once per object (the
  //! owner acks a second one, from a restarted node, as a duplicate).
  void set_initial_states(const std::vector<ObjectId>& changed) {
    for (ObjectId id : changed) {
      const ObjectEntry* e = view_.memory().find(id);
      if (!e || initial_sent_.count(id)) continue;
      std::optional<MemoryUpdate> u =
          initial_state_update(*e, initial_state_, view_.memory().version());
      if (!u) continue;
      initial_sent_.insert(id);
      ctx_.log("object " + std::to_string(id) + " (" + e->category + ") starts close");
      owner_.send(std::move(*u), e->first_seen_frame, e->first_seen_stamp);
    }
  }

  //! Decides the narrations in order; one waits (and those after it) until its frame is here
  //! or frame_wait_ms passed.
  void decide_ready() {
    while (!pending_.empty()) {
      const Pending& p = pending_.front();
      const actions::FrameView* frame = decider_.wants_frames() ? frame_of(p.narration) : nullptr;
      const bool waited = std::chrono::steady_clock::now() - p.received >=
                          std::chrono::milliseconds(options_.frame_wait_ms);
      if (decider_.wants_frames() && !frame && !waited) return;
      decide(p.narration, frame);
      pending_.pop_front();
    }
  }

  void decide(const Narration& n, const actions::FrameView* frame) {
    const auto t0 = std::chrono::steady_clock::now();
    const actions::Decision d = decider_.decide(n, view_.memory(), frame);
    for (const std::string& note : d.notes) ctx_.log("\"" + n.text + "\": " + note);
    if (!d.action) {
      ctx_.log("no action decided for \"" + n.text + "\"");
      // Sent anyway, without ops: the owner records its id, so that the same narration again
      // (a second lap of a recording, a second replay) is a duplicate, not decided anew on a
      // later memory.
      MemoryUpdate u;
      u.update_id = make_update_id(Role::kState, n.frame, n.stamp);
      u.role = Role::kState;
      u.base_version = view_.memory().version();
      owner_.send(std::move(u), n.frame, n.stamp);
    } else {
      Narration with_nouns = n;
      with_nouns.objects = d.objects;
      MemoryUpdate u = action_update(with_nouns, *d.action, view_.memory());
      const ActionDecision& a = *d.action;
      // Acted on: its STATE is the narration's now, never an initial one sent after it.
      initial_sent_.insert(a.object_ids.front());
      ctx_.log("\"" + n.text + "\" -> object " + std::to_string(a.object_ids.front()) + " " +
               std::string(to_string(a.state)) + " (" + std::string(to_string(a.decided_by)) +
               ", state by " + std::string(to_string(a.state_by)) + ", success " +
               std::string(to_string(a.success)) + ")");
      owner_.send(std::move(u), n.frame, n.stamp);
    }
    ctx_.health().processed(since_ms(t0));
  }

  NodeContext& ctx_;
  Options options_;
  actions::ActionDecider decider_;
  const InitialStateConfig initial_state_;
  //! Objects given their initial STATE, or acted on by a narration, by this process.
  std::set<ObjectId> initial_sent_;
  Reader<pom_msgs_Narration> narrations_;
  std::unique_ptr<Reader<pom_msgs_Frame>> frames_reader_;
  OwnerClient owner_;
  MemoryView view_;
  std::deque<actions::FrameView> frames_;
  std::deque<Pending> pending_;
};

}  // namespace pom::node
