// A rogue publisher on the bus: a NaN pose, an image of the wrong size, a mask out of bounds, a
// huge sequence, an operation from a role that does not own the field, an update on another
// role's topic, an update of an object that does not exist. Each is rejected with a reason, counted
// in Health, and changes nothing.
#include <algorithm>
#include <thread>

#include "convert.hpp"
#include "dds.hpp"
#include "graph_fixture.hpp"
#include "node.hpp"
#include "pom/io/dataset.hpp"

namespace pom::test {
namespace {

constexpr int kDomain = 23;
using namespace pom::node;

TEST(HostileInput, IsRejectedCountedAndChangesNothing) {
  const Reference& ref = reference();
  TempDir dir("hostile");
  Graph g(kDomain, dir / "owner.db", dir.path.string());
  {
    Process replay = g.replay({"--max-frames", "20"});
    ASSERT_EQ(replay.wait(std::chrono::seconds(60)), 0) << read_file(dir / "replay.log");
  }
  setenv("CYCLONEDDS_URI", "file://" POM_SOURCE_DIR "/config/dds.xml", 1);
  Participant p(kDomain);
  Topic t_frame = make_topic(p, topics::kFrame);
  Topic t_update = make_topic(p, topics::kMemoryUpdateReid);
  Topic t_relations = make_topic(p, topics::kMemoryUpdateRelations);
  Topic t_ack = make_topic(p, topics::kUpdateAck);
  Topic t_health = make_topic(p, topics::kHealth);
  Writer<pom_msgs_Frame> frames(p, t_frame);
  Writer<pom_msgs_MemoryUpdate> updates(p, t_update);
  Writer<pom_msgs_MemoryUpdate> relation_updates(p, t_relations);
  Reader<pom_msgs_UpdateAck> acks(p, t_ack);
  Reader<pom_msgs_Health> health(p, t_health);
  ASSERT_TRUE(frames.wait_for_readers(3, std::chrono::seconds(10)));
  ASSERT_TRUE(updates.wait_for_readers(1, std::chrono::seconds(10)));
  ASSERT_TRUE(relation_updates.wait_for_readers(1, std::chrono::seconds(10)));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const MemorySnapshot before = StoreReader(g.db).load();

  const Dataset ds = Dataset::open(ref.dataset);
  FrameInput good = ds.load(30);
  int sent = 0;
  auto send_frame = [&](auto corrupt) {
    Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
    good.frame_id = 1000 + sent++;
    to_msg(good, *m);
    corrupt(*m);
    frames.write(*m);
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
  };
  send_frame([](pom_msgs_Frame& m) { m.pose.tx = std::nan(""); });            // NaN pose
  send_frame([](pom_msgs_Frame& m) { m.depth.width = 100; });                 // wrong size
  send_frame([](pom_msgs_Frame& m) { m.detections._buffer[0].x = 100000; });  // mask out of bounds
  send_frame([](pom_msgs_Frame& m) {                                          // huge sequence
    for (std::uint32_t i = 0; i < m.detections._length; ++i) {  // what the old items own
      dds_free(m.detections._buffer[i].category);
      dds_free(m.detections._buffer[i].mask.data._buffer);
    }
    dds_free(m.detections._buffer);
    const std::uint32_t n = 100000;
    m.detections._buffer =
        static_cast<pom_msgs_Detection*>(dds_alloc(sizeof(pom_msgs_Detection) * n));
    std::memset(m.detections._buffer, 0, sizeof(pom_msgs_Detection) * n);
    for (std::uint32_t i = 0; i < n; ++i) {
      m.detections._buffer[i].category = dds_string_dup("x");
      m.detections._buffer[i].mask.data._release = true;
    }
    m.detections._length = m.detections._maximum = n;
  });

  // Memory updates the owner must refuse.
  auto send_update = [&](const std::string& id, Role role, MemoryOp op, Role topic) {
    MemoryUpdate u;
    u.update_id = id;
    u.role = role;
    u.ops = {op};
    Msg<pom_msgs_MemoryUpdate> m(&pom_msgs_MemoryUpdate_desc);
    to_msg(u, -1, 0, *m);
    (topic == Role::kReid ? updates : relation_updates).write(*m);
  };
  MemoryOp state;
  state.kind = OpKind::kSetState;
  state.object_id = before.entries.front().id;
  state.state = ObjectState::kInHand;
  state.entry.category = "x";
  // relations does not own STATE
  send_update("rogue/role", Role::kRelations, state, Role::kRelations);
  MemoryOp ghost;
  ghost.kind = OpKind::kUpdate;
  ghost.object_id = 9999;
  ghost.entry = before.entries.front();
  send_update("rogue/ghost", Role::kReid, ghost, Role::kReid);
  // A reid update on the relations topic: the topic, not the role byte, says who wrote it.
  send_update("rogue/topic", Role::kReid, ghost, Role::kRelations);
  MemoryOp nan_box = ghost;
  nan_box.object_id = before.entries.front().id;
  nan_box.base_revision = before.entries.front().reid_revision;
  nan_box.entry.box.max.x() = std::nan("");
  send_update("rogue/nan", Role::kReid, nan_box, Role::kReid);

  // Every counted node reports its count in its Health heartbeat (once a second, best effort):
  // wait until each of them has reported at least what it must have counted, and the owner has
  // answered the four updates, with one deadline for all.
  const std::map<std::string, std::uint64_t> expected = {
      {"lifting", 4}, {"reid", 4}, {"memory_owner", 4}};
  std::map<std::string, std::string> reasons;
  std::map<std::string, std::uint64_t> rejected;
  const auto all_reported = [&] {
    if (reasons.size() < 4) return false;
    for (const auto& [node, n] : expected) {
      const auto it = rejected.find(node);
      if (it == rejected.end() || it->second < n) return false;
    }
    return true;
  };
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!all_reported() && std::chrono::steady_clock::now() < end) {
    acks.take([&](const pom_msgs_UpdateAck& m, const dds_sample_info_t&) {
      const std::string id = str(m.update_id);
      if (id.rfind("rogue/", 0) == 0 && m.status == pom_msgs_ACK_REJECTED)
        reasons[id] = str(m.reason);
    });
    health.take([&](const pom_msgs_Health& m, const dds_sample_info_t&) {
      rejected[str(m.node)] = std::max(rejected[str(m.node)], m.rejected);
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_NE(reasons["rogue/role"].find("belongs to role state"), std::string::npos)
      << reasons["rogue/role"];
  EXPECT_NE(reasons["rogue/topic"].find("each role writes only its own topic"), std::string::npos)
      << reasons["rogue/topic"];
  EXPECT_NE(reasons["rogue/ghost"].find("no such object"), std::string::npos)
      << reasons["rogue/ghost"];
  EXPECT_NE(reasons["rogue/nan"].find("box"), std::string::npos) << reasons["rogue/nan"];
  for (const auto& [node, n] : expected) {
    EXPECT_GE(rejected[node], n) << node << " reported " << rejected[node] << "\n"
                                 << read_file(dir / (node == "memory_owner" ? "owner.log"
                                                                            : node + ".log"));
  }
  const std::string lifting_log = read_file(dir / "lifting.log");
  EXPECT_NE(lifting_log.find("translation is not finite"), std::string::npos) << lifting_log;
  EXPECT_NE(lifting_log.find("depth encoding"), std::string::npos) << lifting_log;
  EXPECT_NE(lifting_log.find("out of the"), std::string::npos) << lifting_log;
  EXPECT_NE(lifting_log.find("100000 detections"), std::string::npos) << lifting_log;
  // Every node is still up, and the memory is what it was.
  for (Process* n : {&g.owner, &g.detector, &g.lifting, &g.reid, &g.relations})
    EXPECT_TRUE(n->running());
  g.stop();
  const MemorySnapshot after = StoreReader(g.db).load();
  ASSERT_EQ(after.entries.size(), before.entries.size());
  for (std::size_t i = 0; i < after.entries.size(); ++i) {
    EXPECT_EQ(after.entries[i].box, before.entries[i].box);
    EXPECT_EQ(after.entries[i].state, before.entries[i].state);
    EXPECT_EQ(after.entries[i].revision, before.entries[i].revision);
  }
  EXPECT_EQ(after.frames.size(), before.frames.size());
}

}  // namespace
}  // namespace pom::test
