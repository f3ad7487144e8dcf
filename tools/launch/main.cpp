// pom_launch: starts a node graph from a launch description (config/graph*.yaml) as separate
// processes, shows their status, restarts the nodes that crash when the description says so,
// and stops them all on SIGINT / SIGTERM (launch_scripts/launch.sh and stop.sh wrap it).
//
//   pom_launch CONFIG [--run-dir DIR] [--domain N] [--set NAME=VALUE]... [--bin-dir DIR]
//
// The run dir holds launch.pid (this process), pids/<node>.pid, logs/<node>.log (each node's
// stdout and stderr, appended) and status (the table printed on every change).
//
// Launch description (unknown keys are an error):
//   run_dir: /tmp/pom-run           # ${run_dir}; --run-dir overrides
//   domain: 0                       # ${domain}; --domain overrides
//   vars: {db: "${run_dir}/memory.db"}   # more ${NAME}s; --set NAME=VALUE overrides
//   common_args: [--domain, "${domain}"]  # appended to every node's arguments
//   restart_delay_s: 0.2            # crash -> restart
//   max_restarts: 5                 # within restart_window_s, else the node is given up
//   restart_window_s: 30
//   stop_timeout_s: 5               # SIGTERM, then SIGKILL after this
//   nodes:
//     - name: reid                  # [a-z0-9_]+, unique
//       executable: pom_reid        # found in the build's nodes/*/ (or --bin-dir), else PATH;
//                                   # a path with '/' is taken as is (relative: to the config)
//       args: [--mode, lossless]
//       restart: true               # true: after a crash (signal or non-zero exit);
//                                   # always: after any exit; false: never
//       start_delay_s: 0            # pause after starting it, before the next node
//       env: {KEY: value}
// Built-in variables: ${run_dir}, ${domain}, ${config_dir}, ${data_dir}, ${bin_dir}.

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include "pom/options/install_paths.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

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
  std::string run_dir = "/tmp/pom-run";
  int domain = 0;
  double restart_delay_s = 0.2;
  int max_restarts = 5;
  double restart_window_s = 30;
  double stop_timeout_s = 5;
  std::vector<NodeSpec> nodes;
};

struct Overrides {
  std::optional<std::string> run_dir;
  std::optional<int> domain;
  std::map<std::string, std::string> vars;
  std::string bin_dir;
};

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

std::string now_text() {
  const auto t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char buf[32];
  std::strftime(buf, sizeof buf, "%H:%M:%S", std::localtime(&t));
  return buf;
}

void say(const std::string& s) { std::cout << "[launch " << now_text() << "] " << s << std::endl; }

// ------------------------------------------------------------------------------------------
// The description.

std::string substitute(const std::string& in, const std::map<std::string, std::string>& vars,
                       const std::string& where) {
  std::string out;
  for (std::size_t i = 0; i < in.size();) {
    if (in.compare(i, 2, "${") == 0) {
      const std::size_t end = in.find('}', i);
      if (end == std::string::npos) throw ConfigError(where + ": unterminated ${ in '" + in + "'");
      const std::string name = in.substr(i + 2, end - i - 2);
      const auto it = vars.find(name);
      if (it == vars.end()) throw ConfigError(where + ": unknown variable ${" + name + "}");
      out += it->second;
      i = end + 1;
    } else {
      out += in[i++];
    }
  }
  return out;
}

void check_keys(const YAML::Node& n, const std::set<std::string>& known, const std::string& where) {
  if (!n.IsMap()) throw ConfigError(where + ": must be a map");
  for (const auto& kv : n) {
    const std::string k = kv.first.as<std::string>();
    if (!known.count(k)) {
      std::string list;
      for (const auto& s : known) list += " " + s;
      throw ConfigError(where + ": unknown key '" + k + "' (known:" + list + ")");
    }
  }
}

template <typename T>
T get(const YAML::Node& n, const std::string& key, T fallback, const std::string& where) {
  if (!n[key]) return fallback;
  try {
    return n[key].as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError(where + "." + key + ": bad value '" + YAML::Dump(n[key]) + "'");
  }
}

