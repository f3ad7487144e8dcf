// pom_eval as a user runs it: a ground truth and a memory written to disk, the table on stdout,
// the JSON report with the keys of issue 3, and clear errors for bad inputs.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pom/eval/evaluation.hpp"
#include "pom/eval/ground_truth.hpp"
#include "pom/io/memory_json.hpp"
#include "pom/memory/object_store.hpp"
#include "temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
const std::string kEval = std::string(POM_BIN_DIR) + "/pom_eval";

using pom::test::TempDir;

// Runs pom_eval with `args`; returns the exit code, stdout+stderr in `log`.
int run(const TempDir& d, const std::string& args, std::string* log = nullptr) {
  const std::string out = d / "log.txt";
  const int rc = std::system((kEval + " " + args + " >" + out + " 2>&1").c_str());
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  if (log) *log = text.str();
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

pom::Aabb box(double x0, double y0, double z0, double x1, double y1, double z1) {
  return {Eigen::Vector3d(x0, y0, z0), Eigen::Vector3d(x1, y1, z1)};
}

// A counter (1) and a mug (2) carried from it to a table (3) at frame 4; eight frames.
pom::GroundTruth scene() {
  pom::GroundTruth gt;
  gt.scenario = "cli_scene";
  gt.noise = "none";
  for (int f = 0; f < 8; ++f) {
    pom::GtFrame fr;
    fr.frame = f;
    fr.stamp = pom::StampNs(f) * 66'666'667;
    fr.detections = f < 4 ? std::vector<int>{1, 2} : std::vector<int>{2, 3, 0};
    fr.visible = f < 4 ? std::vector<int>{1, 2} : std::vector<int>{2, 3};
    gt.frames.push_back(fr);
  }
  pom::GtObject counter{1, "counter_1", "counter", "receptacle", {}, {}, {}};
  counter.boxes = {{0, 7, box(0, 0, 0, 2, 0.6, 0.9)}};
  pom::GtObject mug{2, "mug_1", "mug", "pickable", {}, {}, {}};
  mug.boxes = {{0, 3, box(0.5, 0.2, 0.9, 0.6, 0.3, 1.0)},
               {4, 7, box(3.5, 0.2, 0.75, 3.6, 0.3, 0.85)}};
  mug.relations = {{0, 3, {{pom::Relation::kOn, 1}}}, {4, 7, {{pom::Relation::kOn, 3}}}};
  pom::GtObject table{3, "table_1", "table", "receptacle", {}, {}, {}};
  table.boxes = {{0, 7, box(3, 0, 0, 4, 1, 0.75)}};
  gt.objects = {counter, mug, table};
  return gt;
}

const char* const kKeys[] = {"precision",         "recall",          "purity",
                             "fragmentation",     "id_switches",     "duplicates",
                             "dynamic_reid_rate", "false_dynamic",   "relation_precision",
                             "relation_recall",   "state_accuracy",  "centre_error_m",
                             "where_is_l2_m",     "where_is_success"};

TEST(EvalCli, ScoresADatabaseAndAMemoryJson) {
  ASSERT_TRUE(fs::exists(kEval)) << kEval << " is not built (ninja pom_eval)";
  TempDir d("eval_cli");
  const pom::GroundTruth gt = scene();
  pom::write_ground_truth(gt, d / "ground_truth.json");
  const pom::MemorySnapshot oracle = pom::oracle_memory(gt);
  {
    pom::ObjectStore store(d / "memory.db");
    store.save(oracle);
  }
  pom::Memory memory;
  memory.load(oracle);
  std::ofstream(d / "memory.json") << pom::memory_to_json(memory);

  std::string log;
  ASSERT_EQ(run(d,
                "--ground-truth " + (d / "ground_truth.json") + " --memory " + (d / "memory.db") +
                    " --json " + (d / "report.json") + " --per-object",
                &log),
            0)
      << log;
  EXPECT_NE(log.find("precision"), std::string::npos) << log;
  EXPECT_NE(log.find("mug_1"), std::string::npos) << log;
  nlohmann::json r = nlohmann::json::parse(std::ifstream(d / "report.json"));
  for (const char* key : kKeys) ASSERT_TRUE(r.contains(key)) << key;
  for (const char* key : {"precision", "recall", "purity", "fragmentation", "relation_precision",
                          "relation_recall", "dynamic_reid_rate", "where_is_success"}) {
    EXPECT_DOUBLE_EQ(r[key].get<double>(), 1.0) << key;
  }
  EXPECT_EQ(r["id_switches"], 0);
  EXPECT_EQ(r["duplicates"], 0);
  EXPECT_EQ(r["false_dynamic"], 0);
  EXPECT_TRUE(r["state_accuracy"].is_null());  // no object changes state in this scene
  EXPECT_DOUBLE_EQ(r["centre_error_m"].get<double>(), 0.0);
  EXPECT_EQ(r["counts"]["gt_moved"], 1);
  EXPECT_EQ(r["objects"].size(), 3u);

  ASSERT_EQ(run(d,
                "--ground-truth " + (d / "ground_truth.json") + " --memory " + (d / "memory.json") +
                    " --json " + (d / "report_json.json"),
                &log),
            0)
      << log;
  EXPECT_NE(log.find("no per-frame observations"), std::string::npos) << log;
  nlohmann::json rj = nlohmann::json::parse(std::ifstream(d / "report_json.json"));
  for (const char* key : kKeys) ASSERT_TRUE(rj.contains(key)) << key;
  EXPECT_DOUBLE_EQ(rj["precision"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(rj["relation_recall"].get<double>(), 1.0);
  EXPECT_TRUE(rj["purity"].is_null());
  EXPECT_TRUE(rj["id_switches"].is_null());
}

TEST(EvalCli, BadArgumentsAndBadFilesAreClearErrors) {
  ASSERT_TRUE(fs::exists(kEval)) << kEval << " is not built (ninja pom_eval)";
  TempDir d("eval_cli");
  std::string log;
  EXPECT_EQ(run(d, "--bogus", &log), 2);
  EXPECT_NE(log.find("unknown option --bogus"), std::string::npos) << log;
  EXPECT_EQ(run(d, "--ground-truth x.json", &log), 2);
  EXPECT_EQ(run(d, "--ground-truth a --memory b --iou 2", &log), 2);

  pom::write_ground_truth(scene(), d / "ground_truth.json");
  std::ofstream(d / "memory.json") << "[]";
  EXPECT_EQ(
      run(d, "--ground-truth " + (d / "absent.json") + " --memory " + (d / "memory.json"), &log),
      1);
  EXPECT_NE(log.find(d / "absent.json"), std::string::npos) << log;
  std::ofstream(d / "bad.json") << R"({"format": "pom_ground_truth_v1", "frames": [],
      "objects": [{"id": 1, "category": "mug", "boxes": [{"from": 0, "to": 1, "min": [0, 0]}]}]})";
  EXPECT_EQ(run(d, "--ground-truth " + (d / "bad.json") + " --memory " + (d / "memory.json"), &log),
            1);
  EXPECT_NE(log.find("objects[0].boxes[0].min"), std::string::npos) << log;
  EXPECT_EQ(run(d, "--ground-truth " + (d / "ground_truth.json") + " --memory " + (d / "absent.db"),
                &log),
            1);
  EXPECT_NE(log.find("absent.db: no such file"), std::string::npos) << log;
  // An empty memory is scored, not refused.
  EXPECT_EQ(run(d,
                "--ground-truth " + (d / "ground_truth.json") + " --memory " + (d / "memory.json") +
                    " --quiet --json " + (d / "r.json"),
                &log),
            0)
      << log;
  nlohmann::json r = nlohmann::json::parse(std::ifstream(d / "r.json"));
  EXPECT_TRUE(r["precision"].is_null());
  EXPECT_DOUBLE_EQ(r["recall"].get<double>(), 0.0);
}

}  // namespace
