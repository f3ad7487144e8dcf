// pom_monitor: prints the Health heartbeat of every node on a domain (pom/health), one line
// per node per second: processed, dropped, rejected, latency percentiles, memory version.
//   pom_monitor [--domain N] [--duration S]

#include <cstdio>
#include <iostream>
#include <thread>

#include "convert.hpp"
#include "node.hpp"

using namespace pom::node;

int main(int argc, char** argv) {
  const char* usage = "usage: pom_monitor [--domain N] [--duration S]\n";
  NodeArgs args = parse_args(argc, argv, "monitor", usage);
  double duration = 0;
  for (std::size_t i = 0; i < args.rest.size(); ++i) {
    if (args.rest[i] == "--duration" && i + 1 < args.rest.size()) {
      duration = std::stod(args.rest[++i]);
    } else {
      std::cerr << "pom_monitor: unknown argument " << args.rest[i] << "\n" << usage;
      return 2;
    }
  }
  install_stop_handlers();
  try {
    Participant p(args.domain);
    Topic t(p, &pom_msgs_Health_desc, topics::kHealth, QosProfile::kHealth);
    Reader<pom_msgs_Health> r(p, t);
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration);
    while (!stop_requested() && (duration <= 0 || std::chrono::steady_clock::now() < end)) {
      r.take([](const pom_msgs_Health& h, const dds_sample_info_t&) {
        std::printf("%-13s pid %-7d processed %-7llu dropped %-5llu rejected %-5llu latency p50 %6.2f p90 %6.2f p99 %6.2f max %7.2f ms  version %llu%s%s\n",
                    str(h.node).c_str(), h.pid, (unsigned long long)h.processed,
                    (unsigned long long)h.dropped, (unsigned long long)h.rejected, h.latency.p50_ms,
                    h.latency.p90_ms, h.latency.p99_ms, h.latency.max_ms,
                    (unsigned long long)h.memory_version, h.last_error && *h.last_error ? "  last error: " : "",
                    str(h.last_error).c_str());
        std::fflush(stdout);
      });
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  } catch (const std::exception& e) {
    std::cerr << "pom_monitor: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
