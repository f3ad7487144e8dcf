// Replaying what the memory already holds changes nothing (docs/protocol.md, "Resent frames"):
// after a lossless replay of a narrated recording through the graph with pom_vlm_state, a
// second replay of the same file, two laps long, leaves the memory version, every object, the
// frame records and the action buffer as they were. Two replays of one recording started at the
// same instant: one refuses to start (exit 5, naming the other), and the memory is the one a
// single replay builds.
#include <nlohmann/json.hpp>

#include "graph_fixture.hpp"

namespace pom::test {
namespace {

constexpr int kDomainAgain = 84;
constexpr int kDomainConcurrent = 85;

//! Waits until the memory version in `db` has not moved for `quiet` (the last STATE updates
//! follow the replay's end); returns the snapshot.
MemorySnapshot settled(const std::string& db, std::chrono::milliseconds quiet) {
  MemorySnapshot s = StoreReader(db).load();
  auto still_since = std::chrono::steady_clock::now();
  const auto end = still_since + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    MemorySnapshot now = StoreReader(db).load();
    if (now.version != s.version || now.actions.size() != s.actions.size()) {
      s = std::move(now);
      still_since = std::chrono::steady_clock::now();
    } else if (std::chrono::steady_clock::now() - still_since >= quiet) {
      return now;
    }
  }
  ADD_FAILURE() << db << " did not settle";
  return s;
}

TEST(ReplayAgain, ASecondReplayAndASecondLapChangeNothing) {
  TempDir dir("replay_again");
  const std::string dataset = dir / "dataset", recording = dir / "scenario.lcm";
  const std::string d = std::to_string(kDomainAgain);
  ASSERT_EQ(run(bin("pom_sim"),
                {"--scenario", "move_one_object", "--out", dataset, "--width", "320", "--height",
                 "240", "--quiet"},
                dir / "sim.log", std::chrono::seconds(300)),
            0)
      << read_file(dir / "sim.log");
  ASSERT_EQ(run(bin("pom_record"), {"--import", dataset, "--out", recording}, dir / "record.log"),
            0)
      << read_file(dir / "record.log");
  Graph g(kDomainAgain, dir / "owner.db", dir.path.string());
  Process vlm_state(bin("pom_vlm_state"), {"--domain", d}, dir / "vlm_state.log");
  const auto replay = [&](const std::string& tag, std::vector<std::string> extra) {
    std::vector<std::string> args = {recording,   "--lossless", "--domain", d,
                                     "--timeout", "30",         "--report", dir / (tag + ".json")};
    args.insert(args.end(), extra.begin(), extra.end());
    Process p(bin("pom_replay"), args, dir / (tag + ".log"));
    EXPECT_EQ(p.wait(std::chrono::seconds(300)), 0) << read_file(dir / (tag + ".log"));
    return nlohmann::json::parse(read_file(dir / (tag + ".json")));
  };
  const nlohmann::json first = replay("first", {});
  const MemorySnapshot once = settled(g.db, std::chrono::seconds(3));
  ASSERT_GT(once.version, 0u);
  ASSERT_FALSE(once.actions.empty()) << read_file(dir / "vlm_state.log");

  const nlohmann::json again = replay("again", {"--laps", "2"});
  EXPECT_EQ(again["laps"], 2);
  EXPECT_EQ(again["acked"], 2 * first["acked"].get<int>()) << again.dump();
  EXPECT_EQ(again["memory_version"], once.version) << again.dump();
  const MemorySnapshot twice = settled(g.db, std::chrono::seconds(3));
  EXPECT_EQ(twice.version, once.version);
  expect_same_memory(twice, once);
  EXPECT_EQ(twice.actions, once.actions);
  for (const ObjectEntry& e : twice.entries) {
    if (e.state == ObjectState::kInHand) std::cout << "in hand: object " << e.id << "\n";
  }
  vlm_state.stop();
}

TEST(ReplayAgain, TwoConcurrentReplaysOneRefusedTheMemoryOfOne) {
  const Reference& ref = reference();
  TempDir dir("replay_concurrent");
  const std::string d = std::to_string(kDomainConcurrent), recording = dir / "scene.lcm";
  ASSERT_EQ(
      run(bin("pom_record"), {"--import", ref.dataset, "--out", recording}, dir / "record.log"), 0)
      << read_file(dir / "record.log");
  Graph g(kDomainConcurrent, dir / "owner.db", dir.path.string());
  const std::vector<std::string> args = {recording, "--lossless", "--domain", d, "--timeout", "30"};
  Process a(bin("pom_replay"), args, dir / "a.log");
  Process b(bin("pom_replay"), args, dir / "b.log");
  const pid_t pa = a.pid(), pb = b.pid();
  const std::optional<int> ca = a.wait(std::chrono::seconds(120));
  const std::optional<int> cb = b.wait(std::chrono::seconds(120));
  ASSERT_TRUE(ca && cb);
  const std::string logs = read_file(dir / "a.log") + read_file(dir / "b.log");
  // Exactly one ran; the other named it.
  EXPECT_EQ(std::min(*ca, *cb), 0) << logs;
  EXPECT_EQ(std::max(*ca, *cb), 5) << logs;
  const std::string refused = read_file(*ca == 5 ? dir / "a.log" : dir / "b.log");
  EXPECT_NE(refused.find("another replay holds domain 85"), std::string::npos) << refused;
  EXPECT_NE(refused.find("pid " + std::to_string(*ca == 5 ? pb : pa)), std::string::npos)
      << refused;
  EXPECT_NE(refused.find(recording), std::string::npos) << refused;
  g.stop();
  expect_same_memory(StoreReader(g.db).load(), StoreReader(ref.offline_db).load());
}

}  // namespace
}  // namespace pom::test
