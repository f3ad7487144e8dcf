#pragma once
// Starting and stopping the real node executables from a test: fork/exec with the repository's
// DDS config, SIGTERM then SIGKILL on destruction, so a failing test leaves nothing running.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fcntl.h>
#include <string>
#include <thread>
#include <vector>

namespace pom::test {

class Process {
 public:
  Process() = default;
  //! Starts `exe` with `args`; stdout and stderr go to `log` (appended).
  Process(const std::string& exe, const std::vector<std::string>& args, const std::string& log) {
    start(exe, args, log);
  }
  ~Process() { stop(); }
  Process(Process&& o) noexcept : pid_(o.pid_) { o.pid_ = -1; }
  Process& operator=(Process&& o) noexcept {
    if (this != &o) {
      stop();
      pid_ = o.pid_;
      o.pid_ = -1;
    }
    return *this;
  }

  void start(const std::string& exe, const std::vector<std::string>& args, const std::string& log) {
    stop();
    pid_ = fork();
    if (pid_ == 0) {
      const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        dup2(fd, 1);
        dup2(fd, 2);
      }
      setenv("CYCLONEDDS_URI", "file://" POM_SOURCE_DIR "/config/dds.xml", 1);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(exe.c_str()));
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(exe.c_str(), argv.data());
      _exit(127);
    }
  }
  //! Waits for the process to exit by itself; returns its exit code, or -1 on timeout / signal.
  int wait(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (pid_ > 0) {
      int status = 0;
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      if (std::chrono::steady_clock::now() > end) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }
  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return false;
    }
    return true;
  }
  void kill9() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
  }
  //! SIGTERM, then SIGKILL after two seconds.
  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    if (wait(std::chrono::milliseconds(2000)) == -1 && pid_ > 0) kill9();
    pid_ = -1;
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
};

inline std::string bin(const std::string& node) {
  return std::string(POM_BIN_DIR) + "/pom_" + node;
}

}  // namespace pom::test
