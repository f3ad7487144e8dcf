// A lossless replay of the demo scene through all the nodes (separate processes over DDS on
// loopback) gives the same memory, object for object, as pom_offline on the same data; a late
// joiner on pom/object receives the whole memory. A relations node that starts after reid's
// first ack (a slow secure handshake, a restart) still answers that frame: the ack it never saw
// comes again (docs/protocol.md, "Resend with idempotent update ids").
#include <dds/dds.h>

#include "convert.hpp"
#include "dds.hpp"
#include "graph_fixture.hpp"
#include "node.hpp"

namespace pom::test {
namespace {

constexpr int kDomain = 21;
constexpr int kDomainLateRelations = 25;

TEST(LosslessReplay, EqualsOfflineObjectForObjectAndLateJoinerGetsTheMemory) {
  const Reference& ref = reference();
  TempDir dir("lossless");
  Graph g(kDomain, dir / "owner.db", dir.path.string());
  Process replay = g.replay();
  ASSERT_EQ(replay.wait(std::chrono::seconds(120)), 0) << read_file(dir / "replay.log");
  const std::string report = read_file(dir / "replay.log");
  EXPECT_NE(report.find("0 rejected"), std::string::npos) << report;

  // Late joiner: a new participant reads the transient-local object topic.
  {
    setenv("CYCLONEDDS_URI", "file://" POM_SOURCE_DIR "/config/dds.xml", 1);
    node::Participant p(kDomain);
    node::Topic t(p, &pom_msgs_ObjectEntry_desc, node::topics::kObject, node::QosProfile::kState);
    node::Reader<pom_msgs_ObjectEntry> r(p, t);
    std::map<ObjectId, std::string> got;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (got.size() < 7 && std::chrono::steady_clock::now() < end) {
      r.take([&](const pom_msgs_ObjectEntry& m, const dds_sample_info_t&) {
        got[m.id] = node::str(m.fields.category);
      });
      dds_sleepfor(DDS_MSECS(20));
    }
    const MemorySnapshot offline = StoreReader(ref.offline_db).load();
    ASSERT_EQ(got.size(), offline.entries.size());
    for (const ObjectEntry& e : offline.entries) EXPECT_EQ(got[e.id], e.category);
  }
  g.stop();
  expect_same_memory(StoreReader(g.db).load(), StoreReader(ref.offline_db).load());
}

TEST(LosslessReplay, ARelationsNodeStartedAfterReidsFirstAckStillAnswersIt) {
  const Reference& ref = reference();
  TempDir dir("late_relations");
  Graph g(kDomainLateRelations, dir / "owner.db", dir.path.string());
  g.relations.stop();
  Process replay = g.replay();
  // Frame 0's reid update applied, with nobody there to take its ack.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  std::uint64_t version = 0;
  while (version == 0 && replay.running() && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    try {
      version = StoreReader(g.db).load().version;
    } catch (const std::exception&) {  // being created
    }
  }
  ASSERT_GT(version, 0u) << read_file(dir / "replay.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  g.relations.start(bin("pom_relations"), {"--domain", std::to_string(kDomainLateRelations)},
                    dir / "relations_late.log", g.env);
  ASSERT_EQ(replay.wait(std::chrono::seconds(120)), 0)
      << read_file(dir / "replay.log") << read_file(dir / "reid.log");
  EXPECT_NE(read_file(dir / "replay.log").find("0 rejected"), std::string::npos);
  EXPECT_NE(read_file(dir / "reid.log").find("no relations update for frame 0"), std::string::npos)
      << read_file(dir / "reid.log");
  g.stop();
  expect_same_memory(StoreReader(g.db).load(), StoreReader(ref.offline_db).load());
}

}  // namespace
}  // namespace pom::test
