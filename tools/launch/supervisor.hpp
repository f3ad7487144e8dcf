#pragma once
// The processes of a launch description: started in order (each in its own process group,
// killed if the launcher dies, stdout and stderr appended to RUN_DIR/logs/<node>.log),
// restarted after a crash as the description says, and stopped in reverse order (SIGTERM, then
// SIGKILL after stop_timeout_s). RUN_DIR/status holds the table printed on every change and
// RUN_DIR/pids/<node>.pid the pid of each running node.

#include <sys/types.h>

#include <chrono>
#include <deque>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "launch_file.hpp"

namespace pom::launch {

//! SIGINT, SIGTERM and SIGHUP ask the supervisor to stop (see stop_requested()).
void install_stop_signals();
bool stop_requested();
void request_stop();

//! "[launch HH:MM:SS] text" on stdout.
void say(const std::string& text);

//! True when `pid` is a running pom_launch.
bool launcher_alive(pid_t pid);

class Supervisor {
 public:
  using Clock = std::chrono::steady_clock;

  //! Creates RUN_DIR/logs and RUN_DIR/pids.
  explicit Supervisor(LaunchSpec spec);

  //! Starts the nodes in order, with their start delays (unless a stop is requested).
  void start_all();
  //! Until a stop is requested or nothing is left to run; then stops every node. Returns the
  //! exit code: 1 when a node was given up, else 0.
  int run();

 private:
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

  void sleep_for(double s);
  std::filesystem::path pid_file(const Node& n) const;
  void start(Node& n);
  bool reap();
  void stop_all();
  void write_status(bool print);

  LaunchSpec spec_;
  std::vector<Node> nodes_;
};

}  // namespace pom::launch
