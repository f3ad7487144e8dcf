#pragma once
// pom_lifting: Appendix B as a node. Joins each frame with its detections, lifts every
// detection to a world box (mask ∩ depth, ray trim, AABB; box-only detections are segmented
// from depth) and takes the crop and frame features; publishes pom/observations.

#include <map>
#include <optional>

#include "convert.hpp"
#include "pipeline.hpp"
#include "pom/memory/errors.hpp"
#include "runner.hpp"

namespace pom::node {

class Lifting : public Node {
 public:
  enum class Source { kTopic, kFrame };
  struct Options {
    std::string engine;  //!< engine config file (relative to the node's YAML)
    Source detections = Source::kTopic;
  };
  static void declare(options::OptionSet& set, Options& o) {
    set.add("engine", o.engine, "engine config file (default: built-in values)");
    set.add_enum("detections", o.detections, {{"topic", Source::kTopic}, {"frame", Source::kFrame}},
                 "where detections come from: pom/detections, or the frame itself");
  }

  Lifting(NodeContext& ctx, const Options& o)
      : ctx_(ctx),
        engine_(engine_config(ctx.options(), o.engine)),
        frames_(ctx.reader<pom_msgs_Frame>(topics::kFrame)),
        out_(ctx.writer<pom_msgs_Observations>(topics::kObservations)) {
    if (o.detections == Source::kTopic) {
      detections_.emplace(ctx.reader<pom_msgs_Detections>(topics::kDetections));
    }
  }

  void spin_once() override {
    frames_.take([&](const pom_msgs_Frame& m, const dds_sample_info_t&) { take_frame(m); }, 8);
    if (detections_) {
      detections_->take(
          [&](const pom_msgs_Detections& m, const dds_sample_info_t&) { take_detections(m); });
    }
    for (FrameId id : ready_frames()) lift(id);
    ctx_.health().set_queued(pending_.size());
  }

 private:
  struct Pending {
    std::optional<FrameInput> frame;
    std::optional<std::vector<Detection>> detections;
    std::string error;
  };

  void take_frame(const pom_msgs_Frame& m) {
    try {
      FrameInput f = from_msg(m);
      Pending& slot = pending_[f.frame_id];
      if (!detections_) slot.detections = f.detections;
      slot.frame = std::move(f);
    } catch (const InputError& e) {
      ctx_.health().rejected(e.what());
      ctx_.log(e.what());
      publish_rejected(m.frame_id, m.stamp_ns, e.what());
      pending_.erase(m.frame_id);
    }
  }

  void take_detections(const pom_msgs_Detections& m) {
    try {
      pending_[m.frame_id].detections = from_msg(m.items, 0, 0);  // masks box-sized for now
    } catch (const InputError& e) {
      ctx_.health().rejected(e.what());
      pending_[m.frame_id].detections = std::vector<Detection>{};
      pending_[m.frame_id].error = e.what();
    }
  }

  //! Complete frames: in order (lossless) or only the newest (realtime, the rest dropped:
  //! Health counts them, processing_frame).
  std::vector<FrameId> ready_frames() {
    std::vector<FrameId> ready;
    for (const auto& [id, s] : pending_) {
      if (s.frame && s.detections) ready.push_back(id);
    }
    if (ctx_.realtime() && ready.size() > 1) {
      for (std::size_t i = 0; i + 1 < ready.size(); ++i) pending_.erase(ready[i]);
      ready.erase(ready.begin(), ready.end() - 1);
    }
    return ready;
  }

  void lift(FrameId id) {
    Pending s = std::move(pending_[id]);
    pending_.erase(id);
    // Anything older that never completed is abandoned (lossless: a frame whose partner
    // was lost; realtime: counted as dropped by processing_frame).
    while (!pending_.empty() && pending_.begin()->first < id) pending_.erase(pending_.begin());
    if (ctx_.realtime()) ctx_.health().processing_frame(id);
    const auto t0 = std::chrono::steady_clock::now();
    FrameInput f = std::move(*s.frame);
    f.detections = std::move(*s.detections);
    try {
      check_mask_boxes(f.detections, f.intrinsics.width, f.intrinsics.height);
      FrameReport report;
      ObservationSet o;
      o.frame_id = f.frame_id;
      o.stamp = f.stamp;
      o.items = engine_.observe(f, report);
      o.ctx_feat = o.items.empty() ? engine_.frame_feature(f.rgb) : o.items.front().ctx_feat;
      for (const auto& [why, n] : report.rejected)
        for (int k = 0; k < n; ++k) o.rejected.push_back(why);
      Msg<pom_msgs_Observations> m(&pom_msgs_Observations_desc);
      to_msg(o, *m);
      out_.write(*m);
      ctx_.health().processed(since_ms(t0));
    } catch (const InputError& e) {
      ctx_.health().rejected(e.what());
      ctx_.log(e.what());
      publish_rejected(f.frame_id, f.stamp, e.what());
    }
  }

  void publish_rejected(FrameId id, StampNs stamp, const std::string& why) {
    ObservationSet o;
    o.frame_id = id;
    o.stamp = stamp;
    o.rejected.push_back("frame rejected: " + why);
    Msg<pom_msgs_Observations> m(&pom_msgs_Observations_desc);
    to_msg(o, *m);
    out_.write(*m);
  }

  NodeContext& ctx_;
  MemoryUpdater engine_;
  Reader<pom_msgs_Frame> frames_;
  std::optional<Reader<pom_msgs_Detections>> detections_;
  Writer<pom_msgs_Observations> out_;
  std::map<FrameId, Pending> pending_;
};

}  // namespace pom::node
