// A dataset folder imported as a recording (pom_record --import) and replayed losslessly
// (pom_replay FILE --lossless) through the whole node graph — owner, detector, lifting, reid,
// relations as separate processes over DDS — gives the same memory, object for object and
// frame record for frame record, as pom_offline on the same folder.
#include "recording_test_util.hpp"

namespace pom::rectest {
namespace {

constexpr int kDomain = 43;

TEST(ImportedRecording, LosslessReplayThroughTheGraphEqualsOffline) {
  TempDir d("rec_import");
  const std::string data = d / "dataset";
  ASSERT_EQ(run(bin("pom_demo_scene"), {"--out", data, "--width", "320", "--height", "240"},
                d / "scene.log"),
            0)
      << read_text(d / "scene.log");
  ASSERT_EQ(run(bin("pom_offline"), {"--dataset", data, "--out", d / "offline", "--quiet"},
                d / "offline.log"),
            0)
      << read_text(d / "offline.log");
  ASSERT_EQ(run(bin("pom_record"), {"--import", data, "--out", d / "scene.lcm"}, d / "import.log"),
            0)
      << read_text(d / "import.log");
  EXPECT_NE(read_text(d / "import.log").find("74/74 frames"), std::string::npos)
      << read_text(d / "import.log");

  const auto t0 = std::chrono::steady_clock::now();
  const std::string dom = std::to_string(kDomain), db = d / "graph.db";
  {
    Process owner(bin("pom_memory_owner"), {"--db", db, "--domain", dom}, d / "owner.log");
    Process detector(bin("pom_detector"), {"--domain", dom}, d / "detector.log");
    Process lifting(bin("pom_lifting"), {"--domain", dom}, d / "lifting.log");
    Process reid(bin("pom_reid"), {"--domain", dom}, d / "reid.log");
    Process relations(bin("pom_relations"), {"--domain", dom}, d / "relations.log");
    const int code =
        run(bin("pom_replay"), {d / "scene.lcm", "--lossless", "--domain", dom, "--timeout", "20"},
            d / "replay.log", 120s);
    ASSERT_EQ(code, 0) << read_text(d / "replay.log");
    const std::string report = read_text(d / "replay.log");
    EXPECT_NE(report.find("74 frames acked (0 rejected)"), std::string::npos) << report;
    for (Process* c : {&relations, &reid, &lifting, &detector, &owner}) EXPECT_EQ(c->stop(), 0);
  }
  std::cout << "graph run took "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s\n";
  const MemorySnapshot graph = StoreReader(db).load();
  const MemorySnapshot offline = StoreReader(d / "offline/memory.db").load();
  EXPECT_EQ(graph.entries.size(), 7u);
  expect_same_memory(graph, offline);
}

}  // namespace
}  // namespace pom::rectest
