// The perception tools on a simulated apartment (pom_sim fridge_open_take_close, processed by
// pom_offline): spatial_loc("kitchen") lands in the kitchen, the STATE the tools report after
// each step of the scenario is the simulator's, query_db counts what the memory holds, and the
// Appendix G preconditions follow the fridge's state.
#include <gtest/gtest.h>

#include <fstream>

#include "pom/eval/evaluation.hpp"
#include "pom/eval/ground_truth.hpp"
#include "pom/memory/store_reader.hpp"
#include "pom/sim/apartment.hpp"
#include "pom/tools/toolbox.hpp"
#include "process.hpp"
#include "temp_dir.hpp"

namespace pom::test {
namespace {

using nlohmann::json;

struct Scenario {
  TempDir dir{"tools_sim"};
  std::string dataset = dir / "dataset";
  std::string db = (dir.path / "out" / "memory.db").string();
  Scenario() {
    EXPECT_EQ(
        run(bin("pom_sim"), {"--scenario", "fridge_open_take_close", "--out", dataset, "--quiet"},
            dir / "sim.log", std::chrono::seconds(300)),
        0)
        << read_text(dir / "sim.log");
    EXPECT_EQ(run(bin("pom_offline"), {"--dataset", dataset, "--out", dir / "out", "--quiet"},
                  dir / "offline.log", std::chrono::seconds(300)),
              0)
        << read_text(dir / "offline.log");
  }
  static std::string read_text(const std::filesystem::path& p) {
    std::ifstream in(p);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  }
};

class SimulatedApartment : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { scenario_ = new Scenario(); }
  static void TearDownTestSuite() {
    delete scenario_;
    scenario_ = nullptr;
  }
  SimulatedApartment()
      : snapshot_(StoreReader(scenario_->db).load()),
        reader_(scenario_->db),
        box_(tools::ToolboxConfig{}, nullptr, nullptr) {
    memory_.load(snapshot_);
    src_.objects = &memory_;
    src_.frames = &memory_.frames();
    src_.store = &reader_;
  }
  json call(const std::string& tool, const json& args) {
    return box_.call(tool, args, src_).result;
  }
  // The checks, run from one test: simulating the scenario takes about a minute, and ctest runs
  // each test of a program in its own process.
  void spatial_loc_of_the_kitchen_lands_in_the_kitchen();
  void state_after_each_step_is_the_simulators();
  void query_db_and_preconditions_agree_with_the_memory();

