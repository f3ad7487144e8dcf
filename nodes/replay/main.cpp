// pom_replay: a sensor source that publishes a dataset folder's frames on pom/frame (with the
// oracle detections the folder carries), at a fixed rate (realtime) or as fast as the pipeline
// acknowledges them (lossless: frame t + window is sent once frame t is acked by the pacing
// role). Every frame is decoded before the first publication, as a camera hands over frames
// it does not have to decode: the publishing loop only stamps, converts and writes. Depth
// travels as 16UC1 with the dataset's scale. Prints throughput and frame-stamp-to-ack latency
// at the end.
// `pom_replay FILE ...` publishes a recording instead (recording_replay.cpp).

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <thread>

#include "convert.hpp"
#include "node.hpp"
#include "pacing.hpp"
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
    "                  [--domain N] [--timeout S] [--readers N] [--claim-ms MS]\n"
    "                  [--resend-after S] [--depth 16UC1|32FC1] [--preload-limit-mb MB]\n"
    "  Publishes the frames of a dataset folder on pom/frame. --lossless waits for each frame's\n"
    "  ack (default), --rate publishes at HZ and never waits. --restamp stamps frames with the\n"
    "  wall clock at publication (for latency figures). --readers: readers of pom/frame to wait\n"
    "  for before the first frame (default 3: detector, lifting, reid). --loop starts over at\n"
    "  the end with new frame ids (frame id + lap x frames): each lap is new input, unlike the\n"
    "  --loop of a recording. Frames the pipeline refused are counted and reported. One replay\n"
    "  per domain: a replay that finds another one (pom/source, within --claim-ms) refuses to\n"
    "  start and names it (exit 5). A lossless replay waits for the memory owner first, and\n"
    "  publishes a frame again (same id and stamp) when its ack is --resend-after S late.\n"
    "  Every frame is decoded before the first one is published (at most --preload-limit-mb,\n"
    "  default 4096, of decoded images: use --max-frames or pom_record --import beyond it).\n"
    "  --depth: 16UC1 with the dataset's depth scale (default, as the sensor gives it) or\n"
    "  32FC1 metres (twice the bytes).\n"
    "\n";

