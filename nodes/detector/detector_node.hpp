#pragma once
// pom_detector: publishes the detections of each frame on pom/detections. Backend "oracle":
// the instance masks the recording carries (simulator or labelled dataset).

#include "convert.hpp"
#include "pom/memory/errors.hpp"
#include "runner.hpp"

namespace pom::node {

class Detector : public Node {
 public:
  struct Options {};
  static void declare(options::OptionSet&, Options&) {}

  Detector(NodeContext& ctx, const Options&)
      : ctx_(ctx),
        frames_(ctx.reader<pom_msgs_Frame>(topics::kFrame)),
        out_(ctx.writer<pom_msgs_Detections>(topics::kDetections)) {}

  void spin_once() override {
    frames_.take([&](const pom_msgs_Frame& m, const dds_sample_info_t&) { detect(m); });
  }

 private:
  void detect(const pom_msgs_Frame& m) {
    const auto t0 = std::chrono::steady_clock::now();
    Msg<pom_msgs_Detections> d(&pom_msgs_Detections_desc);
    try {
      const int w = int(m.intrinsics.width), h = int(m.intrinsics.height);
      check_image_size(w, h, "frame " + std::to_string(m.frame_id) + ": intrinsics");
      const auto dets = from_msg(m.detections, w, h);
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
  Reader<pom_msgs_Frame> frames_;
  Writer<pom_msgs_Detections> out_;
};

}  // namespace pom::node
