// Kill -9 of the memory owner in the middle of a lossless replay, then a restart from its
// SQLite file: no acked update is lost, no batch is half applied, the run completes, and the
// memory equals the offline run's.
#include <sqlite3.h>

#include <thread>

#include "graph_fixture.hpp"

namespace pom::test {
namespace {

std::uint64_t version_in(const std::string& db) {
  sqlite3* h = nullptr;
  std::uint64_t v = 0;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(h, "SELECT value FROM meta WHERE key = 'memory_version'", -1, &s,
                           nullptr) == SQLITE_OK &&
        sqlite3_step(s) == SQLITE_ROW) {
      v = std::stoull(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)));
    }
    sqlite3_finalize(s);
  }
  sqlite3_close(h);
  return v;
}

TEST(OwnerRestart, KillNineMidReplayLosesNothing) {
  const Reference& ref = reference();
  TempDir dir("owner_restart");
  Graph g(22, dir / "owner.db", dir.path.string());
  Process replay = g.replay({"--timeout", "30"});
  // Let a third of the run through, then kill the owner without warning.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (version_in(g.db) < 30 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const std::uint64_t at_kill = version_in(g.db);
  ASSERT_GE(at_kill, 30u) << read_file(dir / "replay.log");
  g.owner.kill9();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const std::uint64_t after_kill = version_in(g.db);
  EXPECT_GE(after_kill, at_kill);  // everything committed before the kill is still there
  g.start_owner();
  ASSERT_EQ(replay.wait(std::chrono::seconds(120)), 0) << read_file(dir / "replay.log");
  g.stop();
  // The restarted owner reloaded what it had acked before the kill.
  const std::string log = read_file(dir / "owner.log");
  const auto second = log.find("serving", log.find("serving") + 1);
  ASSERT_NE(second, std::string::npos) << log;
  EXPECT_NE(log.substr(second, 10), "serving 0 ") << log;
  expect_same_memory(StoreReader(g.db).load(), StoreReader(ref.offline_db).load());
}

}  // namespace
}  // namespace pom::test
