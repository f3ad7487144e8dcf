#pragma once
// pom_monitor: prints the Health heartbeat of every node on a domain (pom/health), one line
// per node per second: processed, dropped, rejected, skipped, latency percentiles, inputs
// queued, memory version; and the claims of the domain (pom/owner, pom/source) whenever they
// change, with the owner the nodes follow.
//   pom_monitor [--domain N] [--duration S]

#include <cstdio>

#include "convert.hpp"
#include "runner.hpp"

namespace pom::node {

class Monitor : public Node {
 public:
  struct Options {
    double duration_s = 0;  //!< 0: until stopped
  };
  static void declare(options::OptionSet& set, Options& o) {
    set.add_cli_only("duration", o.duration_s, "stop after this many seconds (0: never)")
        ->check(CLI::NonNegativeNumber);
  }

  Monitor(NodeContext& ctx, const Options& o)
      : health_(ctx.reader<pom_msgs_Health>(topics::kHealth)),
        owners_(ctx.owners()),
        sources_(ctx.participant(), topics::kSource),
        end_(std::chrono::steady_clock::now() +
             std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                 std::chrono::duration<double>(o.duration_s))),
        forever_(o.duration_s <= 0) {}

  std::chrono::milliseconds period() const override { return std::chrono::milliseconds(100); }

  void spin_once() override {
    if (owners_.poll()) print_claims("owner", owners_.roster());
    if (sources_.poll()) print_claims("source", sources_.roster());
    health_.take([](const pom_msgs_Health& h, const dds_sample_info_t&) { print(h); });
    if (!forever_ && std::chrono::steady_clock::now() >= end_) request_stop();
  }

 private:
  static void print(const pom_msgs_Health& h) {
    std::printf(
        "%-13s pid %-7d processed %-7llu dropped %-5llu rejected %-5llu skipped %-5llu latency "
        "p50 %6.2f p90 %6.2f p99 %6.2f max %7.2f ms  queued %u  version %llu%s%s\n",
        str(h.node).c_str(), h.pid, (unsigned long long)h.processed, (unsigned long long)h.dropped,
        (unsigned long long)h.rejected, (unsigned long long)h.skipped, h.latency.p50_ms,
        h.latency.p90_ms, h.latency.p99_ms, h.latency.max_ms, h.queued,
        (unsigned long long)h.memory_version, h.last_error && *h.last_error ? "  last error: " : "",
        str(h.last_error).c_str());
    std::fflush(stdout);
  }

  //! One line per claim alive; a warning when two claim the same topic.
  static void print_claims(const char* what, const ClaimRoster& roster) {
    const ClaimInfo* followed = roster.followed();
    for (const auto& [token, c] : roster.alive()) {
      std::printf("%-13s %s%s\n", what, describe(c).c_str(),
                  followed && followed->token == token ? "  (followed)" : "");
    }
    if (roster.alive().size() > 1) {
      std::printf("%-13s warning: %zu claims of pom/%s on this domain\n", what,
                  roster.alive().size(), what);
    }
    if (roster.alive().empty()) std::printf("%-13s none alive\n", what);
    std::fflush(stdout);
  }

  Reader<pom_msgs_Health> health_;
  ClaimWatcher& owners_;
  ClaimWatcher sources_;
  std::chrono::steady_clock::time_point end_;
  bool forever_;
};

}  // namespace pom::node
