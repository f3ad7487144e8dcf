#pragma once
// Starting and stopping real executables from a test: fork/exec with the repository's DDS
// config (unless the extra environment sets CYCLONEDDS_URI), stdout and stderr to a log file,
// killed with the test process if that dies (prctl(PR_SET_PDEATHSIG)), and stopped on
// destruction (SIGTERM, then SIGKILL), so a failing test leaves nothing running.

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace pom::test {

//! The path of the executable `name` in the build's bin folder (POM_BIN_DIR "/" name).
inline std::string bin(const std::string& name) { return std::string(POM_BIN_DIR) + "/" + name; }

class Process {
 public:
  using Env = std::map<std::string, std::string>;

  Process() = default;
  //! Starts `exe` with `args`; stdout and stderr go to `log` (appended); `env` is added to the
  //! environment.
  Process(const std::string& exe, const std::vector<std::string>& args, const std::string& log,
          const Env& env = {}) {
    start(exe, args, log, env);
  }
  ~Process() { stop(); }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  Process(Process&& o) noexcept : pid_(o.pid_), code_(o.code_) { o.pid_ = -1; }
  Process& operator=(Process&& o) noexcept {
    if (this != &o) {
      stop();
      pid_ = o.pid_;
      code_ = o.code_;
      o.pid_ = -1;
    }
    return *this;
  }

  //! Stops what this object runs, then starts `exe` (as the constructor).
  void start(const std::string& exe, const std::vector<std::string>& args, const std::string& log,
             const Env& env = {}) {
    stop();
    code_.reset();
    // Everything the child needs is prepared before fork: it only calls async-signal-safe
    // functions.
    std::vector<std::string> vars;
    // Plain DDS unless a test asks for security (POM_SECURITY=on and a certificate folder).
    Env all = {{"CYCLONEDDS_URI", "file://" POM_SOURCE_DIR "/config/dds.xml"},
               {"POM_SECURITY", "off"}};
    for (const auto& [k, v] : env) all[k] = v;
    for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
      const char* eq = std::strchr(*e, '=');
      const std::string key = eq ? std::string(*e, std::size_t(eq - *e)) : std::string(*e);
      if (!all.count(key)) vars.emplace_back(*e);
    }
    for (const auto& [k, v] : all) vars.push_back(k + "=" + v);
    std::vector<char*> envp;
    for (auto& v : vars) envp.push_back(v.data());
    envp.push_back(nullptr);
    std::vector<char*> argv = {const_cast<char*>(exe.c_str())};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);

    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a crashed test leaves nothing behind
      if (::getppid() != parent) ::_exit(127);
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      ::execve(exe.c_str(), argv.data(), envp.data());
      ::_exit(127);
    }
  }

  //! Waits up to `timeout` for the process to exit by itself: its exit code (128 + the signal
  //! when a signal ended it), or nullopt while it still runs. After the end, the exit code.
  std::optional<int> wait(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (pid_ > 0) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        break;
      }
      if (std::chrono::steady_clock::now() >= end) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return code_;
  }
  bool running() { return pid_ > 0 && !wait(std::chrono::milliseconds(0)).has_value(); }
  void signal(int sig) {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  //! SIGKILL, and waits for the end.
  void kill9() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    int status = 0;
    if (::waitpid(pid_, &status, 0) == pid_) {
      code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    pid_ = -1;
  }
  //! SIGTERM (or `sig`), SIGKILL after `grace`; returns the exit code (128 + signal when a
  //! signal ended it; -1 when nothing was started).
  int stop(int sig = SIGTERM, std::chrono::milliseconds grace = std::chrono::seconds(5)) {
    if (pid_ > 0) {
      ::kill(pid_, sig);
      if (!wait(grace)) kill9();
    }
    return code_.value_or(-1);
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  std::optional<int> code_;
};

//! Runs a command to completion (killed after `timeout`); returns its exit code.
inline int run(const std::string& exe, const std::vector<std::string>& args, const std::string& log,
               std::chrono::milliseconds timeout = std::chrono::seconds(120)) {
  Process p(exe, args, log);
  const auto code = p.wait(timeout);
  return code ? *code : p.stop(SIGKILL);
}

//! The port a node wrote to `file` (its --port-file), once it is there; 0 after `timeout`.
inline int read_port(const std::string& file, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    std::ifstream in(file);
    int port = 0;
    if (in >> port && port > 0) return port;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return 0;
}

}  // namespace pom::test
