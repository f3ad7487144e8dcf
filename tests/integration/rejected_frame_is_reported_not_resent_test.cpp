// A frame the owner refuses does not stall a lossless replay (docs/protocol.md, "Rejected
// frames"): in a recording where two different frames carry frame id 5, the owner refuses the
// second ("frame 5 is already recorded"), relations passes that frame on as skipped, the replay
// counts it as rejected and goes on at once (no resend), and every other frame is in the
// memory. The refusal is counted in the Health of the owner, reid and relations, and recorded
// in the store.
#include <nlohmann/json.hpp>
#include <set>

#include "convert.hpp"
#include "dds.hpp"
#include "graph_fixture.hpp"
#include "raw_dds.hpp"
#include "recording.hpp"

namespace pom::test {
namespace {

constexpr int kDomain = 83;

//! `in` with the frame of id `from` renumbered `to` (its stamp and pixels stay).
void renumber_frame(const std::string& in, const std::string& out, FrameId from, FrameId to) {
  node::Participant p(kDomain);  // for the sertype only: nothing is published
  const node::TopicInfo& frame_topic = node::find_topic(node::topics::kFrame);
  const node::RawWriter codec(p, frame_topic);
  node::RecordingReader r(in);
  node::RecordingWriter w(out, {&frame_topic, &node::find_topic(node::topics::kNarration)},
                          {{"source", "test"}});
  node::RecordedEvent e;
  int renumbered = 0;
  while (r.next(e)) {
    if (e.topic == &frame_topic && !e.dispose) {
      node::Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
      ASSERT_TRUE(codec.deserialize(e.bytes.data(), e.bytes.size(), &*m));
      if (m->frame_id == from) {
        m->frame_id = to;
        e.bytes = codec.serialize(&*m);
        ++renumbered;
      }
    }
    w.write(*e.topic, e.dispose, e.stamp_us, e.bytes.data(), e.bytes.size());
  }
  w.close();
  ASSERT_EQ(renumbered, 1);
}

TEST(RejectedFrame, IsCountedReportedAndThePipelineMovesOn) {
  const Reference& ref = reference();
  TempDir dir("rejected_frame");
  ASSERT_EQ(run(bin("pom_record"), {"--import", ref.dataset, "--out", dir / "scene.lcm"},
                dir / "record.log"),
            0)
      << read_file(dir / "record.log");
  renumber_frame(dir / "scene.lcm", dir / "twice5.lcm", 6, 5);

  Graph g(kDomain, dir / "owner.db", dir.path.string());
  setenv("CYCLONEDDS_URI", "file://" POM_SOURCE_DIR "/config/dds.xml", 1);
  node::Participant p(kDomain);
  node::Topic t_health = node::make_topic(p, node::topics::kHealth);
  node::Reader<pom_msgs_Health> health(p, t_health);

  const auto t0 = std::chrono::steady_clock::now();
  Process replay(bin("pom_replay"),
                 {dir / "twice5.lcm", "--lossless", "--domain", std::to_string(kDomain),
                  "--timeout", "20", "--report", dir / "report.json"},
                 dir / "replay.log");
  ASSERT_EQ(replay.wait(std::chrono::seconds(120)), 0) << read_file(dir / "replay.log");
  std::cout << "replay took "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s\n";
  const nlohmann::json report = nlohmann::json::parse(read_file(dir / "report.json"));
  EXPECT_EQ(report["frames"], 74) << report.dump();
  EXPECT_EQ(report["acked"], 74) << report.dump();  // the refused frame is acked as such
  EXPECT_EQ(report["rejected"], 1) << report.dump();
  EXPECT_EQ(report["resent"], 0) << report.dump();  // no resend loop
  const std::string log = read_file(dir / "replay.log");
  EXPECT_NE(log.find("frame 5 (stamp"), std::string::npos) << log;
  EXPECT_NE(log.find("frame 5 is already recorded"), std::string::npos) << log;
  EXPECT_NE(log.find("(1 rejected)"), std::string::npos) << log;

  // Counted where it happened: refused by the owner, reid's update refused, relations skipped.
  std::map<std::string, pom_msgs_Health> last;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  auto counted = [&] {
    return last.count("memory_owner") && last.at("memory_owner").rejected >= 1 &&
           last.count("reid") && last.at("reid").rejected >= 1 && last.count("relations") &&
           last.at("relations").skipped >= 1;
  };
  while (!counted() && std::chrono::steady_clock::now() < end) {
    health.take([&](const pom_msgs_Health& h, const dds_sample_info_t&) {
      pom_msgs_Health copy = h;
      copy.node = nullptr;
      copy.last_error = nullptr;
      last[node::str(h.node)] = copy;
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(counted()) << "owner, reid and relations did not all report the refusal";
  EXPECT_EQ(last["relations"].skipped, 1u);

  // Every other frame is recorded, the first frame 5 among them.
  g.stop();
  const MemorySnapshot s = ObjectStore(g.db).load();
  std::set<FrameId> ids;
  for (const FrameRecord& f : s.frames) ids.insert(f.frame_id);
  EXPECT_EQ(s.frames.size(), 73u);
  EXPECT_EQ(ids.size(), 73u);
  EXPECT_TRUE(ids.count(5));
  EXPECT_FALSE(ids.count(6));
  // The refusal is in the store (refused_updates), so a restarted owner refuses it again the
  // same way (ObjectStore.RefusedIdsAreKeptAcrossAReopen).
  ASSERT_EQ(s.refused_updates.size(), 1u);
  EXPECT_EQ(s.refused_updates[0].first.rfind("reid/5/", 0), 0u) << s.refused_updates[0].first;
  EXPECT_NE(s.refused_updates[0].second.find("frame 5 is already recorded"), std::string::npos)
      << s.refused_updates[0].second;
}

}  // namespace
}  // namespace pom::test
