#pragma once
// The node graph on one DDS domain for a test: the demo scene as a dataset folder, the
// pom_offline memory of it for reference, and helpers to start the nodes, replay and compare.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>

#include "pom/memory/object_store.hpp"
#include "process_util.hpp"

namespace pom::test {

namespace fs = std::filesystem;

//! A temporary folder removed at the end.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& tag)
      : path(fs::temp_directory_path() / ("pom_" + tag + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};

inline int run_cmd(const std::string& exe, const std::vector<std::string>& args,
                   const std::string& log, std::chrono::milliseconds timeout = std::chrono::seconds(120)) {
  Process p(exe, args, log);
  return p.wait(timeout);
}

//! The demo scene (320x240) and its pom_offline memory, made once per test program.
struct Reference {
  TempDir dir{"graph_ref"};
  std::string dataset = dir / "dataset";
  std::string offline_db = dir / "offline" + std::string("/memory.db");
  Reference() {
    EXPECT_EQ(run_cmd(std::string(POM_BINARY_DIR) + "/nodes/sim/pom_demo_scene",
                      {"--out", dataset, "--width", "320", "--height", "240"}, dir / "make.log"), 0);
    EXPECT_EQ(run_cmd(bin("offline"), {"--dataset", dataset, "--out", dir / "offline", "--quiet"},
                      dir / "offline.log"), 0);
  }
};

inline const Reference& reference() {
  static const Reference r;
  return r;
}

//! The five nodes of the pipeline on `domain`, the owner writing `db`.
struct Graph {
  int domain;
  std::string db, logdir;
  Process owner, detector, lifting, reid, relations;
  Graph(int d, const std::string& db_path, const std::string& logs) : domain(d), db(db_path), logdir(logs) {
    start_owner();
    detector.start(bin("detector"), {"--domain", std::to_string(d)}, logdir + "/detector.log");
    lifting.start(bin("lifting"), {"--domain", std::to_string(d)}, logdir + "/lifting.log");
    start_reid();
    relations.start(bin("relations"), {"--domain", std::to_string(d)}, logdir + "/relations.log");
  }
  void start_owner() {
    owner.start(bin("memory_owner"), {"--db", db, "--domain", std::to_string(domain)},
                logdir + "/owner.log");
  }
  void start_reid() {
    reid.start(bin("reid"), {"--domain", std::to_string(domain)}, logdir + "/reid.log");
  }
  //! Starts pom_replay of the reference dataset (lossless); returns the process.
  Process replay(const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args = {"--dataset", reference().dataset, "--domain",
                                     std::to_string(domain), "--timeout", "20"};
    args.insert(args.end(), extra.begin(), extra.end());
    return Process(bin("replay"), args, logdir + "/replay.log");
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

//! Object for object, field for field.
inline void expect_same_memory(const MemorySnapshot& a, const MemorySnapshot& b) {
  ASSERT_EQ(a.entries.size(), b.entries.size());
  EXPECT_EQ(a.version, b.version);
  for (std::size_t i = 0; i < a.entries.size(); ++i) {
    const ObjectEntry& x = a.entries[i];
    const ObjectEntry& y = b.entries[i];
    SCOPED_TRACE("object " + std::to_string(x.id));
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.category, y.category);
    EXPECT_EQ(x.category_votes, y.category_votes);
    EXPECT_EQ(x.box, y.box);
    EXPECT_EQ(x.obj_feat, y.obj_feat);
    EXPECT_EQ(x.dino_feat, y.dino_feat);
    EXPECT_EQ(x.ctx_feat, y.ctx_feat);
    EXPECT_EQ(x.state, y.state);
    EXPECT_EQ(x.related, y.related);
    EXPECT_EQ(x.dynamic, y.dynamic);
    EXPECT_EQ(x.observation_count, y.observation_count);
    EXPECT_EQ(x.revision, y.revision);
    EXPECT_EQ(x.reid_revision, y.reid_revision);
    EXPECT_EQ(x.last_seen_frame, y.last_seen_frame);
  }
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    EXPECT_EQ(a.frames[i].frame_id, b.frames[i].frame_id);
    EXPECT_EQ(a.frames[i].visible_ids, b.frames[i].visible_ids);
    EXPECT_EQ(a.frames[i].observations, b.frames[i].observations);
  }
}

}  // namespace pom::test
