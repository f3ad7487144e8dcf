// A memory.db that breaks the store's rules (docs/protocol.md, What the store checks on load) is
// refused by everything that loads one: pom_memory_owner and pom_tool_server exit 1 naming the
// table, the row and the column (they neither crash nor start empty), pom_offline --resume the
// same, and the file is left byte for byte as it was. DDS domains 77 and 78.
#include <sqlite3.h>

#include <filesystem>

#include "graph_fixture.hpp"

namespace pom::test {
namespace {

using namespace std::chrono_literals;

// The reference memory (pom_offline over the demo scene) in `dir`, with a text where the first
// object's min_x belongs, as a hand edit would leave it. Returns the path.
std::string corrupt_copy(const TempDir& dir, ObjectId* id) {
  const std::string db = dir / "memory.db";
  fs::copy_file(reference().offline_db, db);
  *id = StoreReader(db).load().entries.front().id;
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  const std::string sql =
      "UPDATE object_details SET min_x = 'abc' WHERE object_id = " + std::to_string(*id);
  EXPECT_EQ(sqlite3_exec(h, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(h);  // the last connection: checkpointed into the file, no WAL left
  return db;
}

void expect_names_the_cell(const std::string& log, ObjectId id) {
  for (const std::string& w : {std::string("table object_details"), "object " + std::to_string(id),
                               std::string("column min_x"), std::string("TEXT 'abc'")}) {
    EXPECT_NE(log.find(w), std::string::npos) << "'" << w << "' not in:\n" << log;
  }
}

TEST(CorruptStore, OwnerExitsNamingTheBadCell) {
  TempDir dir("corrupt_store");
  ObjectId id = -1;
  const std::string db = corrupt_copy(dir, &id);
  const std::string before = read_file(db);
  Process owner(bin("pom_memory_owner"), {"--db", db, "--domain", "77"}, dir / "owner.log");
  EXPECT_EQ(owner.wait(30s), 1) << read_file(dir / "owner.log");
  const std::string log = read_file(dir / "owner.log");
  EXPECT_NE(log.find("fatal: "), std::string::npos) << log;
  EXPECT_EQ(log.find("serving"), std::string::npos) << log;  // it did not start empty
  expect_names_the_cell(log, id);
  EXPECT_EQ(read_file(db), before);
  EXPECT_FALSE(fs::exists(db + ".lock"));
}

TEST(CorruptStore, ToolServerExitsNamingTheBadCell) {
  TempDir dir("corrupt_store");
  ObjectId id = -1;
  const std::string db = corrupt_copy(dir, &id);
  const std::string before = read_file(db);
  Process server(bin("pom_tool_server"),
                 {"--domain", "78", "--store", db, "--port", "0", "--port-file", dir / "port"},
                 dir / "server.log");
  EXPECT_EQ(server.wait(30s), 1) << read_file(dir / "server.log");
  const std::string log = read_file(dir / "server.log");
  EXPECT_NE(log.find("fatal: "), std::string::npos) << log;
  expect_names_the_cell(log, id);
  EXPECT_FALSE(fs::exists(dir / "port"));  // it never served
  EXPECT_EQ(read_file(db), before);
}

TEST(CorruptStore, OfflineResumeRefusesIt) {
  TempDir dir("corrupt_store");
  ObjectId id = -1;
  const std::string db = corrupt_copy(dir, &id);
  const std::string before = read_file(db);
  EXPECT_EQ(run(bin("pom_offline"),
                {"--dataset", reference().dataset, "--out", dir.str(), "--resume", "--quiet"},
                dir / "offline.log"),
            1);
  const std::string log = read_file(dir / "offline.log");
  expect_names_the_cell(log, id);
  EXPECT_EQ(read_file(db), before);
  EXPECT_FALSE(fs::exists(dir / "memory.json"));
}

}  // namespace
}  // namespace pom::test
