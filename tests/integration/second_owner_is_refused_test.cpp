// One memory owner per domain (docs/protocol.md, "One owner per domain"): a second owner
// started on a domain that has one refuses to start (exit 5) naming the first (pid, host,
// database) and never opens its own database, while the first keeps serving: a lossless replay
// running meanwhile completes with every frame acked and the memory pom_offline builds. A
// second owner given no claim window still gives way. Two owners started at the same instant
// resolve to exactly one.
#include <nlohmann/json.hpp>

#include "graph_fixture.hpp"

namespace pom::test {
namespace {

constexpr int kDomainRefused = 80;
constexpr int kDomainTogether = 81;
constexpr int kDomainMissed = 82;

nlohmann::json read_json(const std::string& path) { return nlohmann::json::parse(read_file(path)); }

//! The replay of the reference dataset completed with every frame acked, and the owner's
//! memory is the offline one.
void expect_complete_replay(Graph& g, Process& replay, const TempDir& dir) {
  ASSERT_EQ(replay.wait(std::chrono::seconds(120)), 0) << read_file(dir / "replay.log");
  const nlohmann::json report = read_json(dir / "report.json");
  EXPECT_EQ(report["published"], 74) << report.dump();
  EXPECT_EQ(report["acked"], 74) << report.dump();
  EXPECT_EQ(report["rejected"], 0) << report.dump();
  g.stop();
  expect_same_memory(ObjectStore(g.db).load(), ObjectStore(reference().offline_db).load());
}

//! Once the graph's owner serves: a lossless replay of the reference dataset (its report in
//! report.json) and, while it runs, a second owner of another database on the same domain.
std::pair<Process, Process> replay_and_second_owner(Graph& g, const TempDir& dir,
                                                    const std::vector<std::string>& extra) {
  EXPECT_TRUE(wait_for_text(dir / "owner.log", "serving", std::chrono::seconds(30)))
      << read_file(dir / "owner.log");
  Process replay = g.replay({"--report", dir / "report.json"});
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::vector<std::string> args = {"--db", dir / "second.db", "--domain", std::to_string(g.domain)};
  args.insert(args.end(), extra.begin(), extra.end());
  return {std::move(replay), Process(bin("pom_memory_owner"), args, dir / "second.log")};
}

TEST(SecondOwner, IsRefusedNamingTheFirstWhichKeepsServing) {
  reference();
  TempDir dir("second_owner");
  Graph g(kDomainRefused, dir / "owner.db", dir.path.string());
  auto [replay, second] = replay_and_second_owner(g, dir, {});
  EXPECT_EQ(second.wait(std::chrono::seconds(30)), 5) << read_file(dir / "second.log");
  const std::string why = read_file(dir / "second.log");
  EXPECT_NE(why.find("another memory owner holds domain 80"), std::string::npos) << why;
  EXPECT_NE(why.find("pid " + std::to_string(g.owner.pid())), std::string::npos) << why;
  EXPECT_NE(why.find("on host "), std::string::npos) << why;
  EXPECT_NE(why.find(g.db), std::string::npos) << why;
  EXPECT_FALSE(fs::exists(dir / "second.db")) << "the refused owner opened its database";
  EXPECT_TRUE(g.owner.running());
  expect_complete_replay(g, replay, dir);
}

TEST(SecondOwner, WithoutAClaimWindowStillGivesWay) {
  reference();
  TempDir dir("no_window_owner");
  Graph g(kDomainMissed, dir / "owner.db", dir.path.string());
  // No claim window: it goes on to open its database at once, and gives way when it checks
  // again before serving (or, had it served first, at its first turn once it sees the first:
  // claim_test covers that rule).
  auto [replay, second] = replay_and_second_owner(g, dir, {"--claim-ms", "0"});
  EXPECT_EQ(second.wait(std::chrono::seconds(30)), 5) << read_file(dir / "second.log");
  EXPECT_NE(read_file(dir / "second.log").find("gives way"), std::string::npos)
      << read_file(dir / "second.log");
  expect_complete_replay(g, replay, dir);
}

TEST(SecondOwner, TwoStartedAtTheSameInstantResolveToExactlyOne) {
  reference();
  TempDir dir("owners_together");
  const std::string d = std::to_string(kDomainTogether);
  Graph g(kDomainTogether, dir / "a.db", dir.path.string(), /*with_owner=*/false);
  Process b;
  g.owner.start(bin("pom_memory_owner"), {"--db", dir / "a.db", "--domain", d}, dir / "owner.log");
  b.start(bin("pom_memory_owner"), {"--db", dir / "b.db", "--domain", d}, dir / "b.log");
  // Within the claim windows one gives way.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (g.owner.running() && b.running() && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::seconds(3));  // and the other stays
  const bool a_up = g.owner.running(), b_up = b.running();
  ASSERT_NE(a_up, b_up) << "owner a " << (a_up ? "runs" : "exited") << ", owner b "
                        << (b_up ? "runs" : "exited") << "\n"
                        << read_file(dir / "owner.log") << read_file(dir / "b.log");
  Process& loser = a_up ? b : g.owner;
  const std::string loser_log = read_file(a_up ? dir / "b.log" : dir / "owner.log");
  EXPECT_EQ(loser.wait(std::chrono::seconds(0)), 5) << loser_log;
  EXPECT_NE(loser_log.find("pid " + std::to_string(a_up ? g.owner.pid() : b.pid())),
            std::string::npos)
      << loser_log;
  EXPECT_FALSE(fs::exists(a_up ? dir / "b.db" : dir / "a.db"));
  // The one left serves the pipeline.
  if (!a_up) {
    g.owner = std::move(b);
    g.db = dir / "b.db";
  }
  Process replay = g.replay({"--report", dir / "report.json"});
  expect_complete_replay(g, replay, dir);
}

}  // namespace
}  // namespace pom::test
