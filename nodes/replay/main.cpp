// pom_replay: a sensor source that publishes a dataset folder's frames on pom/frame (with the
// oracle detections the folder carries), at a fixed rate (realtime) or as fast as the pipeline
// acknowledges them (lossless: frame t + window is sent once frame t is acked by the pacing
// role). Prints throughput and frame-stamp-to-ack latency at the end.
// `pom_replay FILE ...` publishes a recording instead (recording_replay.cpp).

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <thread>

#include "convert.hpp"
#include "node.hpp"
#include "pipeline.hpp"
#include "pom/io/dataset.hpp"
#include "pom/memory/errors.hpp"
#include "recording_replay.hpp"

using namespace pom;
using namespace pom::node;

namespace {

constexpr const char* kUsage =
    "usage: pom_replay --dataset DIR [--lossless | --rate HZ] [--pace-on reid|relations]\n"
    "                  [--window N] [--max-frames N] [--loop] [--restamp] [--report FILE]\n"
    "                  [--domain N] [--timeout S] [--readers N]\n"
    "  Publishes the frames of a dataset folder on pom/frame. --lossless waits for each frame's\n"
    "  ack (default), --rate publishes at HZ and never waits. --restamp stamps frames with the\n"
    "  wall clock at publication (for latency figures). --readers: readers of pom/frame to wait\n"
    "  for before the first frame (default 3: detector, lifting, reid).\n"
    "\n";

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(p * double(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  NodeArgs args = parse_args(argc, argv, "replay", std::string(kUsage) + kRecordingReplayUsage);
  // Without --dataset the argument is a recording (pom_record's LCM event log).
  if (std::find(args.rest.begin(), args.rest.end(), "--dataset") == args.rest.end()) {
    return replay_recording(args);
  }
  std::string dataset, report_path, pace = "relations";
  double rate = 0, timeout_s = 30;
  long window = 1, max_frames = -1;
  bool loop = false, restamp = false;
  int readers_arg = -1;
  try {
    for (std::size_t i = 0; i < args.rest.size(); ++i) {
      const std::string& k = args.rest[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= args.rest.size()) throw InputError(k + " needs a value");
        return args.rest[++i];
      };
      if (k == "--dataset") dataset = value();
      else if (k == "--lossless") rate = 0;
      else if (k == "--rate") rate = std::stod(value());
      else if (k == "--pace-on") pace = value();
      else if (k == "--window") window = std::stol(value());
      else if (k == "--max-frames") max_frames = std::stol(value());
      else if (k == "--loop") loop = true;
      else if (k == "--restamp") restamp = true;
      else if (k == "--report") report_path = value();
      else if (k == "--timeout") timeout_s = std::stod(value());
      else if (k == "--readers") readers_arg = std::stoi(value());
      else throw InputError("unknown argument " + k);
    }
    if (dataset.empty()) throw InputError("--dataset is required");
    if (pace != "reid" && pace != "relations") throw InputError("--pace-on must be reid or relations");
    if (window < 1 || rate < 0) throw InputError("--window must be >= 1 and --rate >= 0");
  } catch (const std::exception& e) {
    std::cerr << "pom_replay: " << e.what() << "\n" << kUsage;
    return 2;
  }
  install_stop_handlers();
  try {
    const Dataset ds = Dataset::open(dataset);
    const std::size_t n = max_frames >= 0 ? std::min<std::size_t>(ds.size(), std::size_t(max_frames)) : ds.size();
    Participant p(args.domain);
    const bool lossless = rate == 0;
    Topic t_frame(p, &pom_msgs_Frame_desc, topics::kFrame, lossless ? QosProfile::kStream : QosProfile::kLatest);
    Topic t_ack(p, &pom_msgs_UpdateAck_desc, topics::kUpdateAck, QosProfile::kEvents);
    Writer<pom_msgs_Frame> frames(p, t_frame);
    Reader<pom_msgs_UpdateAck> acks(p, t_ack);
    WaitSet ws(p);
    ws.attach(acks.get());
    const Role pace_role = pace == "reid" ? Role::kReid : Role::kRelations;
    // Wait for the pipeline's readers of pom/frame (detector or lifting, and reid).
    const int readers = readers_arg >= 0 ? readers_arg
                        : args.config["readers"] ? args.config["readers"].as<int>() : 3;
    if (!frames.wait_for_readers(readers, std::chrono::seconds(int(timeout_s)))) {
      log("replay", "only " + std::to_string(frames.matched()) + " of " + std::to_string(readers) +
                        " readers of pom/frame after " + std::to_string(timeout_s) + " s; going on");
    }
    std::map<FrameId, std::int64_t> sent_at;  // frame -> publication time (ns)
    std::vector<double> latency_ms;
    std::size_t acked = 0, rejected = 0, published = 0;
    FrameId next = 0;
    std::uint64_t final_version = 0;
    const auto start = std::chrono::steady_clock::now();
    auto last_progress = std::chrono::steady_clock::now();
    auto drain = [&]() {
      acks.take([&](const pom_msgs_UpdateAck& m, const dds_sample_info_t&) {
        if (m.role != std::uint8_t(pace_role)) return;
        const auto it = sent_at.find(m.frame_id);
        if (it == sent_at.end()) return;
        latency_ms.push_back(double(now_ns() - (restamp ? m.stamp_ns : it->second)) / 1e6);
        sent_at.erase(it);
        ++acked;
        if (m.status == 2) ++rejected;
        final_version = std::max(final_version, m.memory_version);
        last_progress = std::chrono::steady_clock::now();
      });
    };
    const auto period = std::chrono::duration<double>(rate > 0 ? 1.0 / rate : 0.0);
    auto next_time = std::chrono::steady_clock::now();
    std::size_t round = 0;
    while (!stop_requested()) {
      if (std::size_t(next) >= n) {
        if (!loop || n == 0) break;
        next = 0;
        ++round;
      }
      if (lossless) {
        while (!stop_requested() && long(sent_at.size()) >= window) {
          ws.wait(std::chrono::milliseconds(100));
          drain();
          if (std::chrono::steady_clock::now() - last_progress > std::chrono::duration<double>(timeout_s)) {
            throw std::runtime_error("no ack for " + std::to_string(timeout_s) + " s (frame " +
                                     std::to_string(sent_at.begin()->first) + ")");
          }
        }
      } else {
        std::this_thread::sleep_until(next_time);
        next_time += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
        drain();
      }
      FrameInput f;
      try {
        f = ds.load(std::size_t(next));
      } catch (const InputError& e) {
        log("replay", std::string("skipping frame: ") + e.what());
        ++next;
        continue;
      }
      f.frame_id = FrameId(round * n) + f.frame_id;
      const std::int64_t t = now_ns();
      if (restamp) f.stamp = t;
      Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
      to_msg(f, *m);
      sent_at[f.frame_id] = t;
      frames.write(*m);
      ++published;
      last_progress = std::chrono::steady_clock::now();
      ++next;
    }
    // The last acks.
    while (!stop_requested() && !sent_at.empty() &&
           std::chrono::steady_clock::now() - last_progress < std::chrono::duration<double>(lossless ? timeout_s : 2.0)) {
      ws.wait(std::chrono::milliseconds(100));
      drain();
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    char line[512];
    std::snprintf(line, sizeof line,
                  "replay: %zu frames published, %zu acked (%zu rejected) in %.2f s: %.1f acked frames/s; "
                  "latency to %s ack p50 %.1f ms, p99 %.1f ms; memory version %llu",
                  published, acked, rejected, secs, double(acked) / secs, pace.c_str(),
                  percentile(latency_ms, 0.5), percentile(latency_ms, 0.99),
                  static_cast<unsigned long long>(final_version));
    std::cout << line << std::endl;
    if (!report_path.empty()) {
      std::ofstream r(report_path);
      r << "{\"published\": " << published << ", \"acked\": " << acked << ", \"rejected\": " << rejected
        << ", \"seconds\": " << secs << ", \"fps\": " << double(acked) / secs
        << ", \"latency_p50_ms\": " << percentile(latency_ms, 0.5)
        << ", \"latency_p99_ms\": " << percentile(latency_ms, 0.99)
        << ", \"memory_version\": " << final_version << "}\n";
    }
    return (lossless && acked < published) ? 3 : 0;
  } catch (const std::exception& e) {
    log("replay", std::string("fatal: ") + e.what());
    return 1;
  }
}
