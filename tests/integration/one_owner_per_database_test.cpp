// One owner per database (docs/protocol.md): while pom_memory_owner has its file open, a second
// pom_memory_owner, pom_offline --resume and pom_offline --overwrite on the same file exit
// non-zero naming the holder's pid, and the file keeps what the owner wrote; an owner killed by
// SIGKILL leaves a lock file that does not block its restart. DDS domains 75 and 76.
#include <filesystem>

#include "graph_fixture.hpp"

namespace pom::test {
namespace {

using namespace std::chrono_literals;

TEST(OneOwnerPerDatabase, SecondWriterRefusesNamingTheHoldersPid) {
  const Reference& ref = reference();
  TempDir dir("one_owner");
  const std::string db = dir / "memory.db";
  fs::copy_file(ref.offline_db, db);  // a memory with objects, as an owner would hold
  const std::string before = read_file(db);
  Process owner(bin("pom_memory_owner"), {"--db", db, "--domain", "75"}, dir / "owner.log");
  ASSERT_TRUE(wait_for_text(dir / "owner.log", "serving", 20s)) << read_file(dir / "owner.log");
  const std::string holder =
      "is held by pid " + std::to_string(owner.pid()) + " (pom_memory_owner)";

  // On another domain: on the same one the domain's claim refuses it first (exit 5).
  Process second(bin("pom_memory_owner"), {"--db", db, "--domain", "71"}, dir / "second.log");
  EXPECT_EQ(second.wait(30s), 1) << read_file(dir / "second.log");
  EXPECT_NE(read_file(dir / "second.log").find(db + " " + holder), std::string::npos)
      << read_file(dir / "second.log");

  for (const char* mode : {"--resume", "--overwrite"}) {
    SCOPED_TRACE(mode);
    const std::string log = dir / (std::string("offline") + mode + ".log");
    EXPECT_EQ(run(bin("pom_offline"), {"--dataset", ref.dataset, "--out", dir.str(), mode}, log),
              1);
    EXPECT_NE(read_file(log).find(holder), std::string::npos) << read_file(log);
  }
  EXPECT_TRUE(owner.running());
  EXPECT_EQ(read_file(db), before);  // --overwrite deleted nothing
  EXPECT_EQ(owner.stop(), 0);
  EXPECT_FALSE(fs::exists(db + ".lock"));  // a clean stop removes the lock file
  expect_same_memory(StoreReader(db).load(), StoreReader(ref.offline_db).load());
}

TEST(OneOwnerPerDatabase, SigkilledOwnersLockDoesNotBlockItsRestart) {
  const Reference& ref = reference();
  TempDir dir("one_owner");
  const std::string db = dir / "memory.db";
  fs::copy_file(ref.offline_db, db);
  Process owner(bin("pom_memory_owner"), {"--db", db, "--domain", "76"}, dir / "owner.log");
  ASSERT_TRUE(wait_for_text(dir / "owner.log", "serving", 20s)) << read_file(dir / "owner.log");
  const pid_t killed = owner.pid();
  owner.kill9();
  ASSERT_TRUE(fs::exists(db + ".lock"));  // left behind, naming the dead process
  EXPECT_EQ(read_file(db + ".lock"), std::to_string(killed) + " pom_memory_owner\n");

  Process restarted(bin("pom_memory_owner"), {"--db", db, "--domain", "76"}, dir / "again.log");
  ASSERT_TRUE(wait_for_text(dir / "again.log", "serving", 20s)) << read_file(dir / "again.log");
  EXPECT_TRUE(restarted.running());
  EXPECT_EQ(read_file(db + ".lock"), std::to_string(restarted.pid()) + " pom_memory_owner\n");
  EXPECT_EQ(restarted.stop(), 0);
  expect_same_memory(StoreReader(db).load(), StoreReader(ref.offline_db).load());
}

}  // namespace
}  // namespace pom::test