std::string find_executable(const std::string& exe, const std::string& bin_dir,
                            const fs::path& config_dir) {
  auto runnable = [](const fs::path& p) {
    return ::access(p.c_str(), X_OK) == 0 && fs::is_regular_file(p);
  };
  if (exe.find('/') != std::string::npos) {
    const fs::path p = fs::path(exe).is_absolute() ? fs::path(exe) : config_dir / exe;
    if (runnable(p)) return fs::absolute(p).string();
    throw ConfigError("executable " + p.string() + " does not exist or is not executable");
  }
  std::error_code ec;
  if (!bin_dir.empty()) {
    if (runnable(fs::path(bin_dir) / exe)) return (fs::path(bin_dir) / exe).string();
    for (const auto& d : fs::directory_iterator(bin_dir, ec)) {
      if (d.is_directory() && runnable(d.path() / exe)) return (d.path() / exe).string();
    }
  }
  if (const char* path = std::getenv("PATH")) {
    std::stringstream ss(path);
    std::string dir;
    while (std::getline(ss, dir, ':')) {
      if (!dir.empty() && runnable(fs::path(dir) / exe)) return (fs::path(dir) / exe).string();
    }
  }
  throw ConfigError("executable '" + exe + "' not found in " +
                    (bin_dir.empty() ? "" : bin_dir + "/*/ or ") + "PATH");
}

LaunchSpec load(const std::string& path, const Overrides& o) {
  YAML::Node doc;
  try {
    doc = YAML::LoadFile(path);
  } catch (const std::exception& e) {
    throw ConfigError(path + ": " + e.what());
  }
  const std::string where = path;
  check_keys(doc,
             {"name", "run_dir", "domain", "vars", "common_args", "restart_delay_s", "max_restarts",
              "restart_window_s", "stop_timeout_s", "nodes"},
             where);
  LaunchSpec s;
  const fs::path config_dir = fs::absolute(path).parent_path();
  s.domain = o.domain ? *o.domain : get<int>(doc, "domain", 0, where);
  if (s.domain < 0 || s.domain > 232) throw ConfigError(where + ".domain: must be 0..232");
  std::map<std::string, std::string> vars = {{"domain", std::to_string(s.domain)},
                                             {"config_dir", config_dir.string()},
                                             {"data_dir", pom::options::data_dir()},
                                             {"bin_dir", o.bin_dir}};
  s.run_dir = o.run_dir ? *o.run_dir
                        : substitute(get<std::string>(doc, "run_dir", s.run_dir, where), vars,
                                     where + ".run_dir");
  s.run_dir = fs::absolute(s.run_dir).string();
  vars["run_dir"] = s.run_dir;
  if (doc["vars"]) {
    if (!doc["vars"].IsMap()) throw ConfigError(where + ".vars: must be a map");
    for (const auto& kv : doc["vars"]) {
      const std::string k = kv.first.as<std::string>();
      vars[k] = substitute(kv.second.as<std::string>(), vars, where + ".vars." + k);
    }
  }
  for (const auto& [k, v] : o.vars) vars[k] = v;
  s.restart_delay_s = get<double>(doc, "restart_delay_s", s.restart_delay_s, where);
  s.max_restarts = get<int>(doc, "max_restarts", s.max_restarts, where);
  s.restart_window_s = get<double>(doc, "restart_window_s", s.restart_window_s, where);
  s.stop_timeout_s = get<double>(doc, "stop_timeout_s", s.stop_timeout_s, where);
  if (s.restart_delay_s < 0 || s.max_restarts < 0 || s.restart_window_s <= 0 ||
      s.stop_timeout_s <= 0) {
    throw ConfigError(where +
                      ": restart_delay_s, max_restarts >= 0; restart_window_s, stop_timeout_s > 0");
  }
  std::vector<std::string> common;
  if (doc["common_args"]) {
    if (!doc["common_args"].IsSequence()) throw ConfigError(where + ".common_args: must be a list");
    for (const auto& a : doc["common_args"])
      common.push_back(substitute(a.as<std::string>(), vars, where + ".common_args"));
  }
  if (!doc["nodes"] || !doc["nodes"].IsSequence() || doc["nodes"].size() == 0) {
    throw ConfigError(where + ".nodes: a non-empty list of nodes is required");
  }
  std::set<std::string> names;
  for (std::size_t i = 0; i < doc["nodes"].size(); ++i) {
    const YAML::Node n = doc["nodes"][i];
    std::string w = where + ".nodes[" + std::to_string(i) + "]";
    check_keys(n, {"name", "executable", "args", "restart", "start_delay_s", "env"}, w);
    NodeSpec spec;
    spec.name = get<std::string>(n, "name", "", w);
    if (!std::regex_match(spec.name, std::regex("[a-z0-9_]+"))) {
      throw ConfigError(w + ".name: '" + spec.name + "' must be [a-z0-9_]+");
    }
    if (!names.insert(spec.name).second) throw ConfigError(w + ".name: '" + spec.name + "' twice");
    w = where + ".nodes." + spec.name;
    const std::string exe = get<std::string>(n, "executable", "", w);
    if (exe.empty()) throw ConfigError(w + ".executable: required");
    try {
      spec.executable = find_executable(exe, o.bin_dir, config_dir);
    } catch (const ConfigError& e) {
      throw ConfigError(w + ".executable: " + e.what());
    }
    if (n["args"]) {
      if (!n["args"].IsSequence()) throw ConfigError(w + ".args: must be a list");
      for (const auto& a : n["args"])
        spec.args.push_back(substitute(a.as<std::string>(), vars, w + ".args"));
    }
    spec.args.insert(spec.args.end(), common.begin(), common.end());
    const std::string r = get<std::string>(n, "restart", "true", w);
    if (r == "true")
      spec.restart = Restart::kOnCrash;
    else if (r == "false")
      spec.restart = Restart::kNever;
    else if (r == "always")
      spec.restart = Restart::kAlways;
    else
      throw ConfigError(w + ".restart: '" + r + "' is not true, false or always");
    spec.start_delay_s = get<double>(n, "start_delay_s", 0.0, w);
    if (n["env"]) {
      if (!n["env"].IsMap()) throw ConfigError(w + ".env: must be a map");
      for (const auto& kv : n["env"]) {
        spec.env[kv.first.as<std::string>()] =
            substitute(kv.second.as<std::string>(), vars, w + ".env");
      }
    }
    s.nodes.push_back(std::move(spec));
  }
  return s;
}

