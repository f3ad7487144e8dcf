// pom_detector: publishes the detections of each frame on pom/detections. Backend "oracle":
// the instance masks the recording carries (simulator or labelled dataset).

#include <iostream>

#include "convert.hpp"
#include "node.hpp"
#include "pom/memory/errors.hpp"

using namespace pom;
using namespace pom::node;

int main(int argc, char** argv) {
  const char* usage =
      "usage: pom_detector [--domain N] [--config FILE] [--dds-config FILE]\n"
      "  Oracle detector: republishes the detections carried by each frame on pom/detections.\n";
  NodeArgs args = parse_args(argc, argv, "detector", usage);
  if (!args.rest.empty()) {
    std::cerr << "pom_detector: unknown argument " << args.rest[0] << "\n" << usage;
    return 2;
  }
  install_stop_handlers();
  try {
    Participant p(args.domain);
    const QosProfile stream = args.mode == "realtime" ? QosProfile::kLatest : QosProfile::kStream;
    Topic t_frame(p, &pom_msgs_Frame_desc, topics::kFrame, stream);
    Topic t_det(p, &pom_msgs_Detections_desc, topics::kDetections, stream);
    Reader<pom_msgs_Frame> frames(p, t_frame);
    Writer<pom_msgs_Detections> out(p, t_det);
    Health health(p, "detector");
    WaitSet ws(p);
    ws.attach(frames.get());
    while (!stop_requested()) {
      ws.wait(std::chrono::milliseconds(200));
      health.tick();
      frames.take([&](const pom_msgs_Frame& m, const dds_sample_info_t&) {
        const auto t0 = std::chrono::steady_clock::now();
        Msg<pom_msgs_Detections> d(&pom_msgs_Detections_desc);
        try {
          const auto dets = from_msg(m.detections, int(m.intrinsics.width), int(m.intrinsics.height));
          to_msg(m.frame_id, m.stamp_ns, dets, *d);
        } catch (const InputError& e) {
          health.rejected(e.what());
          log("detector", std::string("frame ") + std::to_string(m.frame_id) + " rejected: " + e.what());
          to_msg(m.frame_id, m.stamp_ns, {}, *d);  // downstream still sees the frame
        }
        out.write(*d);
        health.processed(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      });
    }
  } catch (const std::exception& e) {
    log("detector", std::string("fatal: ") + e.what());
    return 1;
  }
  return 0;
}
