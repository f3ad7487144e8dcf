// The action buffer of Appendix D end to end: the simulator's fridge_open_take_close scenario
// (open the fridge, take a food item, close it, put the item in the microwave: open, place,
// close), narrated, goes through pom_offline and through the node graph with pom_vlm_state
// (built-in rules); both memory files hold the same actions, in the order they happened, each
// with the STATE it set, and the graph's survive a kill -9 of the owner. Both start the fridge
// and the microwave closed (state.starts_closed).
#include <sqlite3.h>

#include <thread>
#include <tuple>

#include "graph_fixture.hpp"

namespace pom::test {
namespace {

constexpr int kDomain = 47;

// (verb, state, category of the object acted on) of every recorded action, in order.
using Step = std::tuple<std::string, std::string, std::string>;

std::vector<Step> steps_in(const std::string& db) {
  const MemorySnapshot s = StoreReader(db).load();
  std::map<ObjectId, std::string> category;
  for (const ObjectEntry& e : s.entries) category[e.id] = e.category;
  std::vector<Step> out;
  for (const ActionRecord& a : s.actions) {
    out.emplace_back(a.verb, std::string(to_string(a.state)), category[a.object_ids.front()]);
  }
  return out;
}

// The STATE values the history of the (first) object of `category` went through, in order.
std::vector<std::string> states_of(const std::string& db, const std::string& category) {
  const MemorySnapshot s = StoreReader(db).load();
  ObjectId id = -1;
  for (const ObjectEntry& e : s.entries) {
    if (e.category == category) {
      id = e.id;
      break;
    }
  }
  std::vector<std::string> out;
  for (const HistoryEvent& h : s.history) {
    if (h.object_id == id && h.field == HistoryField::kState) out.push_back(h.value);
  }
  return out;
}

std::string dump(const std::vector<Step>& steps) {
  std::string s;
  for (const auto& [verb, state, cat] : steps) s += verb + " -> " + cat + " " + state + "\n";
  return s;
}

TEST(NarratedActions, FridgeOpenTakeCloseFillsTheActionBuffer) {
  TempDir dir("narrated_actions");
  const std::string dataset = dir / "dataset";
  ASSERT_EQ(simulate("fridge_open_take_close", dataset, 320, 240, dir / "sim.log"), 0)
      << read_file(dir / "sim.log");
  ASSERT_EQ(run(bin("pom_offline"), {"--dataset", dataset, "--out", dir / "offline", "--quiet"},
                dir / "offline.log", std::chrono::seconds(300)),
            0)
      << read_file(dir / "offline.log");
  const std::vector<Step> offline = steps_in(dir / "offline" + std::string("/memory.db"));
  // The verbs and the objects of the scenario's script, each with the STATE its rule sets.
  ASSERT_EQ(offline.size(), 6u) << dump(offline);
  EXPECT_EQ(offline[0], (Step{"open", "open", "fridge"})) << dump(offline);
  EXPECT_EQ(std::get<0>(offline[1]), "pick");
  EXPECT_EQ(std::get<1>(offline[1]), "in hand");
  const std::string food = std::get<2>(offline[1]);
  EXPECT_EQ(offline[2], (Step{"close", "close", "fridge"}));
  EXPECT_EQ(offline[3], (Step{"open", "open", "microwave"}));
  EXPECT_EQ(std::get<1>(offline[4]), "normal");
  EXPECT_EQ(std::get<2>(offline[4]), food);
  EXPECT_EQ(offline[5], (Step{"close", "close", "microwave"}));
  // Created `normal` (tentative), each appliance is closed once confirmed, before its first
  // narration (state.starts_closed).
  const std::vector<std::string> closed_open_closed = {"normal", "close", "open", "close"};
  EXPECT_EQ(states_of(dir / "offline" + std::string("/memory.db"), "fridge"), closed_open_closed);
  EXPECT_EQ(states_of(dir / "offline" + std::string("/memory.db"), "microwave"),
            closed_open_closed);

  // The same through the node graph, with pom_vlm_state deciding.
  const std::string recording = dir / "scenario.lcm";
  ASSERT_EQ(run(bin("pom_record"), {"--import", dataset, "--out", recording}, dir / "record.log"),
            0)
      << read_file(dir / "record.log");
  Graph g(kDomain, dir / "owner.db", dir.path.string());
  Process vlm_state(bin("pom_vlm_state"), {"--domain", std::to_string(kDomain)},
                    dir / "vlm_state.log");
  Process replay(bin("pom_replay"),
                 {recording, "--lossless", "--domain", std::to_string(kDomain), "--timeout", "30"},
                 dir / "replay.log");
  ASSERT_EQ(replay.wait(std::chrono::seconds(300)), 0) << read_file(dir / "replay.log");
  // The last STATE update is sent once its narration is read; give it time to be acked.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (steps_in(g.db).size() < offline.size() && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  // Acked actions are in the file: a kill -9 of the owner loses none.
  g.owner.kill9();
  vlm_state.stop();
  g.stop();
  EXPECT_EQ(steps_in(g.db), offline) << read_file(dir / "vlm_state.log");
  EXPECT_EQ(states_of(g.db, "fridge"), closed_open_closed) << read_file(dir / "vlm_state.log");
  EXPECT_EQ(states_of(g.db, "microwave"), closed_open_closed);
  const MemorySnapshot graph = StoreReader(g.db).load();
  for (const ActionRecord& a : graph.actions) {
    EXPECT_EQ(a.decided_by, ActionSource::kRules);
    EXPECT_EQ(a.success, ActionSuccess::kUnchecked);
    EXPECT_FALSE(a.narration.empty());
  }
}

}  // namespace
}  // namespace pom::test
