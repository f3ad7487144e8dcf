// A real RGB-D sequence without labels (TUM fr1/rpy, 90 frames of a desk: CMake variable
// POM_SHARED_DATA_DIR, skipped when absent) through the node graph with the geometry
// detector (pom_detector --detector geometry, separate processes over DDS on loopback) gives the
// same memory, object for object, as pom_offline --detector geometry on the same folder.
#include "graph_fixture.hpp"

namespace pom::test {
namespace {

constexpr int kDomain = 110;
const std::string kTum = std::string(POM_SHARED_DATA_DIR) + "/tum_fr1_rpy_90";

TEST(UnlabelledStream, GraphWithTheGeometryDetectorEqualsOffline) {
  if (!fs::exists(kTum + "/rgb.txt")) {
    GTEST_SKIP() << "real data not found at " << kTum << " (set POM_SHARED_DATA_DIR)";
  }
  TempDir dir("unlabelled");
  ASSERT_EQ(run(bin("pom_offline"),
                {"--dataset", kTum, "--detector", "geometry", "--out", dir / "offline", "--quiet"},
                dir / "offline.log"),
            0)
      << read_file(dir / "offline.log");
  const std::string d = std::to_string(kDomain), logs = dir.str();
  Process owner(bin("pom_memory_owner"), {"--db", dir / "owner.db", "--domain", d},
                logs + "/owner.log");
  Process detector(bin("pom_detector"), {"--domain", d, "--detector", "geometry"},
                   logs + "/detector.log");
  Process lifting(bin("pom_lifting"), {"--domain", d}, logs + "/lifting.log");
  Process reid(bin("pom_reid"), {"--domain", d}, logs + "/reid.log");
  Process relations(bin("pom_relations"), {"--domain", d}, logs + "/relations.log");
  Process replay(bin("pom_replay"), {"--dataset", kTum, "--domain", d, "--timeout", "20"},
                 logs + "/replay.log");
  ASSERT_EQ(replay.wait(std::chrono::seconds(120)), 0) << read_file(dir / "replay.log");
  EXPECT_NE(read_file(dir / "replay.log").find("0 rejected"), std::string::npos)
      << read_file(dir / "replay.log");
  EXPECT_NE(read_file(dir / "detector.log").find("detector backend: geometry"), std::string::npos)
      << read_file(dir / "detector.log");
  for (Process* p : {&relations, &reid, &lifting, &detector, &owner}) p->stop();
  const MemorySnapshot offline = StoreReader(dir / "offline/memory.db").load();
  // Measured: 123 confirmed objects of 90 frames of a cluttered desk (docs: README, Results).
  int confirmed = 0;
  for (const ObjectEntry& e : offline.entries) {
    EXPECT_EQ(e.category, "object");
    confirmed += e.status == TrackStatus::kConfirmed;
  }
  EXPECT_GE(confirmed, 20);
  expect_same_memory(StoreReader(dir / "owner.db").load(), offline);
}

}  // namespace
}  // namespace pom::test
