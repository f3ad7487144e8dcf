// One writer per database (docs/protocol.md, One owner per database): an open ObjectStore holds
// the file's StoreLock; a second one is refused naming the holder, in this process as in
// another; a holder killed by SIGKILL blocks nothing; readers read beside the writer.

#include "pom/memory/store_lock.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "pom/memory/errors.hpp"
#include "pom/memory/object_store.hpp"
#include "pom/memory/store_reader.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

// A batch of one new object `id` in frame `frame` at memory version `version`.
PreparedUpdate one_object(ObjectId id, FrameId frame, std::uint64_t version) {
  PreparedUpdate p;
  p.update_id = "reid-" + std::to_string(frame);
  p.new_version = version;
  p.next_id = id + 1;
  ObjectEntry e;
  e.id = id;
  e.category = "mug";
  e.category_votes = {{"mug", 1}};
  e.box = {{0, 0, 0}, {0.1, 0.1, 0.1}};
  e.revision = 1;
  p.upserts = {e};
  FrameRecord f;
  f.frame_id = frame;
  f.stamp = frame * 1'000'000'000LL;
  f.visible_ids = {id};
  p.frame = f;
  return p;
}

// The message of the StoreError `open` throws ("" when it throws none).
template <typename F>
std::string refusal(F open) {
  try {
    open();
  } catch (const StoreError& e) {
    return e.what();
  }
  return "";
}

TEST(StoreLock, SecondStoreInTheSameProcessIsRefusedNamingThisProcess) {
  TempDir dir("store_lock");
  const std::string path = dir / "memory.db";
  {
    ObjectStore first(path);
    first.commit(one_object(0, 0, 1));
    EXPECT_TRUE(fs::exists(path + ".lock"));
    const std::string msg = refusal([&] { ObjectStore second(path); });
    const std::string pid = "held by pid " + std::to_string(::getpid());
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(pid + " (store_lock_test), this process"), std::string::npos) << msg;
    // The same file by another spelling of its path, and through a symbolic link to its folder.
    EXPECT_NE(refusal([&] { ObjectStore s(dir / "./memory.db"); }).find(pid), std::string::npos);
    fs::create_directory_symlink(dir.path, dir / "link");
    EXPECT_NE(refusal([&] { ObjectStore s(dir / "link/memory.db"); }).find(pid), std::string::npos);
    // Nothing the refused stores did reached the file.
    EXPECT_EQ(first.load().version, 1u);
    first.commit(one_object(1, 1, 2));
  }
  EXPECT_FALSE(fs::exists(path + ".lock"));  // removed by the holder when it let go
  ObjectStore again(path);                   // the lock is free
  EXPECT_EQ(again.load().version, 2u);
  // An in-memory store has no file and no lock.
  ObjectStore a(":memory:");
  ObjectStore b(":memory:");
}

TEST(StoreLock, ReadersReadBesideTheWriter) {
  TempDir dir("store_lock");
  const std::string path = dir / "memory.db";
  ObjectStore writer(path);
  writer.commit(one_object(0, 0, 1));
  StoreReader reader(path);  // WAL: readers need no lock and block nothing
  EXPECT_EQ(reader.load().entries.size(), 1u);
  writer.commit(one_object(1, 1, 2));
  EXPECT_EQ(reader.load().entries.size(), 2u);
  EXPECT_EQ(reader.memory_version(), 2u);
}

TEST(StoreLock, AnotherProcessIsRefusedAndItsDeathBySigkillFreesTheLock) {
  TempDir dir("store_lock");
  const std::string path = dir / "memory.db";
  { ObjectStore(path).commit(one_object(0, 0, 1)); }
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {  // the holder: opens the store, says so, and waits to be killed
    ::close(ready[0]);
    try {
      ObjectStore held(path);
      const char ok = 'k';
      if (::write(ready[1], &ok, 1) != 1) ::_exit(2);
      for (;;) ::pause();
    } catch (...) {
      ::_exit(3);
    }
  }
  ::close(ready[1]);
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1) << "the holder did not open the store";
  ::close(ready[0]);

  const std::string msg = refusal([&] { ObjectStore second(path); });
  EXPECT_NE(msg.find("held by pid " + std::to_string(child) + " (store_lock_test)"),
            std::string::npos)
      << msg;
  EXPECT_EQ(msg.find("this process"), std::string::npos) << msg;
  // Replacing the held file is refused the same way, and the file is left as it was.
  EXPECT_NE(refusal([&] {
              ObjectStore s(path, ObjectStore::OpenMode::kReplace);
            }).find("held by pid " + std::to_string(child)),
            std::string::npos);
  EXPECT_EQ(StoreReader(path).load().version, 1u);

  ::kill(child, SIGKILL);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status));
  // The killed holder could not remove its lock file: what it wrote is still there, and it
  // does not block the next writer.
  ASSERT_TRUE(fs::exists(path + ".lock"));
  std::ifstream stale(path + ".lock");
  std::string stale_pid;
  stale >> stale_pid;
  EXPECT_EQ(stale_pid, std::to_string(child));
  ObjectStore restarted(path);
  restarted.commit(one_object(1, 1, 2));
  EXPECT_EQ(restarted.load().version, 2u);
}

TEST(StoreLock, OpenModesDecideWhatHappensToAnExistingMemory) {
  TempDir dir("store_lock");
  const std::string path = dir / "memory.db";
  EXPECT_FALSE(ObjectStore::exists(path));
  { ObjectStore(path, ObjectStore::OpenMode::kCreateNew).commit(one_object(0, 0, 1)); }
  EXPECT_TRUE(ObjectStore::exists(path));
  // kCreateNew refuses it and changes nothing.
  const auto size = fs::file_size(path);
  const std::string msg = refusal([&] { ObjectStore s(path, ObjectStore::OpenMode::kCreateNew); });
  EXPECT_NE(msg.find("already holds a memory"), std::string::npos) << msg;
  EXPECT_EQ(fs::file_size(path), size);
  EXPECT_FALSE(fs::exists(path + ".lock"));
  // kOpenOrCreate continues it; kReplace starts empty.
  { EXPECT_EQ(ObjectStore(path).load().entries.size(), 1u); }
  ObjectStore replaced(path, ObjectStore::OpenMode::kReplace);
  const MemorySnapshot empty = replaced.load();
  EXPECT_TRUE(empty.entries.empty());
  EXPECT_EQ(empty.version, 0u);
}

}  // namespace
}  // namespace pom
