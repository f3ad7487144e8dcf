// bench_late_joiner: how long a process that joins a running graph takes to hold the whole
// memory. It joins domain D, follows the memory owner there (pom/owner) and reads the keyed,
// transient-local pom/object until it holds N live objects; prints the seconds from joining
// (participant made) to the owner's claim, and to the N-th object, as JSON.
//   bench_late_joiner --domain D --objects N [--timeout S]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>

#include "dds.hpp"
#include "node.hpp"
#include "pipeline.hpp"
#include "runner.hpp"

int main(int argc, char** argv) {
  int domain = -1;
  long objects = -1;
  double timeout_s = 60;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--domain") {
      domain = std::atoi(argv[i + 1]);
    } else if (a == "--objects") {
      objects = std::atol(argv[i + 1]);
    } else if (a == "--timeout") {
      timeout_s = std::atof(argv[i + 1]);
    }
  }
  if (domain < 0 || objects < 0) {
    std::fprintf(stderr, "usage: bench_late_joiner --domain D --objects N [--timeout S]\n");
    return 2;
  }
  using Clock = std::chrono::steady_clock;
  try {
    pom::node::NodeOptions o;
    o.name = "late_joiner";
    o.domain = domain;
    o.security = "off";
    pom::node::use_security(o);
    const auto t0 = Clock::now();
    pom::node::NodeContext ctx(o);
    pom::node::MemoryView view(ctx);
    double owner_s = -1;
    const auto end = t0 + std::chrono::duration<double>(timeout_s);
    while (long(view.memory().size()) < objects && Clock::now() < end) {
      ctx.waitset().wait(std::chrono::milliseconds(50));
      view.poll();
      if (owner_s < 0 && ctx.owners().roster().followed()) {
        owner_s = std::chrono::duration<double>(Clock::now() - t0).count();
      }
    }
    const double all_s = std::chrono::duration<double>(Clock::now() - t0).count();
    std::printf("{\"objects\": %zu, \"wanted\": %ld, \"owner_s\": %.3f, \"all_s\": %.3f}\n",
                view.memory().size(), objects, owner_s, all_s);
    return long(view.memory().size()) >= objects ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_late_joiner: %s\n", e.what());
    return 1;
  }
}
