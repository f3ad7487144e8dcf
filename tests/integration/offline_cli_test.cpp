// pom_offline as a user runs it: on the demo scene written by pom_demo_scene, then reading
// memory.json and memory.db back.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pom/memory/object_store.hpp"
#include "temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
const std::string kBin = POM_BIN_DIR;

// Runs `cmd` with its output in `log` (each test its own: ctest runs them side by side).
int run(const std::string& cmd, const fs::path& log) {
  fs::create_directories(log.parent_path());
  const int rc = std::system((cmd + " >" + log.string() + " 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

using pom::test::TempDir;

TEST(OfflineCli, DemoSceneGivesOneMugOnTheSecondTable) {
  TempDir d("offline_cli");
  ASSERT_EQ(run(kBin + "/pom_demo_scene --out " + (d.path / "data").string() +
                    " --width 320 --height 240",
                d.path / "scene.log"),
            0);
  ASSERT_EQ(run(kBin + "/pom_offline --dataset " + (d.path / "data").string() + " --config " +
                    POM_SOURCE_DIR + "/config/memory.yaml --out " + (d.path / "out").string(),
                d.path / "offline.log"),
            0)
      << std::ifstream(d.path / "offline.log").rdbuf();
  std::ifstream in(d.path / "out" / "memory.json");
  const nlohmann::json memory = nlohmann::json::parse(in);
  ASSERT_TRUE(memory.is_array());
  EXPECT_EQ(memory.size(), 7u);
  int mugs = 0;
  for (const auto& e : memory) {
    for (const char* key : {"id", "category", "state", "min", "max", "relations"}) {
      EXPECT_TRUE(e.contains(key)) << key;
    }
    EXPECT_EQ(e["min"].size(), 3u);
    if (e["category"] == "mug") {
      ++mugs;
      EXPECT_GT(e["min"][0].get<double>(), 3.8);  // on table B (x from 3.8 to 5.0)
      ASSERT_EQ(e["relations"].size(), 1u);
      EXPECT_EQ(e["relations"][0]["relation"], "on");
    }
  }
  EXPECT_EQ(mugs, 1);
  // The database holds the same memory, in the paper's tables too.
  pom::ObjectStore store((d.path / "out" / "memory.db").string());
  const pom::MemorySnapshot snap = store.load();
  ASSERT_EQ(snap.entries.size(), memory.size());
  for (std::size_t i = 0; i < snap.entries.size(); ++i) {
    EXPECT_EQ(snap.entries[i].id, memory[i]["id"].get<long long>());
    EXPECT_EQ(snap.entries[i].category, memory[i]["category"].get<std::string>());
    EXPECT_DOUBLE_EQ(snap.entries[i].box.max.z(), memory[i]["max"][2].get<double>());
  }
  const auto rows = store.query("SELECT COUNT(*) FROM Objects WHERE category = 'mug'");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1][0], "1");
  EXPECT_GT(snap.frames.size(), 50u);
}

TEST(OfflineCli, BadArgumentsAndMissingDatasetAreClearErrors) {
  TempDir d("offline_cli");
  EXPECT_EQ(run(kBin + "/pom_offline --bogus", d.path / "bogus.log"), 2);
  EXPECT_EQ(run(kBin + "/pom_offline --dataset /nonexistent --out " + (d.path / "o").string(),
                d.path / "run.log"),
            1);
  std::ifstream log(d.path / "run.log");
  const std::string text((std::istreambuf_iterator<char>(log)), {});
  EXPECT_NE(text.find("/nonexistent"), std::string::npos) << text;
  fs::create_directories(d.path);
  std::ofstream(d.path / "bad.yaml") << "split: {methd: depth}\n";
  EXPECT_EQ(run(kBin + "/pom_offline --dataset /nonexistent --config " +
                    (d.path / "bad.yaml").string() + " --out " + (d.path / "o").string(),
                d.path / "bad_config.log"),
            1);
}

}  // namespace
