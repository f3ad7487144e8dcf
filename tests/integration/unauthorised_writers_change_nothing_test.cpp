// DDS Security (docs/security.md): the node graph with each node's identity from
// launch_scripts/make_certs.sh builds the memory pom_offline builds, and then nobody else can
// change it. An unauthenticated participant, a participant whose certificate comes from another
// CA, and a node with the relations identity writing reid's topic or pom/object all fail, the
// last at once ("Not Allowed By Security"); the memory is what it was, to the version. The same
// removal written by the reid identity is applied, so the refused updates were valid ones.
#include <nlohmann/json.hpp>

#include "convert.hpp"
#include "dds.hpp"
#include "graph_fixture.hpp"
#include "security.hpp"
#include "topic_registry.hpp"

namespace pom::test {
namespace {

using namespace pom::node;

constexpr int kDomain = 90;

//! Runs launch_scripts/make_certs.sh into `dir` (with `extra` options); its exit code.
int make_certs(const std::string& dir, const std::string& log,
               const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {dir};
  args.insert(args.end(), extra.begin(), extra.end());
  return run(POM_SOURCE_DIR "/launch_scripts/make_certs.sh", args, log);
}

//! Writes a reid update removing `victim` at its current revision (what the injectors try).
void write_removal(const Writer<pom_msgs_MemoryUpdate>& w, const std::string& update_id,
                   const ObjectEntry& victim) {
  MemoryUpdate u;
  u.update_id = update_id;
  u.role = Role::kReid;
  MemoryOp op;
  op.kind = OpKind::kRemove;
  op.object_id = victim.id;
  op.base_revision = victim.reid_revision;
  u.ops = {op};
  Msg<pom_msgs_MemoryUpdate> m(&pom_msgs_MemoryUpdate_desc);
  to_msg(u, -1, 0, *m);
  w.write(*m);
}

//! Writes an object entry with a 100 m box, as a forged pom/object sample.
void write_forged_entry(const Writer<pom_msgs_ObjectEntry>& w) {
  ObjectEntry e;
  e.id = 4242;
  e.category = "INJECTED";
  e.box.min = Eigen::Vector3d(0, 0, 0);
  e.box.max = Eigen::Vector3d(100, 100, 100);
  Msg<pom_msgs_ObjectEntry> m(&pom_msgs_ObjectEntry_desc);
  to_msg(e, 1u << 30, *m);
  w.write(*m);
}

//! Whether creating a writer of `T` on `topic` with this process's identity is refused.
template <typename T>
std::string writer_refusal(const Participant& p, const char* topic) {
  try {
    Writer<T> w(p, make_topic(p, topic));
    return "";
  } catch (const DdsError& e) {
    return e.what();
  }
}

TEST(Security, OnlyGrantedWritersChangeTheMemory) {
  const Reference& ref = reference();
  TempDir dir("security");
  const std::string certs = dir / "certs", foreign = dir / "foreign";
  ASSERT_EQ(make_certs(certs, dir / "certs.log"), 0) << read_file(dir / "certs.log");
  ASSERT_EQ(make_certs(foreign, dir / "foreign.log"), 0) << read_file(dir / "foreign.log");

  // The secure graph: every node and the replay authenticate with their own identity.
  Graph g(kDomain, dir / "owner.db", dir.path.string(), true,
          {{"POM_SECURITY", "on"}, {"POM_SECURITY_DIR", certs}});
  {
    Process replay = g.replay({"--report", dir / "report.json"});
    ASSERT_EQ(replay.wait(std::chrono::seconds(120)), 0) << read_file(dir / "replay.log");
  }
  const nlohmann::json report = nlohmann::json::parse(read_file(dir / "report.json"));
  EXPECT_EQ(report["acked"], 74) << report.dump();
  const MemorySnapshot before = StoreReader(g.db).load();
  expect_same_memory(before, StoreReader(ref.offline_db).load());
  ASSERT_FALSE(before.entries.empty());
  const ObjectEntry victim = before.entries.front();

  setenv("CYCLONEDDS_URI", "file://" POM_SOURCE_DIR "/config/dds.xml", 1);
  // `who` tries to remove an object and, when its own documents let it make the writer (the
  // unauthenticated one), to forge an entry.
  const auto inject = [&](const char* who, bool forge) {
    SCOPED_TRACE(who);
    Participant p(kDomain);
    Writer<pom_msgs_MemoryUpdate> updates(p, make_topic(p, topics::kMemoryUpdateReid));
    // The owner's reader never matches: the handshake fails, or never starts.
    EXPECT_FALSE(updates.wait_for_readers(1, std::chrono::seconds(3)));
    write_removal(updates, std::string("injected/") + who, victim);
    if (forge) {
      Writer<pom_msgs_ObjectEntry> objects(p, make_topic(p, topics::kObject));
      EXPECT_EQ(objects.matched(), 0);
      write_forged_entry(objects);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  };
  set_process_security(std::nullopt);
  inject("unauthenticated", true);
  set_process_security(security_files(foreign, "reid"));
  inject("another CA's reid", false);

  // The relations identity: its own topic is granted and matches the owner; reid's topic and
  // the owner's topics are refused when the writer is made.
  set_process_security(security_files(certs, "relations"));
  {
    Participant p(kDomain);
    Writer<pom_msgs_MemoryUpdate> own(p, make_topic(p, topics::kMemoryUpdateRelations));
    EXPECT_TRUE(own.wait_for_readers(1, std::chrono::seconds(20)));
    for (const char* topic : {topics::kMemoryUpdateReid, topics::kMemoryUpdateState}) {
      const std::string why = writer_refusal<pom_msgs_MemoryUpdate>(p, topic);
      EXPECT_NE(why.find(std::string("create writer on ") + topic), std::string::npos) << why;
      EXPECT_NE(why.find("Not Allowed By Security"), std::string::npos) << why;
    }
    EXPECT_NE(writer_refusal<pom_msgs_ObjectEntry>(p, topics::kObject), "");
    EXPECT_NE(writer_refusal<pom_msgs_UpdateAck>(p, topics::kUpdateAck), "");
    EXPECT_NE(writer_refusal<pom_msgs_Claim>(p, topics::kOwner), "");
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const MemorySnapshot after = StoreReader(g.db).load();
  expect_same_memory(after, before);
  EXPECT_EQ(read_file(dir / "owner.log").find("injected/"), std::string::npos)
      << "the owner saw an injected update:\n"
      << read_file(dir / "owner.log");

  // The same removal with reid's identity is applied: the refused ones were valid updates.
  set_process_security(security_files(certs, "reid"));
  {
    Participant p(kDomain);
    Writer<pom_msgs_MemoryUpdate> updates(p, make_topic(p, topics::kMemoryUpdateReid));
    ASSERT_TRUE(updates.wait_for_readers(1, std::chrono::seconds(20)));
    write_removal(updates, "granted/remove", victim);
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (StoreReader(g.db).load().version == before.version &&
           std::chrono::steady_clock::now() < end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  set_process_security(std::nullopt);
  g.stop();
  const MemorySnapshot granted = StoreReader(g.db).load();
  EXPECT_EQ(granted.version, before.version + 1);
  EXPECT_EQ(granted.entries.size() + 1, before.entries.size());
  for (const ObjectEntry& e : granted.entries) EXPECT_NE(e.id, victim.id);
  if (granted.version != before.version + 1) ADD_FAILURE() << read_file(dir / "owner.log");
}

// make_certs.sh --if-missing leaves a complete set alone; other options remake the documents
// and keep the CA; each role's permissions grant it its own topics only.
TEST(MakeCerts, IsIdempotentAndGrantsEachRoleItsTopics) {
  TempDir dir("make_certs");
  const std::string certs = dir / "certs";
  ASSERT_EQ(make_certs(certs, dir / "1.log"), 0) << read_file(dir / "1.log");
  const std::string ca = read_file(certs + "/ca.pem");
  const std::string reid_cert = read_file(certs + "/reid/cert.pem");
  const std::string governance = read_file(certs + "/governance.p7s");
  ASSERT_EQ(make_certs(certs, dir / "2.log", {"--if-missing"}), 0) << read_file(dir / "2.log");
  EXPECT_EQ(read_file(dir / "2.log"), "") << "a complete set was remade";
  EXPECT_EQ(read_file(certs + "/governance.p7s"), governance);

  ASSERT_EQ(make_certs(certs, dir / "3.log", {"--if-missing", "--streams", "encrypt"}), 0)
      << read_file(dir / "3.log");
  EXPECT_EQ(read_file(certs + "/ca.pem"), ca);
  EXPECT_EQ(read_file(certs + "/reid/cert.pem"), reid_cert) << "a valid identity was remade";
  const std::string encrypting = read_file(certs + "/governance.p7s");
  EXPECT_NE(encrypting.find("<topic_expression>pom/frame</topic_expression>"), std::string::npos);
  EXPECT_NE(encrypting.find("ENCRYPT"), std::string::npos);
  EXPECT_EQ(governance.find("ENCRYPT"), std::string::npos);

  const std::string reid = read_file(certs + "/reid/permissions.p7s");
  EXPECT_NE(reid.find("<subject_name>CN=reid,O=POM,C=XX</subject_name>"), std::string::npos);
  EXPECT_NE(reid.find("<topic>pom/memory_update/reid</topic>"), std::string::npos);
  EXPECT_EQ(reid.find("<topic>pom/object</topic>"), std::string::npos);
  EXPECT_EQ(reid.find("pom/memory_update/relations"), std::string::npos);
  const std::string owner = read_file(certs + "/memory_owner/permissions.p7s");
  EXPECT_NE(owner.find("<topic>pom/object</topic>"), std::string::npos);
  EXPECT_EQ(owner.find("pom/memory_update/"), std::string::npos);

  EXPECT_NE(make_certs(certs, dir / "4.log", {"--streams", "loud"}), 0);
  EXPECT_NE(read_file(dir / "4.log").find("not none, sign or encrypt"), std::string::npos);
}

// A node started with security on and no certificates says which file is missing and how to
// make it, and exits non-zero without joining the domain.
TEST(Security, MissingCertificatesAreNamed) {
  TempDir dir("no_certs");
  Process reid(bin("pom_reid"), {"--domain", std::to_string(kDomain)}, dir / "reid.log",
               {{"POM_SECURITY", "on"}, {"POM_SECURITY_DIR", dir / "nowhere"}});
  const auto code = reid.wait(std::chrono::seconds(20));
  ASSERT_TRUE(code.has_value());
  EXPECT_NE(*code, 0);
  const std::string log = read_file(dir / "reid.log");
  EXPECT_NE(log.find(dir / "nowhere" + std::string("/ca.pem")), std::string::npos) << log;
  EXPECT_NE(log.find("pom_make_certs"), std::string::npos) << log;
}

}  // namespace
}  // namespace pom::test
