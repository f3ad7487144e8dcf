#pragma once
// pom_detector: publishes the detections of each frame on pom/detections, made by the backend
// that `detector.type` of the engine config chooses (libmemory detector.hpp): "oracle" (the
// detections the frame carries: a simulator, a labelled recording), "geometry" (objects from
// depth alone, no model file), "onnx" (an exported open-vocabulary detector) or "auto" (the
// default: geometry until a frame carries detections, the oracle from then on).

#include <memory>

#include "convert.hpp"
#include "pipeline.hpp"
#include "pom/memory/detector.hpp"
#include "pom/memory/errors.hpp"
#include "runner.hpp"

namespace pom::node {

class Detector : public Node {
 public:
  struct Options {
    std::string engine;    //!< engine config file (relative to the node's YAML)
    std::string detector;  //!< overrides the engine config's detector.type
  };
  static void declare(options::OptionSet& set, Options& o) {
    set.add("engine", o.engine,
            "engine config file with the detector: section (default: built-in)");
    set.add("detector", o.detector,
            "backend: auto, oracle, geometry or onnx (default: the engine config's detector.type)");
  }

  Detector(NodeContext& ctx, const Options& o)
      : ctx_(ctx),
        backend_(make_backend(ctx, o)),
        frames_(ctx.reader<pom_msgs_Frame>(topics::kFrame)),
        out_(ctx.writer<pom_msgs_Detections>(topics::kDetections)) {
    ctx_.log("detector backend: " + backend_->name());
  }

  void spin_once() override {
    if (!ctx_.realtime()) {
      frames_.take([&](const pom_msgs_Frame& m, const dds_sample_info_t&) { detect(m); });
      return;
    }
    // Realtime: only the newest frame of what is waiting is processed; Health counts the
    // others as dropped (processing_frame).
    const pom_msgs_Frame* newest = nullptr;
    frames_.take_all([&](const std::vector<const pom_msgs_Frame*>& batch) {
      for (const pom_msgs_Frame* m : batch) {
        if (!newest || m->frame_id > newest->frame_id) newest = m;
      }
      if (!newest) return;
      ctx_.health().processing_frame(newest->frame_id);
      detect(*newest);
    });
  }

 private:
  static std::unique_ptr<pom::Detector> make_backend(NodeContext& ctx, const Options& o) {
    DetectorConfig c = engine_config(ctx.options(), o.engine).detector;
    if (!o.detector.empty()) c.type = o.detector;
    return make_detector(c);
  }

  void detect(const pom_msgs_Frame& m) {
    const auto t0 = std::chrono::steady_clock::now();
    Msg<pom_msgs_Detections> d(&pom_msgs_Detections_desc);
    try {
      const int w = int(m.intrinsics.width), h = int(m.intrinsics.height);
      check_image_size(w, h, "frame " + std::to_string(m.frame_id) + ": intrinsics");
      std::vector<Detection> dets;
      if (backend_->name() == "oracle") {
        dets = from_msg(m.detections, w, h);  // no images needed
      } else {
        dets = backend_->detect(from_msg(m));
      }
      to_msg(m.frame_id, m.stamp_ns, dets, cv::Size(w, h), *d);
    } catch (const InputError& e) {
      ctx_.health().rejected(e.what());
      ctx_.log("frame " + std::to_string(m.frame_id) + " rejected: " + e.what());
      to_msg(m.frame_id, m.stamp_ns, {}, cv::Size(), *d);  // downstream still sees the frame
    }
    out_.write(*d);
    ctx_.health().processed(since_ms(t0));
  }

  NodeContext& ctx_;
  std::unique_ptr<pom::Detector> backend_;
  Reader<pom_msgs_Frame> frames_;
  Writer<pom_msgs_Detections> out_;
};

}  // namespace pom::node