// ------------------------------------------------------------------------------------------
// The supervisor.

struct Node {
  NodeSpec spec;
  pid_t pid = 0;
  std::string state = "stopped";  //!< running, restarting, exited, crashed, failed, stopped
  std::string last_exit;          //!< "exit 1", "signal 9 (Killed)"
  int restarts = 0;
  std::deque<Clock::time_point> recent_restarts;
  Clock::time_point since = Clock::now();
  std::optional<Clock::time_point> restart_at;
};

class Supervisor {
 public:
  explicit Supervisor(LaunchSpec spec) : spec_(std::move(spec)) {
    for (const NodeSpec& n : spec_.nodes) nodes_.push_back(Node{n});
    fs::create_directories(fs::path(spec_.run_dir) / "logs");
    fs::create_directories(fs::path(spec_.run_dir) / "pids");
  }

  void start_all() {
    for (Node& n : nodes_) {
      if (g_stop) return;
      start(n);
      if (n.spec.start_delay_s > 0) sleep_for(n.spec.start_delay_s);
    }
    write_status(true);
  }

  //! Until SIGINT/SIGTERM or nothing is left to run. Returns the exit code.
  int run() {
    while (!g_stop) {
      bool changed = reap();
      const auto now = Clock::now();
      for (Node& n : nodes_) {
        if (n.restart_at && now >= *n.restart_at && !g_stop) {
          n.restart_at.reset();
          ++n.restarts;
          start(n);
          changed = true;
        }
      }
      if (changed) write_status(true);
      bool alive = false;
      for (const Node& n : nodes_) alive = alive || n.pid > 0 || n.restart_at;
      if (!alive) {
        say("no node left to run");
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    stop_all();
    bool failed = false;
    for (const Node& n : nodes_) failed = failed || n.state == "failed";
    return failed ? 1 : 0;
  }

 private:
  void sleep_for(double s) {
    const auto end = Clock::now() +
                     std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
    while (!g_stop && Clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }

  fs::path pid_file(const Node& n) const {
    return fs::path(spec_.run_dir) / "pids" / (n.spec.name + ".pid");
  }

  void start(Node& n) {
    const fs::path log = fs::path(spec_.run_dir) / "logs" / (n.spec.name + ".log");
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0)
      throw std::runtime_error("cannot open " + log.string() + ": " + std::strerror(errno));
    std::vector<std::string> argv_s = {n.spec.executable};
    argv_s.insert(argv_s.end(), n.spec.args.begin(), n.spec.args.end());
    std::vector<char*> argv;
    for (std::string& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    {
      std::string cmd;
      for (const std::string& a : argv_s) cmd += (cmd.empty() ? "" : " ") + a;
      const std::string head = "=== " + now_text() + " start: " + cmd + "\n";
      if (::write(fd, head.data(), head.size()) < 0) {
      }
    }
    const pid_t parent = ::getpid();
    const pid_t pid = ::fork();
    if (pid < 0) {
      ::close(fd);
      throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
    }
    if (pid == 0) {
      // The child: own process group (a terminal's Ctrl-C reaches the launcher, which stops the
      // nodes in order), killed if the launcher dies, output to its log.
      ::setpgid(0, 0);
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != parent) ::_exit(127);
      signal(SIGINT, SIG_DFL);
      signal(SIGTERM, SIG_DFL);
      ::dup2(fd, STDOUT_FILENO);
      ::dup2(fd, STDERR_FILENO);
      const int devnull = ::open("/dev/null", O_RDONLY);
      if (devnull >= 0) ::dup2(devnull, STDIN_FILENO);
      for (const auto& [k, v] : n.spec.env) ::setenv(k.c_str(), v.c_str(), 1);
      ::execv(argv[0], argv.data());
      std::fprintf(stderr, "pom_launch: exec %s: %s\n", argv[0], std::strerror(errno));
      ::_exit(127);
    }
    ::close(fd);
    n.pid = pid;
    n.state = "running";
    n.since = Clock::now();
    std::ofstream(pid_file(n)) << pid << "\n";
    say(n.spec.name + ": started, pid " + std::to_string(pid) +
        (n.restarts ? " (restart " + std::to_string(n.restarts) + ")" : ""));
  }

  bool reap() {
    bool changed = false;
    for (;;) {
      int status = 0;
      const pid_t pid = ::waitpid(-1, &status, WNOHANG);
      if (pid <= 0) break;
      for (Node& n : nodes_) {
        if (n.pid != pid) continue;
        changed = true;
        n.pid = 0;
        std::error_code ec;
        fs::remove(pid_file(n), ec);
        const double lived = std::chrono::duration<double>(Clock::now() - n.since).count();
        const bool crashed = WIFSIGNALED(status) || (WIFEXITED(status) && WEXITSTATUS(status) != 0);
        n.last_exit = WIFSIGNALED(status) ? "signal " + std::to_string(WTERMSIG(status)) + " (" +
                                                strsignal(WTERMSIG(status)) + ")"
                                          : "exit " + std::to_string(WEXITSTATUS(status));
        n.state = crashed ? "crashed" : "exited";
        n.since = Clock::now();
        char line[256];
        std::snprintf(line, sizeof line, "%s: pid %d ended (%s) after %.1f s", n.spec.name.c_str(),
                      int(pid), n.last_exit.c_str(), lived);
        std::string msg = line;
        const bool again = !g_stop && (n.spec.restart == Restart::kAlways ||
                                       (n.spec.restart == Restart::kOnCrash && crashed));
        if (again) {
          const auto now = Clock::now();
          while (!n.recent_restarts.empty() &&
                 now - n.recent_restarts.front() >
                     std::chrono::duration<double>(spec_.restart_window_s)) {
            n.recent_restarts.pop_front();
          }
          if (int(n.recent_restarts.size()) >= spec_.max_restarts) {
            n.state = "failed";
            msg += "; restarted " + std::to_string(n.recent_restarts.size()) + " times in " +
                   std::to_string(int(spec_.restart_window_s)) + " s: giving up";
          } else {
            n.recent_restarts.push_back(now);
            n.restart_at = now + std::chrono::duration_cast<Clock::duration>(
                                     std::chrono::duration<double>(spec_.restart_delay_s));
            n.state = "restarting";
            msg += "; restarting";
          }
        }
        say(msg);
      }
    }
    return changed;
  }

  void stop_all() {
    say("stopping " + std::to_string(nodes_.size()) + " nodes");
    g_stop = 1;  // no restarts from here on
    for (auto it = nodes_.rbegin(); it != nodes_.rend(); ++it) {
      it->restart_at.reset();
      if (it->pid > 0) ::kill(it->pid, SIGTERM);
    }
    const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(spec_.stop_timeout_s));
    auto running = [&] {
      for (const Node& n : nodes_)
        if (n.pid > 0) return true;
      return false;
    };
    while (running() && Clock::now() < end) {
      reap();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    for (Node& n : nodes_) {
      if (n.pid > 0) {
        say(n.spec.name + ": did not stop in " + std::to_string(spec_.stop_timeout_s) +
            " s: SIGKILL");
        ::kill(n.pid, SIGKILL);
      }
    }
    while (running()) {
      reap();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    for (Node& n : nodes_)
      if (n.state == "running" || n.state == "restarting") n.state = "stopped";
    write_status(true);
  }

  void write_status(bool print) {
    std::ostringstream t;
    char line[256];
    std::snprintf(line, sizeof line, "%-16s %-8s %-11s %-8s %-9s %s\n", "node", "pid", "state",
                  "restarts", "since(s)", "last exit");
    t << line;
    for (const Node& n : nodes_) {
      std::snprintf(line, sizeof line, "%-16s %-8s %-11s %-8d %-9.1f %s\n", n.spec.name.c_str(),
                    n.pid > 0 ? std::to_string(n.pid).c_str() : "-", n.state.c_str(), n.restarts,
                    std::chrono::duration<double>(Clock::now() - n.since).count(),
                    n.last_exit.empty() ? "-" : n.last_exit.c_str());
      t << line;
    }
    const fs::path tmp = fs::path(spec_.run_dir) / "status.tmp";
    std::ofstream(tmp) << t.str();
    std::error_code ec;
    fs::rename(tmp, fs::path(spec_.run_dir) / "status", ec);
    if (print) std::cout << t.str() << std::flush;
  }

  LaunchSpec spec_;
  std::vector<Node> nodes_;
};

bool launcher_alive(pid_t pid) {
  std::ifstream cmd("/proc/" + std::to_string(pid) + "/cmdline");
  std::string text((std::istreambuf_iterator<char>(cmd)), {});
  return text.find("pom_launch") != std::string::npos;
}

std::string default_bin_dir() {
  if (const char* e = std::getenv("POM_BIN_DIR")) return e;
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : self.parent_path().parent_path().string();  // build/nodes
}

constexpr const char* kUsage =
    "usage: pom_launch CONFIG [--run-dir DIR] [--domain N] [--set NAME=VALUE]... [--bin-dir DIR]\n"
    "  Starts the node graph of a launch description (config/graph.yaml) as separate\n"
    "  processes, restarts crashed nodes the description marks restart: true, stops them all\n"
    "  on SIGINT/SIGTERM (launch_scripts/stop.sh). Run dir: launch.pid, pids/, logs/, status.\n";

}  // namespace

int main(int argc, char** argv) {
  std::string config;
  Overrides o;
  o.bin_dir = default_bin_dir();
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string k = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw ConfigError(k + " needs a value");
        return argv[++i];
      };
      if (k == "--run-dir")
        o.run_dir = value();
      else if (k == "--domain")
        o.domain = std::stoi(value());
      else if (k == "--bin-dir")
        o.bin_dir = value();
      else if (k == "--set") {
        const std::string kv = value();
        const auto eq = kv.find('=');
        if (eq == std::string::npos || eq == 0)
          throw ConfigError("--set needs NAME=VALUE, got '" + kv + "'");
        o.vars[kv.substr(0, eq)] = kv.substr(eq + 1);
      } else if (k == "--help" || k == "-h") {
        std::cout << kUsage;
        return 0;
      } else if (config.empty() && !k.empty() && k[0] != '-')
        config = k;
      else
        throw ConfigError("unknown argument " + k);
    }
    if (config.empty()) throw ConfigError("a launch description is required");
  } catch (const std::exception& e) {
    std::cerr << "pom_launch: " << e.what() << "\n" << kUsage;
    return 2;
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGHUP, &sa, nullptr);
  try {
    const LaunchSpec spec = load(config, o);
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
      g_stop = 1;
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
