#include "supervisor.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "pom/options/stop.hpp"

namespace pom::launch {

namespace fs = std::filesystem;
using Clock = Supervisor::Clock;

namespace {

std::string now_text() {
  const auto t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char buf[32];
  std::strftime(buf, sizeof buf, "%H:%M:%S", std::localtime(&t));
  return buf;
}

}  // namespace

void install_stop_signals() { options::install_stop_handlers(/*hangup=*/true); }
bool stop_requested() { return options::stop_requested(); }
void request_stop() { options::request_stop(); }

void say(const std::string& s) { std::cout << "[launch " << now_text() << "] " << s << std::endl; }

bool launcher_alive(pid_t pid) {
  std::ifstream cmd("/proc/" + std::to_string(pid) + "/cmdline");
  std::string text((std::istreambuf_iterator<char>(cmd)), {});
  return text.find("pom_launch") != std::string::npos;
}

Supervisor::Supervisor(LaunchSpec spec) : spec_(std::move(spec)) {
  for (const NodeSpec& n : spec_.nodes) {
    Node node;
    node.spec = n;
    nodes_.push_back(std::move(node));
  }
  fs::create_directories(fs::path(spec_.run_dir) / "logs");
  fs::create_directories(fs::path(spec_.run_dir) / "pids");
}

void Supervisor::start_all() {
  for (Node& n : nodes_) {
    if (stop_requested()) return;
    start(n);
    if (n.spec.start_delay_s > 0) sleep_for(n.spec.start_delay_s);
  }
  write_status(true);
}

int Supervisor::run() {
  while (!stop_requested()) {
    bool changed = reap();
    const auto now = Clock::now();
    for (Node& n : nodes_) {
      if (n.restart_at && now >= *n.restart_at && !stop_requested()) {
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

void Supervisor::sleep_for(double s) {
  const auto end =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
  while (!stop_requested() && Clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
}

fs::path Supervisor::pid_file(const Node& n) const {
  return fs::path(spec_.run_dir) / "pids" / (n.spec.name + ".pid");
}

void Supervisor::start(Node& n) {
  const fs::path log = fs::path(spec_.run_dir) / "logs" / (n.spec.name + ".log");
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot open " + log.string() + ": " + std::strerror(errno));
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

bool Supervisor::reap() {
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
      const bool again = !stop_requested() && (n.spec.restart == Restart::kAlways ||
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

void Supervisor::stop_all() {
  say("stopping " + std::to_string(nodes_.size()) + " nodes");
  request_stop();  // no restarts from here on
  for (auto it = nodes_.rbegin(); it != nodes_.rend(); ++it) {
    it->restart_at.reset();
    if (it->pid > 0) ::kill(it->pid, SIGTERM);
  }
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(spec_.stop_timeout_s));
  auto running = [&] {
    for (const Node& n : nodes_) {
      if (n.pid > 0) return true;
    }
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
  for (Node& n : nodes_) {
    if (n.state == "running" || n.state == "restarting") n.state = "stopped";
  }
  write_status(true);
}

void Supervisor::write_status(bool print) {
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

}  // namespace pom::launch
