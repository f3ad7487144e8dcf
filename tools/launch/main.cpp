// pom_launch: starts a node graph from a launch description (config/graph*.yaml) as separate
// processes, shows their status, restarts the nodes that crash when the description says so,
// and stops them all on SIGINT / SIGTERM (launch_scripts/launch.sh and stop.sh wrap it).
//
//   pom_launch CONFIG [--run-dir DIR] [--domain N] [--set NAME=VALUE]... [--bin-dir DIR]
//
// The run dir holds launch.pid (this process), pids/<node>.pid, logs/<node>.log (each node's
// stdout and stderr, appended) and status (the table printed on every change). The keys of a
// description are in launch_file.hpp; executables are looked for in --bin-dir (default: the
// folder of pom_launch), then in PATH. Exit codes: 0 stopped, 1 a bad description or a node
// given up, 2 bad arguments.

#include <unistd.h>

#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "launch_file.hpp"
#include "pom/options/install_paths.hpp"
#include "pom/options/option_set.hpp"
#include "supervisor.hpp"

namespace fs = std::filesystem;
using namespace pom::launch;

namespace {

// The command line; nullopt: run, else the exit code (0 after --help, 2 after a bad argument).
std::optional<int> parse(int argc, char** argv, std::string& config, Overrides& o) {
  pom::options::OptionSet opts(
      "pom_launch",
      "Starts the node graph of a launch description (config/graph.yaml) as separate\n"
      "processes, restarts crashed nodes the description marks restart: true, stops them all\n"
      "on SIGINT/SIGTERM (launch_scripts/stop.sh). Run dir: launch.pid, pids/, logs/, status.");
  std::string run_dir;
  int domain = 0;
  std::vector<std::string> sets;
  o.bin_dir = pom::options::executable_dir();
  opts.add_positional("CONFIG", config, "the launch description (YAML)")->type_name("FILE");
  opts.add_cli_only("run_dir", run_dir, "run dir (default: the description's run_dir)")
      ->type_name("DIR");
  opts.add_cli_only("domain", domain, "DDS domain, 0..232 (default: the description's domain)")
      ->type_name("N")
      ->default_str("");
  opts.add_cli_only("set", sets, "overrides the variable NAME (repeatable)")
      ->type_name("NAME=VALUE")
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  opts.add_cli_only("bin_dir", o.bin_dir, "where the node executables are looked for first")
      ->type_name("DIR");
  opts.plain_messages([](const std::string& arg) { return "unknown argument " + arg; });
  opts.check([&] {
    using pom::options::OptionError;
    if (opts.given("run_dir")) o.run_dir = run_dir;
    if (opts.given("domain")) o.domain = domain;
    for (const std::string& kv : sets) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) {
        throw OptionError("--set needs NAME=VALUE, got '" + kv + "'");
      }
      o.vars[kv.substr(0, eq)] = kv.substr(eq + 1);
    }
    if (config.empty()) throw OptionError("a launch description (CONFIG) is required");
  });
  return opts.parse(argc, argv);
}

}  // namespace

int main(int argc, char** argv) {
  std::string config;
  Overrides o;
  if (const std::optional<int> code = parse(argc, argv, config, o)) return *code;
  install_stop_signals();
  try {
    const LaunchSpec spec = load_launch_file(config, o);
    fs::create_directories(spec.run_dir);
    const fs::path pid_path = fs::path(spec.run_dir) / "launch.pid";
    {
      std::ifstream in(pid_path);
      pid_t other = 0;
      if (in >> other && other != ::getpid() && launcher_alive(other)) {
        std::cerr << "pom_launch: a launcher already runs in " << spec.run_dir << " (pid " << other
                  << "); stop it with launch_scripts/stop.sh " << spec.run_dir << "\n";
        return 1;
      }
    }
    std::ofstream(pid_path) << ::getpid() << "\n";
    say("launching " + std::to_string(spec.nodes.size()) + " nodes of " + config + " on domain " +
        std::to_string(spec.domain) + ", run dir " + spec.run_dir);
    Supervisor sup(spec);
    int rc = 0;
    try {
      sup.start_all();
      rc = sup.run();
    } catch (...) {
      request_stop();
      sup.run();  // stops what was started
      throw;
    }
    std::error_code ec;
    fs::remove(pid_path, ec);
    say("stopped");
    return rc;
  } catch (const std::exception& e) {
    std::cerr << "pom_launch: " << e.what() << std::endl;
    return 1;
  }
}
