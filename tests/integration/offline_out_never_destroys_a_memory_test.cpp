// pom_offline --out never destroys a memory: a folder that holds one is refused (the files are
// left byte for byte), --overwrite replaces it (only when no other process has it open: see
// one_owner_per_database_test), --resume continues it and ends with the memory one uninterrupted
// run makes, table for table, also after a SIGKILL half-way (with the poses as given; with the
// default pose refinement, the same objects within a centimetre). On the demo scene
// (pom_demo_scene, 320x240) and a simulated scenario (pom_sim); no DDS but one owner as the other
// process (domain 79).
#include <filesystem>
#include <fstream>

#include "graph_fixture.hpp"
#include "pom/memory/errors.hpp"
#include "store_dump.hpp"

namespace pom::test {
namespace {

using namespace std::chrono_literals;

// pom_offline over the demo scene into `out` with `extra` arguments; its exit code.
int offline(const std::string& out, const std::vector<std::string>& extra, const std::string& log) {
  std::vector<std::string> args = {"--dataset", reference().dataset, "--out", out, "--quiet"};
  args.insert(args.end(), extra.begin(), extra.end());
  return run(bin("pom_offline"), args, log);
}

TEST(OfflineOut, AFolderThatHoldsAMemoryIsRefusedAndLeftAsItWas) {
  TempDir dir("offline_out");
  const std::string out = dir / "out";
  ASSERT_EQ(offline(out, {"--max-frames", "20"}, dir / "first.log"), 0)
      << read_file(dir / "first.log");
  const std::string db = read_file(out + "/memory.db");
  const std::string json = read_file(out + "/memory.json");
  ASSERT_FALSE(db.empty());
  ASSERT_FALSE(fs::exists(out + "/memory.db-wal"));

  EXPECT_EQ(offline(out, {}, dir / "again.log"), 1);
  const std::string log = read_file(dir / "again.log");
  for (const char* w : {"already holds a memory", "--resume", "--overwrite", "memory.db"}) {
    EXPECT_NE(log.find(w), std::string::npos) << w << " not in:\n" << log;
  }
  EXPECT_EQ(read_file(out + "/memory.db"), db);
  EXPECT_EQ(read_file(out + "/memory.json"), json);
  EXPECT_FALSE(fs::exists(out + "/memory.db-wal"));
  EXPECT_FALSE(fs::exists(out + "/memory.db.lock"));

  // Bad combinations are argument errors; --resume needs a memory to continue.
  EXPECT_EQ(offline(out, {"--resume", "--overwrite"}, dir / "both.log"), 2);
  EXPECT_EQ(offline(dir / "empty", {"--resume"}, dir / "nothing.log"), 1);
  EXPECT_NE(read_file(dir / "nothing.log").find("holds no memory to continue"), std::string::npos)
      << read_file(dir / "nothing.log");
  EXPECT_EQ(read_file(out + "/memory.db"), db);
}

TEST(OfflineOut, OverwriteReplacesTheMemory) {
  TempDir dir("offline_out");
  const std::string out = dir / "out";
  ASSERT_EQ(offline(out, {"--max-frames", "20"}, dir / "first.log"), 0);
  ASSERT_EQ(StoreReader(out + "/memory.db").load().frames.size(), 20u);
  ASSERT_EQ(offline(out, {"--overwrite"}, dir / "overwrite.log"), 0)
      << read_file(dir / "overwrite.log");
  // The same memory as a run into a fresh folder: nothing of the 20-frame run is left.
  EXPECT_EQ(dump(out + "/memory.db"), dump(reference().offline_db));
}

TEST(OfflineOut, OverwriteWhileAnOwnerHoldsTheMemoryIsRefused) {
  TempDir dir("offline_out");
  const std::string out = dir / "out";
  ASSERT_EQ(offline(out, {"--max-frames", "20"}, dir / "first.log"), 0);
  const std::string db = out + "/memory.db";
  Process owner(bin("pom_memory_owner"), {"--db", db, "--domain", "79"}, dir / "owner.log");
  ASSERT_TRUE(wait_for_text(dir / "owner.log", "serving", 20s)) << read_file(dir / "owner.log");
  const std::vector<std::string> before = dump(db);
  EXPECT_EQ(offline(out, {"--overwrite"}, dir / "overwrite.log"), 1);
  EXPECT_NE(read_file(dir / "overwrite.log")
                .find("is held by pid " + std::to_string(owner.pid()) + " (pom_memory_owner)"),
            std::string::npos)
      << read_file(dir / "overwrite.log");
  EXPECT_TRUE(owner.running());
  EXPECT_EQ(dump(db), before);
  EXPECT_EQ(owner.stop(), 0);
}

TEST(OfflineOut, ResumeEndsWithTheMemoryOfOneUninterruptedRun) {
  TempDir dir("offline_out");
  const std::string out = dir / "out";
  ASSERT_EQ(offline(out, {"--max-frames", "30"}, dir / "first.log"), 0);
  ASSERT_EQ(offline(out, {"--resume"}, dir / "resume.log"), 0) << read_file(dir / "resume.log");
  const std::string log = read_file(dir / "resume.log");
  EXPECT_NE(log.find("resumed: 30 frames the memory had recorded were skipped"), std::string::npos)
      << log;
  // Every table, row for row (keyframes, history, applied updates included), and memory.json.
  EXPECT_EQ(dump(out + "/memory.db"), dump(reference().offline_db));
  const fs::path ref_json = fs::path(reference().offline_db).parent_path() / "memory.json";
  EXPECT_EQ(read_file(out + "/memory.json"), read_file(ref_json.string()));
  // Resuming a memory that has every frame does nothing but say so.
  ASSERT_EQ(offline(out, {"--resume"}, dir / "nothing_left.log"), 0);
  EXPECT_EQ(dump(out + "/memory.db"), dump(reference().offline_db));
}

// A run killed by SIGKILL half-way at frame 100 or later, then resumed. Returns the killed
// run's folder; `extra` is added to both runs' arguments.
std::string kill_and_resume(const TempDir& dir, const std::string& data, const std::string& name,
                            std::size_t frames, const std::vector<std::string>& extra) {
  auto args = [&](const std::string& out, std::vector<std::string> more) {
    more.insert(more.begin(), {"--dataset", data, "--out", out, "--quiet"});
    more.insert(more.end(), extra.begin(), extra.end());
    return more;
  };
  const std::string killed = dir / name;
  {
    Process p(bin("pom_offline"), args(killed, {}), dir / (name + ".log"));
    auto recorded = [&] {
      try {
        return StoreReader(killed + "/memory.db").load().frames.size();
      } catch (const StoreError&) {  // not created yet
        return std::size_t{0};
      }
    };
    const auto end = std::chrono::steady_clock::now() + 60s;
    while (recorded() < 100 && std::chrono::steady_clock::now() < end) {
      std::this_thread::sleep_for(10ms);
    }
    EXPECT_TRUE(p.running()) << "the run ended before it could be killed";
    p.kill9();
  }
  const std::size_t at_kill = StoreReader(killed + "/memory.db").load().frames.size();
  EXPECT_GE(at_kill, 100u);
  EXPECT_LT(at_kill, frames);
  const std::string log = dir / (name + "_resume.log");
  EXPECT_EQ(run(bin("pom_offline"), args(killed, {"--resume"}), log), 0) << read_file(log);
  EXPECT_NE(read_file(log).find("resumed: " + std::to_string(at_kill) +
                                " frames the memory had recorded"),
            std::string::npos)
      << read_file(log);
  return killed;
}

// A run killed by SIGKILL half-way stops between two frames (each frame's batches are one
// transaction); --resume then ends with the memory of one run. On a simulated scenario with
// narrations (STATE changes and actions are batches of their frame too).
TEST(OfflineOut, RunKilledHalfWayResumesToTheMemoryOfOneRun) {
  TempDir dir("offline_out");
  const std::string data = dir / "data";
  ASSERT_EQ(simulate("fridge_open_take_close", data, 160, 120, dir / "sim.log"), 0)
      << read_file(dir / "sim.log");
  // Table for table with the poses used as given. The pose refinement's surface map lives in
  // the process (docs/algorithms.md, Drift): a resumed run starts a new one.
  const std::string as_given = dir / "as_given.yaml";
  std::ofstream(as_given) << "drift_correction: {enabled: false}\n";
  const std::vector<std::string> plain = {"--config", as_given};
  auto one_run = [&](const std::string& out, std::vector<std::string> extra) {
    extra.insert(extra.begin(), {"--dataset", data, "--out", out, "--quiet"});
    EXPECT_EQ(run(bin("pom_offline"), extra, out + ".log"), 0) << read_file(out + ".log");
  };
  one_run(dir / "one", plain);
  const std::size_t frames = StoreReader(dir / "one/memory.db").load().frames.size();
  const std::string killed = kill_and_resume(dir, data, "killed", frames, plain);
  EXPECT_EQ(dump(killed + "/memory.db"), dump(dir / "one/memory.db"));
  EXPECT_EQ(read_file(killed + "/memory.json"), read_file(dir / "one/memory.json"));

  // With the default config: the same objects, every box within a centimetre.
  one_run(dir / "one_default", {});
  const MemorySnapshot one = StoreReader(dir / "one_default/memory.db").load();
  const MemorySnapshot resumed =
      StoreReader(kill_and_resume(dir, data, "killed_default", frames, {}) + "/memory.db").load();
  ASSERT_EQ(resumed.entries.size(), one.entries.size());
  for (std::size_t i = 0; i < one.entries.size(); ++i) {
    const ObjectEntry &a = one.entries[i], &b = resumed.entries[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.category, b.category);
    EXPECT_LT((a.box.min - b.box.min).norm(), 0.01) << a.id << " " << a.category;
    EXPECT_LT((a.box.max - b.box.max).norm(), 0.01) << a.id << " " << a.category;
  }
}

}  // namespace
}  // namespace pom::test