  static Scenario* scenario_;
  MemorySnapshot snapshot_;
  Memory memory_;
  StoreReader reader_;
  tools::Toolbox box_;
  tools::ToolSources src_;
};
Scenario* SimulatedApartment::scenario_ = nullptr;

void SimulatedApartment::spatial_loc_of_the_kitchen_lands_in_the_kitchen() {
  const GroundTruth gt = read_ground_truth(scenario_->dataset + "/ground_truth.json");
  const sim::Apartment apt = sim::generate_apartment(std::uint64_t(gt.seed));
  const int kitchen = apt.room_of_type(sim::RoomType::kKitchen);
  ASSERT_GE(kitchen, 0);
  const json r = call("spatial_loc", {{"text", "kitchen"}});
  ASSERT_FALSE(r["positions"].empty()) << r.dump();
  const auto p = r["positions"][0]["position"].get<std::vector<double>>();
  EXPECT_EQ(apt.room_at(Eigen::Vector2d(p[0], p[1])), kitchen) << r.dump();
  for (const char* room : {"bedroom", "office", "living room"}) {
    const json other = call("spatial_loc", {{"text", room}});
    if (other["positions"].empty()) continue;
    const auto q = other["positions"][0]["position"].get<std::vector<double>>();
    EXPECT_NE(apt.room_at(Eigen::Vector2d(q[0], q[1])), kitchen) << room << ": " << other.dump();
  }
}

void SimulatedApartment::state_after_each_step_is_the_simulators() {
  const GroundTruth gt = read_ground_truth(scenario_->dataset + "/ground_truth.json");
  const Evaluation e = evaluate(gt, snapshot_);
  std::map<int, ObjectId> matched;
  for (const GtObjectEvaluation& o : e.objects) matched[o.gt_id] = o.matched_id;
  ASSERT_EQ(gt.events.size(), 6u);
  for (const GtEvent& ev : gt.events) {
    const GtObject* g = gt.find(ev.object);
    ASSERT_NE(g, nullptr);
    // The evaluation's match, else (a box below the IoU gate, e.g. a fridge seen with its
    // door open) the memory object of that category nearest the object's true place.
    ObjectId id = matched[ev.object];
    if (id < 0 && g->box_at(ev.frame)) {
      double best = 1.5;  // metres
      for (const ObjectEntry& m : snapshot_.entries) {
        const double d = (m.box.center() - g->box_at(ev.frame)->center()).norm();
        if (m.category == g->category && d < best) {
          best = d;
          id = m.id;
        }
      }
    }
    ASSERT_GE(id, 0) << g->name << " was not found";
    // Its STATE from the history get_object reports, just after the step.
    const FrameId after = ev.frame + 5;
    std::string state;
    const json object = call("get_object", {{"object_id", id}});
    for (const json& h : object["history"]) {
      if (h["field"] == "state" && h["frame_id"].get<FrameId>() <= after) state = h["value"];
    }
    ASSERT_TRUE(g->state_at(after));
    EXPECT_EQ(state, to_string(*g->state_at(after)))
        << ev.narration << " (" << g->name << " = memory " << id << "): " << object.dump();
  }
  // At the end: the fridge and the microwave are closed, the soda can is in the microwave.
  const json closed = call("list_objects", {{"state", "close"}});
  std::set<std::string> categories;
  for (const json& o : closed["objects"]) categories.insert(o["category"]);
  EXPECT_TRUE(categories.count("fridge") && categories.count("microwave")) << closed.dump();
}

void SimulatedApartment::query_db_and_preconditions_agree_with_the_memory() {
  int mugs = 0;
  for (const ObjectEntry& e : snapshot_.entries) mugs += e.category == "mug";
  EXPECT_EQ(call("query_db",
                 {{"sql", "SELECT count(*) FROM Objects WHERE category='mug'"}})["rows"][0][0],
            std::to_string(mugs));
  ObjectId fridge = -1;
  for (const ObjectEntry& e : snapshot_.entries) {
    if (e.category == "fridge") fridge = e.id;
  }
  ASSERT_GE(fridge, 0);
  const Eigen::Vector3d c = memory_.find(fridge)->box.center();
  const json near = json::array({c.x() + 0.8, c.y(), 1.5});
  EXPECT_EQ(call("check_action",
                 {{"action", "CLOSE"}, {"object_id", fridge}, {"agent_position", near}})["message"],
            "fridge " + std::to_string(fridge) + " is already closed!");
  EXPECT_TRUE(call("check_action",
                   {{"action", "OPEN"}, {"object_id", fridge}, {"agent_position", near}})["ok"]);
  const json far = json::array({c.x() + 6, c.y(), 1.5});
  EXPECT_FALSE(call("check_action",
                    {{"action", "OPEN"}, {"object_id", fridge}, {"agent_position", far}})["ok"]);
}

TEST_F(SimulatedApartment, ToolsAnswerAsTheSimulatorSays) {
  {
    SCOPED_TRACE("spatial_loc of the kitchen lands in the kitchen");
    spatial_loc_of_the_kitchen_lands_in_the_kitchen();
  }
  {
    SCOPED_TRACE("the STATE after each step is the simulator's");
    state_after_each_step_is_the_simulators();
  }
  {
    SCOPED_TRACE("query_db and the preconditions agree with the memory");
    query_db_and_preconditions_agree_with_the_memory();
  }
}

}  // namespace
}  // namespace pom::test