//! The first `n` frames of `ds`, decoded (depth as raw 16-bit values at `depth_scale` when it
//! is > 0, which halves what is held and sent). A frame that does not load is logged and left
//! out, as the publishing loop did before. Throws InputError when the decoded frames would
//! need more than `limit_bytes`.
std::vector<FrameInput> preload(const Dataset& ds, std::size_t n, double depth_scale,
                                double limit_bytes) {
  const Intrinsics& K = ds.intrinsics();
  const double per_frame = double(K.width) * K.height * (3 + (depth_scale > 0 ? 2 : 4));
  if (per_frame * double(n) > limit_bytes) {
    throw InputError(ds.dir() + ": " + std::to_string(n) + " decoded frames need " +
                     std::to_string(long(per_frame * double(n) / 1048576)) +
                     " MiB, more than --preload-limit-mb " +
                     std::to_string(long(limit_bytes / 1048576)) +
                     ": publish fewer (--max-frames) or import the folder as a recording "
                     "(pom_record --import), which needs no decoding");
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<FrameInput> frames;
  frames.reserve(n);
  for (std::size_t i = 0; i < n && !stop_requested(); ++i) {
    try {
      FrameInput f = ds.load(i);
      if (depth_scale > 0) f.depth = depth_to_raw(f.depth, depth_scale);
      // write_frame publishes the pixels in place: each image must be one block.
      if (!f.rgb.isContinuous()) f.rgb = f.rgb.clone();
      if (!f.depth.isContinuous()) f.depth = f.depth.clone();
      frames.push_back(std::move(f));
    } catch (const InputError& e) {
      log("replay", std::string("skipping frame: ") + e.what());
    }
  }
  char line[160];
  std::snprintf(line, sizeof line, "%zu frames decoded in %.2f s (%.0f MiB)", frames.size(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                per_frame * double(frames.size()) / 1048576);
  log("replay", line);
  return frames;
}

//! Publishes preloaded frame `f` without copying its pixels into the message: the image
//! sequences point at the decoded images while dds_write serializes them, and are detached
//! before the message is freed (one full-frame copy less per publication).
void write_frame(const Writer<pom_msgs_Frame>& w, const FrameInput& f, double depth_scale) {
  FrameInput header = f;
  header.rgb = cv::Mat();
  header.depth = cv::Mat();
  Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
  to_msg(header, *m, 0);  // everything but the pixels
  const auto borrow = [](const cv::Mat& mat, const char* enc, pom_msgs_Image& im) {
    dds_free(im.encoding);
    im.encoding = dup(enc);
    im.width = std::uint32_t(mat.cols);
    im.height = std::uint32_t(mat.rows);
    im.step = std::uint32_t(mat.cols * mat.elemSize());
    im.data._buffer = const_cast<std::uint8_t*>(mat.ptr<std::uint8_t>());
    im.data._length = im.data._maximum = std::uint32_t(mat.total() * mat.elemSize());
    im.data._release = false;
  };
  if (!f.rgb.empty()) borrow(f.rgb, "bgr8", m->rgb);
  borrow(f.depth, depth_scale > 0 ? "16UC1" : "32FC1", m->depth);
  m->depth.depth_scale = depth_scale > 0 ? depth_scale : 0;
  struct Detach {  // the pixels are the preloaded frame's, not the message's
    pom_msgs_Frame& m;
    ~Detach() {
      for (pom_msgs_Image* im : {&m.rgb, &m.depth}) {
        im->data._buffer = nullptr;
        im->data._length = im->data._maximum = 0;
      }
    }
  } detach{*m};
  w.write(*m);
}

}  // namespace

int main(int argc, char** argv) {
  // Without --dataset the argument is a recording (pom_record's LCM event log).
  const bool dataset_mode = std::any_of(argv + 1, argv + argc, [](const char* a) {
    return std::string(a) == "--dataset" || std::string(a).rfind("--dataset=", 0) == 0;
  });
  if (!dataset_mode) return replay_recording(argc, argv);
  NodeOptions args;
  args.name = "replay";
  std::string dataset, report_path, pace = "relations";
  double rate = 0, timeout_s = 30, resend_after_s = 2;
  long window = 1, max_frames = -1;
  bool loop = false, restamp = false;
  int readers_arg = 3, claim_ms = 1000;
  std::string depth_encoding = "16UC1";
  double preload_limit_mb = 4096;
  options::OptionSet set("pom_replay", kUsage);
  declare_common(set, args);
  set.add_cli_only("dataset", dataset, "the dataset folder")->required();
  set.add_cli_only("rate", rate, "publish at HZ without waiting (0: lossless)")
      ->check(CLI::NonNegativeNumber);
  set.app().add_flag_callback(
      "--lossless", [&rate] { rate = 0; }, "wait for each frame's ack");
  set.add_cli_only("pace_on", pace, "the role whose acks pace a lossless replay")
      ->check(CLI::IsMember({"reid", "relations"}));
  set.add_cli_only("window", window, "frames in flight in a lossless replay")
      ->check(CLI::PositiveNumber);
  set.add_cli_only("max_frames", max_frames, "publish at most N frames (-1: all)");
  set.add_flag("loop", loop, "start over at the end");
  set.add_flag("restamp", restamp, "stamp frames with the wall clock at publication");
  set.add_cli_only("report", report_path, "write the figures as JSON to FILE");
  set.add_cli_only("timeout", timeout_s, "seconds to wait for readers and for an ack")
      ->check(CLI::PositiveNumber);
  set.add("readers", readers_arg, "readers of pom/frame to wait for before the first frame")
      ->check(CLI::NonNegativeNumber);
  set.add_cli_only("resend_after", resend_after_s,
                   "lossless: publish a frame again when its ack is S late (0: never)")
      ->check(CLI::NonNegativeNumber);
  set.add_cli_only("claim_ms", claim_ms,
                   "listen this long (ms) on pom/source for another replay of the domain")
      ->check(CLI::Range(0, 60000));
  set.add_cli_only("depth", depth_encoding, "depth encoding on pom/frame: 16UC1 or 32FC1")
      ->check(CLI::IsMember({"16UC1", "32FC1"}));
  set.add_cli_only("preload_limit_mb", preload_limit_mb,
                   "refuse a dataset whose decoded frames need more than MB")
      ->check(CLI::PositiveNumber);
  if (const auto code = set.parse(argc, argv)) return *code;
  use_dds_config(args);
  install_stop_handlers();
  try {
    use_security(args);
    const Dataset ds = Dataset::open(dataset);
    const std::size_t wanted =
        max_frames >= 0 ? std::min<std::size_t>(ds.size(), std::size_t(max_frames)) : ds.size();
    const double depth_scale = depth_encoding == "16UC1" ? ds.depth_scale() : 0.0;
    const std::vector<FrameInput> decoded =
        preload(ds, wanted, depth_scale, preload_limit_mb * 1024 * 1024);
    const std::size_t n = decoded.size();
    Participant p(args.domain);
    const bool lossless = rate == 0;
    Topic t_frame = make_topic(p, topics::kFrame, !lossless);
    Writer<pom_msgs_Frame> frames(p, t_frame);
    // One replay per domain: announce this one now, listen while the readers match.
    const std::unique_ptr<Claimant> source = claim_source(p, dataset);
    PaceAcks acks(p, pace == "reid" ? Role::kReid : Role::kRelations);
    WaitSet ws(p);
    ws.attach(acks.reader());
    // Wait for the pipeline's readers of pom/frame (detector or lifting, and reid).
    const int readers = readers_arg;
    if (!frames.wait_for_readers(readers, std::chrono::seconds(int(timeout_s)))) {
      log("replay", "only " + std::to_string(frames.matched()) + " of " + std::to_string(readers) +
                        " readers of pom/frame after " + std::to_string(timeout_s) +
                        " s; going on");
    }
    source->settle(std::chrono::milliseconds(claim_ms));
    source->serve();
    // Lossless: the owner's acks must reach this replay before the first frame (an ack written
    // before its writer matched this reader is lost; with DDS Security matching takes longer).
    if (lossless) acks.wait_for_owner(std::chrono::duration<double>(timeout_s));
    std::map<FrameId, std::int64_t> sent_at;  // frame -> publication time (ns)
    struct InFlight {
      std::size_t index;  //!< in `decoded`
      StampNs stamp;      //!< as published (a resend keeps it: same update ids downstream)
      std::chrono::steady_clock::time_point last_sent;
    };
    std::map<FrameId, InFlight> in_flight;  // lossless: what a resend needs
    std::size_t resent = 0;
    const auto resend_overdue = [&]() {
      if (resend_after_s <= 0) return;
      const auto now = std::chrono::steady_clock::now();
      for (auto& [id, f] : in_flight) {
        if (!sent_at.count(id) || now - f.last_sent < std::chrono::duration<double>(resend_after_s))
          continue;
        FrameInput again = decoded[f.index];  // shares the images
        again.frame_id = id;
        again.stamp = f.stamp;
        write_frame(frames, again, depth_scale);
        f.last_sent = now;
        ++resent;
        log("replay", "frame " + std::to_string(id) + " not acked after " +
                          std::to_string(resend_after_s) + " s: publishing it again");
      }
    };
    std::vector<double> latency_ms;
    std::size_t acked = 0, published = 0;
    FrameId next = 0;
    std::uint64_t final_version = 0;
    log("replay", "publishing " + std::to_string(n) + " frames" +
                      (lossless ? " (lossless)" : " at " + std::to_string(rate) + " Hz"));
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = process_cpu_seconds();
    auto last_progress = std::chrono::steady_clock::now();
    auto drain = [&]() {
      acks.take([&](const Ack& a) {
        const auto it = sent_at.find(a.frame_id);
        if (it == sent_at.end()) return;
        latency_ms.push_back(double(now_ns() - (restamp ? a.stamp : it->second)) / 1e6);
        sent_at.erase(it);
        in_flight.erase(a.frame_id);
        ++acked;
        final_version = std::max(final_version, a.version);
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
          resend_overdue();
          if (std::chrono::steady_clock::now() - last_progress >
              std::chrono::duration<double>(timeout_s)) {
            throw std::runtime_error("no ack for " + std::to_string(timeout_s) + " s (frame " +
                                     std::to_string(sent_at.begin()->first) + ")");
          }
        }
      } else {
        // Acks are taken as they come (their latency is not rounded up to the next tick).
        for (auto now = std::chrono::steady_clock::now(); !stop_requested() && now < next_time;
             now = std::chrono::steady_clock::now()) {
          const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(next_time - now);
          if (left.count() > 0) {
            ws.wait(left);
          } else {
            std::this_thread::sleep_until(next_time);
          }
          drain();
        }
        drain();  // also when behind the rate (no wait at all)
        next_time += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      }
      FrameInput f = decoded[std::size_t(next)];  // a header: the images are shared
      f.frame_id = FrameId(round * n) + f.frame_id;
      const std::int64_t t = now_ns();
      if (restamp) f.stamp = t;
      sent_at[f.frame_id] = t;
      if (lossless)
        in_flight[f.frame_id] = {std::size_t(next), f.stamp, std::chrono::steady_clock::now()};
      write_frame(frames, f, depth_scale);
      ++published;
      last_progress = std::chrono::steady_clock::now();
      ++next;
    }
    // The last acks.
    while (!stop_requested() && !sent_at.empty() &&
           std::chrono::steady_clock::now() - last_progress <
               std::chrono::duration<double>(lossless ? timeout_s : 2.0)) {
      ws.wait(std::chrono::milliseconds(100));
      drain();
      if (lossless) resend_overdue();
    }
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double cpu_s = process_cpu_seconds() - cpu_start;
    char line[512];
    std::snprintf(
        line, sizeof line,
        "replay: %zu frames published, %zu acked (%zu rejected) in %.2f s: %.1f acked frames/s; "
        "latency to %s ack p50 %.1f ms, p99 %.1f ms; memory version %llu",
        published, acked, acks.rejected(), secs, double(acked) / secs, pace.c_str(),
        percentile(latency_ms, 0.5), percentile(latency_ms, 0.99),
        static_cast<unsigned long long>(final_version));
    std::cout << line << std::endl;
    if (!report_path.empty()) {
      std::ofstream r(report_path);
      r << "{\"published\": " << published << ", \"acked\": " << acked
        << ", \"rejected\": " << acks.rejected() << ", \"seconds\": " << secs
        << ", \"resent\": " << resent << ", \"fps\": " << double(acked) / secs
        << ", \"latency_p50_ms\": " << percentile(latency_ms, 0.5)
        << ", \"latency_p99_ms\": " << percentile(latency_ms, 0.99)
        << ", \"memory_version\": " << final_version << ", \"cpu_s\": " << cpu_s << "}\n";
    }
    return (lossless && acked < published) ? 3 : 0;
  } catch (const ClaimRefused& e) {
    log("replay", std::string("refused: ") + e.what());
    return kReplayRefused;
  } catch (const std::exception& e) {
    log("replay", std::string("fatal: ") + e.what());
    return 1;
  }
}
