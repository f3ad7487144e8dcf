// Realtime mode never queues (docs/topics.md, "latest"): the demo scene published at 150 Hz,
// faster than the graph on this machine handles it, through nodes in --mode realtime. Every
// node processes frames in increasing order only (never a stale frame after a newer one), and
// counts each frame it never processed, between the first and the last it did, as dropped in
// its Health: processed + dropped = last - first + 1, for lifting (read on pom/observations)
// and reid (its acks on pom/update_ack). The memory still gets objects.
#include <algorithm>
#include <nlohmann/json.hpp>

#include "convert.hpp"
#include "dds.hpp"
#include "graph_fixture.hpp"
#include "topic_registry.hpp"

namespace pom::test {
namespace {

constexpr int kDomain = 120;

TEST(Realtime, NodesTakeTheNewestFrameAndCountWhatTheySkipped) {
  const Reference& ref = reference();
  TempDir dir("realtime");
  setenv("CYCLONEDDS_URI", "file://" POM_SOURCE_DIR "/config/dds.xml", 1);
  node::Participant p(kDomain);
  node::Topic t_health = node::make_topic(p, node::topics::kHealth);
  node::Reader<pom_msgs_Health> health(p, t_health);
  // Keep-all here (history is not matched between writer and reader): the test sees every
  // observation lifting published.
  node::Topic t_obs = node::make_topic(p, node::topics::kObservations);
  node::Reader<pom_msgs_Observations> observations(p, t_obs);
  node::Topic t_ack = node::make_topic(p, node::topics::kUpdateAck);
  node::Reader<pom_msgs_UpdateAck> acks(p, t_ack);

  const std::string d = std::to_string(kDomain);
  Process owner, detector, lifting, reid, relations;
  owner.start(bin("pom_memory_owner"), {"--db", dir / "owner.db", "--domain", d},
              dir / "owner.log");
  for (auto [proc, name] : {std::pair{&detector, "detector"},
                            {&lifting, "lifting"},
                            {&reid, "reid"},
                            {&relations, "relations"}}) {
    proc->start(bin(std::string("pom_") + name), {"--domain", d, "--mode", "realtime"},
                dir / (std::string(name) + ".log"));
  }
  Process replay(
      bin("pom_replay"),
      {"--dataset", ref.dataset, "--domain", d, "--rate", "150", "--restamp", "--mode", "realtime",
       "--pace-on", "reid", "--timeout", "20", "--report", dir / "report.json"},
      dir / "replay.log");
  std::vector<FrameId> lifted, reid_acked;
  std::map<std::string, pom_msgs_Health> last;
  auto take = [&] {
    observations.take([&](const pom_msgs_Observations& m, const dds_sample_info_t&) {
      lifted.push_back(m.frame_id);
    });
    acks.take([&](const pom_msgs_UpdateAck& a, const dds_sample_info_t&) {
      if (a.role == 0 /* reid */) reid_acked.push_back(a.frame_id);
    });
    health.take([&](const pom_msgs_Health& h, const dds_sample_info_t&) {
      pom_msgs_Health copy = h;
      copy.node = nullptr;
      copy.last_error = nullptr;
      last[node::str(h.node)] = copy;
    });
  };
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (replay.running() && std::chrono::steady_clock::now() < end) {
    take();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(replay.wait(std::chrono::seconds(5)), 0) << read_file(dir / "replay.log");
  const std::string decoded = read_file(dir / "replay.log");
  EXPECT_NE(decoded.find("74 frames decoded"), std::string::npos) << decoded;
  // The heartbeats that follow the last frame (one a second).
  const auto settle = std::chrono::steady_clock::now() + std::chrono::milliseconds(2500);
  while (std::chrono::steady_clock::now() < settle) {
    take();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const nlohmann::json report = nlohmann::json::parse(read_file(dir / "report.json"));
  EXPECT_EQ(report["published"], 74) << report.dump();
  ASSERT_GE(lifted.size(), 2u);
  ASSERT_GE(reid_acked.size(), 2u);
  EXPECT_TRUE(std::is_sorted(lifted.begin(), lifted.end()) &&
              std::adjacent_find(lifted.begin(), lifted.end()) == lifted.end())
      << "lifting processed a stale frame";
  EXPECT_TRUE(std::is_sorted(reid_acked.begin(), reid_acked.end()) &&
              std::adjacent_find(reid_acked.begin(), reid_acked.end()) == reid_acked.end())
      << "reid processed a stale frame";
  ASSERT_TRUE(last.count("lifting") && last.count("reid") && last.count("detector"));
  const pom_msgs_Health& hl = last["lifting"];
  const pom_msgs_Health& hr = last["reid"];
  EXPECT_EQ(hl.processed, lifted.size());
  EXPECT_EQ(hl.processed + hl.dropped, std::uint64_t(lifted.back() - lifted.front() + 1));
  EXPECT_EQ(hr.processed, reid_acked.size());
  EXPECT_EQ(hr.processed + hr.dropped, std::uint64_t(reid_acked.back() - reid_acked.front() + 1));
  // At 150 Hz something is skipped somewhere, and it is counted, not hidden.
  EXPECT_GT(hl.dropped + hr.dropped + last["detector"].dropped, 0u);
  std::cout << "lifting processed " << hl.processed << " dropped " << hl.dropped
            << "; reid processed " << hr.processed << " dropped " << hr.dropped << "; detector "
            << last["detector"].processed << " / " << last["detector"].dropped << "\n";
  for (Process* proc : {&relations, &reid, &lifting, &detector, &owner}) proc->stop();
  const MemorySnapshot s = ObjectStore(dir / "owner.db").load();
  EXPECT_GT(s.entries.size(), 0u);
}

}  // namespace
}  // namespace pom::test
