#pragma once
// The node graph on one DDS domain for a test: the demo scene as a dataset folder, the
// pom_offline memory of it for reference, and helpers to start the nodes, replay and compare.

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <thread>

#include "memory_compare.hpp"
#include "pom/memory/object_store.hpp"
#include "pom/memory/store_reader.hpp"
#include "process.hpp"
#include "temp_dir.hpp"

namespace pom::test {

namespace fs = std::filesystem;

//! The demo scene (320x240) and its pom_offline memory, made once per test program.
struct Reference {
  TempDir dir{"graph_ref"};
  std::string dataset = dir / "dataset";
  std::string offline_db = dir / "offline" + std::string("/memory.db");
  Reference() {
    EXPECT_EQ(run(bin("pom_demo_scene"), {"--out", dataset, "--width", "320", "--height", "240"},
                  dir / "make.log"),
              0);
    EXPECT_EQ(run(bin("pom_offline"), {"--dataset", dataset, "--out", dir / "offline", "--quiet"},
                  dir / "offline.log"),
              0);
  }
};

inline const Reference& reference() {
  static const Reference r;
  return r;
}

//! The five nodes of the pipeline on `domain`, the owner writing `db` (with `with_owner`; else
//! the test starts its own). `env` is added to every node's environment (and the replay's):
//! e.g. POM_SECURITY=on with a POM_SECURITY_DIR (plain DDS otherwise, process.hpp).
struct Graph {
  int domain;
  std::string db, logdir;
  Process::Env env;
  Process owner, detector, lifting, reid, relations;
  Graph(int d, const std::string& db_path, const std::string& logs, bool with_owner = true,
        Process::Env node_env = {})
      : domain(d), db(db_path), logdir(logs), env(std::move(node_env)) {
    if (with_owner) start_owner();
    detector.start(bin("pom_detector"), {"--domain", std::to_string(d)}, logdir + "/detector.log",
                   env);
    lifting.start(bin("pom_lifting"), {"--domain", std::to_string(d)}, logdir + "/lifting.log",
                  env);
    start_reid();
    relations.start(bin("pom_relations"), {"--domain", std::to_string(d)},
                    logdir + "/relations.log", env);
  }
  void start_owner() {
    owner.start(bin("pom_memory_owner"), {"--db", db, "--domain", std::to_string(domain)},
                logdir + "/owner.log", env);
  }
  void start_reid() {
    reid.start(bin("pom_reid"), {"--domain", std::to_string(domain)}, logdir + "/reid.log", env);
  }
  //! Starts pom_replay of the reference dataset (lossless); returns the process.
  Process replay(const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args = {
        "--dataset", reference().dataset, "--domain", std::to_string(domain), "--timeout", "20"};
    args.insert(args.end(), extra.begin(), extra.end());
    return Process(bin("pom_replay"), args, logdir + "/replay.log", env);
  }
  void stop() {
    for (Process* p : {&relations, &reid, &lifting, &detector, &owner}) p->stop();
  }
  ~Graph() { stop(); }
};

inline std::string read_file(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

//! Renders pom_sim's `scenario` at `width` x `height` into the dataset folder `out`; its exit
//! code.
inline int simulate(const std::string& scenario, const std::string& out, int width, int height,
                    const std::string& log) {
  return run(bin("pom_sim"),
             {"--scenario", scenario, "--out", out, "--width", std::to_string(width), "--height",
              std::to_string(height), "--quiet"},
             log, std::chrono::seconds(300));
}

//! The DDS domain of the test running now: its entry in `domains` (by test name), else
//! `fallback`. ctest runs each test of a program as its own process, two at a time: each gets
//! its own domain (and graph), so that two graphs never share one.
inline int domain_of_this_test(const std::map<std::string, int>& domains, int fallback) {
  const auto it = domains.find(::testing::UnitTest::GetInstance()->current_test_info()->name());
  return it != domains.end() ? it->second : fallback;
}

//! Waits until the file at `path` contains `text` (a node's log line); false after `timeout`.
inline bool wait_for_text(const std::string& path, const std::string& text,
                          std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (read_file(path).find(text) == std::string::npos) {
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

}  // namespace pom::test
