#pragma once
// What the recording, replay and launcher tests share: a child process that is always stopped
// (RAII: SIGTERM, then SIGKILL; killed with the test if the test process dies), a temporary
// folder, an independent reader of LCM event logs (to check the files are plain LCM logs and
// to compare payloads byte for byte), and a field-by-field comparison of two memories.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "memory_compare.hpp"
#include "pom/memory/object_store.hpp"

namespace pom::rectest {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

inline std::string exe(const std::string& folder, const std::string& name) {
  return std::string(POM_BIN_DIR) + "/" + name;
}

//! A temporary folder, removed at the end.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& tag)
      : path(fs::temp_directory_path() / ("pom_" + tag + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};

inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

//! A child process: stdout and stderr to `log`; `env` added to the environment. Stopped on
//! destruction whatever happened in the test.
class Child {
 public:
  Child(const std::string& exe, const std::vector<std::string>& args, const std::string& log,
        const std::map<std::string, std::string>& env = {}) {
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
      for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
      std::vector<char*> argv = {const_cast<char*>(exe.c_str())};
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(exe.c_str(), argv.data());
      ::_exit(127);
    }
  }
  ~Child() { stop(); }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  //! The exit code (128 + signal when killed), or nullopt while still running after `timeout`.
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
      std::this_thread::sleep_for(10ms);
    }
    return code_;
  }
  bool running() { return !wait(0ms).has_value(); }
  void signal(int sig) {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  //! SIGTERM (or `sig`), SIGKILL after `grace`; returns the exit code.
  int stop(int sig = SIGTERM, std::chrono::milliseconds grace = 5000ms) {
    if (pid_ > 0) {
      ::kill(pid_, sig);
      if (!wait(grace)) {
        ::kill(pid_, SIGKILL);
        wait(5000ms);
      }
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
               std::chrono::milliseconds timeout = 120s) {
  Child c(exe, args, log);
  const auto code = c.wait(timeout);
  return code ? *code : c.stop(SIGKILL);
}

// --------------------------------------------------------------------------------------------
//! One event of an LCM event log, read without liblcm (the format: big-endian sync word
//! 0xEDA1DA01, event number, timestamp in µs, channel length, data length, channel, data).
struct LcmEvent {
  std::int64_t number = 0, stamp_us = 0;
  std::string channel;
  std::string data;  //!< raw bytes
};

inline std::vector<LcmEvent> read_lcm(const std::string& path) {
  const std::string d = read_text(path);
  auto be = [&](std::size_t at, int n) {
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v = (v << 8) | std::uint8_t(d.at(at + std::size_t(i)));
    return v;
  };
  std::vector<LcmEvent> out;
  for (std::size_t p = 0; p < d.size();) {
    if (be(p, 4) != 0xEDA1DA01u)
      throw std::runtime_error(path + ": no sync word at " + std::to_string(p));
    LcmEvent e;
    e.number = std::int64_t(be(p + 4, 8));
    e.stamp_us = std::int64_t(be(p + 12, 8));
    const std::size_t cl = be(p + 20, 4), dl = be(p + 24, 4);
    e.channel = d.substr(p + 28, cl);
    e.data = d.substr(p + 28 + cl, dl);
    if (e.data.size() != dl)
      throw std::runtime_error(path + ": truncated event " + std::to_string(e.number));
    p += 28 + cl + dl;
    out.push_back(std::move(e));
  }
  return out;
}

//! The sample events of a recording by topic, in file order: channel "topic|type[|dispose]".
inline std::map<std::string, std::vector<LcmEvent>> samples_by_topic(
    const std::vector<LcmEvent>& events) {
  std::map<std::string, std::vector<LcmEvent>> out;
  for (const LcmEvent& e : events) {
    const auto bar = e.channel.find('|');
    if (bar != std::string::npos) out[e.channel.substr(0, bar)].push_back(e);
  }
  return out;
}

using pom::test::expect_same_memory;

}  // namespace pom::rectest
