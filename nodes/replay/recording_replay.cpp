#include "recording_replay.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include "convert.hpp"
#include "pacing.hpp"
#include "pom/memory/errors.hpp"
#include "raw_dds.hpp"
#include "recording.hpp"
#include "topic_registry.hpp"

namespace pom::node {
namespace {

using Clock = std::chrono::steady_clock;

struct Options {
  std::string file, report_path, pace = "relations", topic_filter;
  double rate = 0;  //!< 0: lossless
  double timeout_s = 30, resend_after_s = 2;
  long window = 1;
  int readers = -1;     //!< -1: 3 on pom/frame, 0 elsewhere
  long laps = 1;        //!< times through the file; 0 (--loop): until stopped
  int claim_ms = 1000;  //!< listen this long on pom/source for another replay
  bool check_only = false;
  double stats_every_s = 0;  //!< print the latency of the last S seconds every S (0: never)
};

//! Declares the recording replay's options on `set` (kRecordingReplayUsage explains them).
void declare(options::OptionSet& set, Options& o) {
  set.add_positional("file", o.file, "the recording (pom_record's LCM event log)")->required();
  set.add_cli_only("rate", o.rate, "recorded pace scaled by R (0: lossless)")
      ->check(CLI::NonNegativeNumber);
  set.app().add_flag_callback(
      "--lossless", [&o] { o.rate = 0; }, "as fast as acked (default)");
  set.app().add_flag_callback(
      "--loop", [&o] { o.laps = 0; }, "start over at the end, until stopped");
  set.add_cli_only("laps", o.laps, "times through the file (0: until stopped, as --loop)")
      ->check(CLI::NonNegativeNumber);
  set.add_cli_only("claim_ms", o.claim_ms,
                   "listen this long (ms) on pom/source for another replay of the domain")
      ->check(CLI::Range(0, 60000));
  set.add_cli_only("topics", o.topic_filter, "publish only these topics of the file");
  set.add_cli_only("pace_on", o.pace, "the role whose acks pace a lossless replay")
      ->check(CLI::IsMember({"reid", "relations"}));
  set.add_cli_only("window", o.window, "frames in flight in a lossless replay")
      ->check(CLI::PositiveNumber);
  set.add_cli_only("readers", o.readers, "matched readers to wait for on every topic");
  set.add_cli_only("timeout", o.timeout_s, "seconds to wait for readers and for an ack")
      ->check(CLI::PositiveNumber);
  set.add_cli_only("resend_after", o.resend_after_s,
                   "republish an unacked frame after S (0: never)")
      ->check(CLI::NonNegativeNumber);
  set.add_cli_only("report", o.report_path, "write the figures as JSON to FILE");
  set.add_flag("check", o.check_only, "read and validate the file, publish nothing");
  set.add_cli_only("stats_every", o.stats_every_s,
                   "every S seconds, print the acks and latency of the last S seconds (0: never)")
      ->check(CLI::NonNegativeNumber);
  set.check([&o] {
    if (!o.topic_filter.empty()) {
      try {
        parse_topic_list(o.topic_filter);
      } catch (const std::exception& e) {
        throw options::OptionError(std::string("--topics: ") + e.what());
      }
    }
  });
}

std::string where(const RecordingReader& rec, const RecordedEvent& e) {
  return rec.path() + ": event " + std::to_string(e.event) + " at byte " +
         std::to_string(e.offset) + " (" + e.topic->name + ")";
}

//! What a version 1 file cannot tell.
void warn_unchecked(const RecordingReader& rec) {
  if (rec.has_checksums()) return;
  log("replay", rec.path() + ": recording format version " + std::to_string(rec.version()) +
                    " has no per-sample checksums: a flipped byte that keeps the CDR valid goes "
                    "unnoticed (record or import it again for version " +
                    std::to_string(kRecordingVersion) + ")");
}

//! Claims are never replayed: a recorded pom/owner or pom/source announcement would speak for
//! a process that is not there.
bool is_claim(const TopicInfo& t) {
  return std::string(t.name) == topics::kOwner || std::string(t.name) == topics::kSource;
}

//! --check: every event read, its checksum checked and its bytes deserialized; nothing is
//! published. Every sample that fails its checksum is named; exit 4 when any does.
int check(RecordingReader& rec, const std::function<RawWriter&(const TopicInfo&)>& codec) {
  std::map<std::string, std::int64_t> counts;
  std::int64_t first = -1, last = -1, n = 0, bytes = 0, damaged = 0;
  warn_unchecked(rec);
  RecordedEvent e;
  while (rec.next(e)) {
    if (!e.intact()) {
      ++damaged;
      std::cout << "  " << where(rec, e) << ": " << e.damage << "\n";
      continue;
    }
    if (!codec(*e.topic).valid(e.bytes.data(), e.bytes.size(), e.dispose)) {
      throw RecordingError(where(rec, e) + ": the " + std::to_string(e.bytes.size()) +
                           " bytes are not a valid " + (e.dispose ? "key of " : "") +
                           e.topic->type_name());
    }
    ++counts[e.topic->name];
    ++n;
    bytes += std::int64_t(e.bytes.size());
    if (first < 0) first = e.stamp_us;
    last = e.stamp_us;
  }
  std::cout << rec.path() << ": POM recording v" << rec.version() << " ("
            << rec.header().value("source", std::string("?")) << "), " << n << " samples, " << bytes
            << " bytes, " << (n ? double(last - first) / 1e6 : 0.0) << " s"
            << (rec.has_checksums() ? "" : ", no checksums (version 1)") << "\n";
  for (const auto& [t, k] : counts) std::cout << "  " << t << ": " << k << "\n";
  if (damaged > 0) {
    std::cout << "  " << damaged
              << (damaged == 1 ? " sample fails its checksum" : " samples fail their checksum")
              << " (named above): corrupt\n";
    return 4;
  }
  if (!rec.closed_cleanly()) {
    std::cout << "  not closed: no end event (truncated, or the recorder was killed)\n";
    return 4;
  }
  std::cout << "  closed cleanly, valid\n";
  return 0;
}

}  // namespace

int replay_recording(int argc, char** argv) {
  NodeOptions args;
  args.name = "replay";
  Options o;
  options::OptionSet set("pom_replay", kRecordingReplayUsage);
  declare_common(set, args);
  declare(set, o);
  if (const auto code = set.parse(argc, argv)) return *code;
  use_dds_config(args);
  install_stop_handlers();
  try {
    use_security(args);
    RecordingReader rec(o.file);
    Participant p(args.domain);
    std::vector<const TopicInfo*> wanted;
    if (!o.topic_filter.empty()) wanted = parse_topic_list(o.topic_filter);
    std::map<const TopicInfo*, std::unique_ptr<RawWriter>> writers;
    auto selected = [&](const TopicInfo& t) {
      if (is_claim(t)) return false;
      return wanted.empty() || std::find(wanted.begin(), wanted.end(), &t) != wanted.end();
    };
    auto writer = [&](const TopicInfo& t) -> RawWriter& {
      auto& w = writers[&t];
      if (!w) w = std::make_unique<RawWriter>(p, t);
      return *w;
    };
    // The topics the header lists get their writers now, so that readers can match them
    // before the first sample.
    if (rec.header().contains("topics") && rec.header()["topics"].is_array()) {
      for (const auto& t : rec.header()["topics"]) {
        const std::string name = t.value("topic", std::string());
        try {
          const TopicInfo& info = find_topic(name);
          if (selected(info)) writer(info);
        } catch (const InputError& e) {
          throw RecordingError(o.file + ": header: " + e.what());
        }
      }
    }
    if (o.check_only) return check(rec, writer);
    warn_unchecked(rec);

    // One replay per domain: announce this one now, listen while the readers match.
    const std::unique_ptr<Claimant> source = claim_source(p, o.file);
    const bool lossless = o.rate == 0;
    const TopicInfo& frame_topic = find_topic(topics::kFrame);
    PaceAcks acks(p, o.pace == "reid" ? Role::kReid : Role::kRelations);
    WaitSet ws(p);
    ws.attach(acks.reader());
    const auto timeout = std::chrono::duration<double>(o.timeout_s);

    for (auto& [t, w] : writers) {
      const int n = o.readers >= 0 ? o.readers : (t == &frame_topic ? 3 : 0);
      if (n > 0 && !w->wait_for_readers(n, std::chrono::milliseconds(long(o.timeout_s * 1000)))) {
        log("replay", std::string("only ") + std::to_string(w->matched()) + " of " +
                          std::to_string(n) + " readers of " + t->name + " after " +
                          std::to_string(o.timeout_s) + " s; going on");
      }
    }
    source->settle(std::chrono::milliseconds(o.claim_ms));
    source->serve();

    // Lossless pacing needs the owner's acks: wait for a memory owner to serve the domain
    // (an update sent before the owner is there is lost, and the pipeline would stall).
    if (lossless && writers.count(&frame_topic)) acks.wait_for_owner(timeout);

    // A frame in flight, by (frame id, stamp): a recording may reuse a frame id.
    using FrameKey = std::pair<FrameId, StampNs>;
    struct Outstanding {
      std::vector<std::uint8_t> bytes;  //!< kept for a resend
      Clock::time_point first_sent, last_sent;
    };
    std::map<FrameKey, Outstanding> outstanding;
    std::vector<double> latency_ms, window_ms;
    std::size_t published = 0, frames = 0, acked = 0, resent = 0, refused = 0;
    std::uint64_t final_version = 0;
    const auto start = Clock::now();
    auto window_start = Clock::now();
    std::size_t window_frames = 0;
    // --stats-every: one line per window, for a soak to watch latency drift.
    auto print_window = [&]() {
      if (o.stats_every_s <= 0) return;
      const auto now = Clock::now();
      const double span = std::chrono::duration<double>(now - window_start).count();
      if (span < o.stats_every_s) return;
      char w[256];
      std::snprintf(w, sizeof w,
                    "replay: stats: %.0f s: last %.1f s: %zu frames published, %zu acked, "
                    "latency p50 %.1f ms, p99 %.1f ms",
                    std::chrono::duration<double>(now - start).count(), span, window_frames,
                    window_ms.size(), percentile(window_ms, 0.5), percentile(window_ms, 0.99));
      std::cout << w << std::endl;
      window_ms.clear();
      window_frames = 0;
      window_start = now;
    };
    auto last_progress = Clock::now();
    auto drain = [&]() {
      acks.take([&](const Ack& a) {
        const auto it = outstanding.find({a.frame_id, a.stamp});
        if (it == outstanding.end()) return;
        latency_ms.push_back(
            std::chrono::duration<double, std::milli>(Clock::now() - it->second.first_sent)
                .count());
        if (o.stats_every_s > 0) window_ms.push_back(latency_ms.back());
        outstanding.erase(it);
        ++acked;
        final_version = std::max(final_version, a.version);
        last_progress = Clock::now();
      });
    };
    // Lossless: a frame that was not acknowledged in time is published again (a node that
    // restarted missed it); no progress at all for --timeout is an error.
    auto wait_for_acks = [&](std::size_t below) {
      while (!stop_requested() && outstanding.size() >= below && !outstanding.empty()) {
        ws.wait(std::chrono::milliseconds(50));
        drain();
        const auto now = Clock::now();
        if (o.resend_after_s > 0 && !outstanding.empty()) {
          auto& [key, f] = *outstanding.begin();
          if (now - f.last_sent > std::chrono::duration<double>(o.resend_after_s)) {
            log("replay", "frame " + std::to_string(key.first) + " not acknowledged after " +
                              std::to_string(o.resend_after_s) + " s: publishing it again");
            writer(frame_topic).write(f.bytes.data(), f.bytes.size(), false);
            f.last_sent = now;
            ++resent;
          }
        }
        if (now - last_progress > timeout) {
          throw std::runtime_error("no ack for " + std::to_string(o.timeout_s) + " s (frame " +
                                   std::to_string(outstanding.begin()->first.first) + ")");
        }
      }
    };

    // Recorded pace: event i goes out at round_start + (stamp_i - first stamp of the round) / R.
    Clock::time_point round_start = Clock::now();
    std::int64_t round_first = -1, round_last = -1, round_count = 0;
    long lap = 1;
    bool warned_unclosed = false;
    RecordedEvent e;
    while (!stop_requested()) {
      if (!rec.next(e)) {
        if (!rec.closed_cleanly() && !warned_unclosed) {
          log("replay", o.file +
                            " has no end event (truncated, or the recorder was killed): "
                            "its complete events were replayed");
          warned_unclosed = true;
        }
        if ((o.laps != 0 && lap >= o.laps) || round_count == 0) break;
        ++lap;
        const double span = double(round_last - round_first) / o.rate / 1e6;
        const double gap = round_count > 1 ? span / double(round_count - 1) : 0.0;
        if (!lossless) {
          round_start += std::chrono::duration_cast<Clock::duration>(
              std::chrono::duration<double>(span + gap));
        }
        round_first = -1;
        round_count = 0;
        rec.rewind();
        continue;
      }
      if (!selected(*e.topic)) continue;
      if (!e.intact()) {  // never published: the bytes are not what was recorded
        ++refused;
        log("replay", where(rec, e) + ": " + e.damage + ": not published");
        continue;
      }
      RawWriter& w = writer(*e.topic);
      const bool is_frame = e.topic == &frame_topic && !e.dispose;
      FrameKey key{-1, 0};
      if (is_frame) {
        Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
        if (!w.deserialize(e.bytes.data(), e.bytes.size(), &*m)) {
          throw RecordingError(where(rec, e) + ": the bytes are not a valid pom_msgs::Frame");
        }
        key = {m->frame_id, m->stamp_ns};
      }
      if (round_first < 0) {
        round_first = e.stamp_us;
        if (!lossless && round_count == 0 && published == 0) round_start = Clock::now();
      }
      round_last = e.stamp_us;
      ++round_count;
      if (lossless) {
        if (is_frame) wait_for_acks(std::size_t(o.window));
      } else {
        const auto due =
            round_start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                              double(e.stamp_us - round_first) / o.rate / 1e6));
        // Acks are taken while waiting (their latency is not rounded up to the next sample).
        while (!stop_requested() && Clock::now() < due) {
          const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
              std::min<Clock::duration>(due - Clock::now(), std::chrono::milliseconds(100)));
          if (left.count() > 0) {
            ws.wait(left);
          } else {
            std::this_thread::sleep_until(due);
          }
          drain();
          print_window();
        }
        drain();  // also when behind the recorded pace (no wait at all)
        print_window();
      }
      if (stop_requested()) break;
      try {
        w.write(e.bytes.data(), e.bytes.size(), e.dispose);
      } catch (const InputError& x) {
        throw RecordingError(where(rec, e) + ": " + x.what());
      }
      ++published;
      last_progress = Clock::now();
      if (is_frame) {
        ++frames;
        ++window_frames;
        Outstanding& out = outstanding[key];
        out.first_sent = out.last_sent = Clock::now();
        if (lossless) out.bytes = std::move(e.bytes);
      }
    }
    // The last acks (lossless), or at least delivery to the matched readers (recorded pace).
    if (lossless) {
      wait_for_acks(1);
    } else {
      for (auto& [t, w] : writers) w->wait_for_acks(std::chrono::seconds(10));
      const auto end = Clock::now() + std::chrono::seconds(2);
      while (!stop_requested() && acked > 0 && !outstanding.empty() && Clock::now() < end) {
        ws.wait(std::chrono::milliseconds(100));
        drain();
      }
    }
    const double secs = std::chrono::duration<double>(Clock::now() - start).count();
    char line[768];
    std::snprintf(line, sizeof line,
                  "replay: %s: %zu samples published (%zu frames, %zu resent, %ld lap%s), %zu "
                  "frames acked (%zu rejected) in %.2f s: %.1f acked frames/s; latency to %s ack "
                  "p50 %.1f ms, p99 %.1f ms; memory version %llu%s",
                  o.file.c_str(), published, frames, resent, lap, lap == 1 ? "" : "s", acked,
                  acks.rejected(), secs, double(acked) / secs, o.pace.c_str(),
                  percentile(latency_ms, 0.5), percentile(latency_ms, 0.99),
                  static_cast<unsigned long long>(final_version),
                  refused ? "; samples refused for a bad checksum: " : "");
    std::cout << line << (refused ? std::to_string(refused) : "") << std::endl;
    if (!o.report_path.empty()) {
      std::ofstream r(o.report_path);
      r << "{\"published\": " << published << ", \"frames\": " << frames
        << ", \"resent\": " << resent << ", \"laps\": " << lap << ", \"acked\": " << acked
        << ", \"rejected\": " << acks.rejected() << ", \"refused\": " << refused
        << ", \"seconds\": " << secs << ", \"fps\": " << double(acked) / secs
        << ", \"latency_p50_ms\": " << percentile(latency_ms, 0.5)
        << ", \"latency_p99_ms\": " << percentile(latency_ms, 0.99)
        << ", \"memory_version\": " << final_version << "}\n";
    }
    if (refused > 0) return 4;
    return (lossless && acked < frames) ? 3 : 0;
  } catch (const ClaimRefused& e) {
    log("replay", std::string("refused: ") + e.what());
    return kReplayRefused;
  } catch (const RecordingError& e) {
    log("replay", std::string("bad recording: ") + e.what());
    return 4;
  } catch (const std::exception& e) {
    log("replay", std::string("fatal: ") + e.what());
    return 1;
  }
}

}  // namespace pom::node
