#pragma once
// A launch description (config/graph*.yaml): the nodes pom_launch starts, their arguments and
// restart policy. Every key is checked (an unknown key, a value of the wrong type or out of its
// range, an undefined ${variable}, an executable that cannot be found are errors naming the file
// and the key).
//
//   name: lossless_graph            # informative
//   run_dir: /tmp/pom-run           # ${run_dir}; --run-dir overrides
//   domain: 0                       # ${domain}, 0..232; --domain overrides
//   vars: {db: "${run_dir}/memory.db"}   # more ${NAME}s, in order; --set NAME=VALUE overrides
//   common_args: [--domain, "${domain}"]  # appended to every node's arguments
//   restart_delay_s: 0.2            # crash -> restart, [0, 3600]
//   max_restarts: 5                 # within restart_window_s, else the node is given up;
//                                   # [0, 1e6]
//   restart_window_s: 30            # (0, 86400]
//   stop_timeout_s: 5               # SIGTERM, then SIGKILL after this; (0, 3600]
//   nodes:                          # at least one
//     - name: reid                  # [a-z0-9_]+, unique
//       executable: pom_reid        # found in the bin dir, else in PATH; a path with '/' is
//                                   # taken as is (relative: to the folder of the description)
//       args: [--mode, lossless]
//       restart: true               # true: after a crash (signal or non-zero exit);
//                                   # always: after any exit; false: never
//       start_delay_s: 0            # pause after starting it, before the next node; [0, 3600]
//       env: {KEY: value}
//       enabled: "${view}"          # true or false after substitution; false leaves the node
//                                   # out (an optional node: --set view=true starts it)
// Built-in variables: ${run_dir}, ${domain}, ${config_dir}, ${data_dir}, ${bin_dir}.

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace pom::launch {

enum class Restart { kNever, kOnCrash, kAlways };

struct NodeSpec {
  std::string name;
  std::string executable;  //!< resolved path
  std::vector<std::string> args;
  Restart restart = Restart::kOnCrash;
  double start_delay_s = 0;
  std::map<std::string, std::string> env;
};

struct LaunchSpec {
  std::string run_dir = "/tmp/pom-run";  //!< absolute after load_launch_file
  int domain = 0;
  double restart_delay_s = 0.2;
  int max_restarts = 5;
  double restart_window_s = 30;
  double stop_timeout_s = 5;
  std::vector<NodeSpec> nodes;
};

//! What the command line overrides.
struct Overrides {
  std::optional<std::string> run_dir;
  std::optional<int> domain;
  std::map<std::string, std::string> vars;  //!< --set NAME=VALUE
  std::string bin_dir;                      //!< where executables are looked for first
};

//! `in` with every ${NAME} replaced by vars[NAME]; throws pom::options::OptionError
//! ("unknown variable ${NAME}", "unterminated ${ in '...'").
std::string substitute(const std::string& in, const std::map<std::string, std::string>& vars);

//! The path of executable `exe`: a name is looked for in `bin_dir`, then in $PATH; a path with
//! a '/' is taken as is, relative to `config_dir`. Throws OptionError when it is not found.
std::string find_executable(const std::string& exe, const std::string& bin_dir,
                            const std::filesystem::path& config_dir);

//! Reads and checks the description at `path`; throws OptionError naming the file and the key.
LaunchSpec load_launch_file(const std::string& path, const Overrides& overrides);

}  // namespace pom::launch
