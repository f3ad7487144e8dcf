// Swapping a node: pom_lifting (and the detector) are replaced by alt_lifting, a program
// written only against the IDL; the rest of the graph is unchanged and still builds the memory.
#include "graph_fixture.hpp"
#include "pom/memory/spatial.hpp"

namespace pom::test {
namespace {

TEST(SwapLifting, AnotherImplementationOfTheIdlDrivesThePipeline) {
  const Reference& ref = reference();
  TempDir dir("swap");
  const std::string d = "24";
  Process owner(bin("pom_memory_owner"), {"--db", dir / "owner.db", "--domain", d},
                dir / "owner.log");
  Process alt(bin("alt_lifting"), {d}, dir / "alt.log");
  Process reid(bin("pom_reid"), {"--domain", d}, dir / "reid.log");
  Process relations(bin("pom_relations"), {"--domain", d}, dir / "relations.log");
  Process replay(bin("pom_replay"),
                 {"--dataset", ref.dataset, "--domain", d, "--readers", "2", "--timeout", "20"},
                 dir / "replay.log");
  ASSERT_EQ(replay.wait(std::chrono::seconds(120)), 0) << read_file(dir / "replay.log");
  for (Process* p : {&relations, &reid, &alt, &owner}) p->stop();
  const MemorySnapshot swapped = StoreReader(dir / "owner.db").load();
  const MemorySnapshot offline = StoreReader(ref.offline_db).load();
  EXPECT_EQ(swapped.frames.size(), offline.frames.size());
  // The same scene objects come out, with boxes close to the engine's own lifting (the other
  // implementation does not trim along the mean ray and makes no features).
  int matched = 0;
  for (const ObjectEntry& o : offline.entries) {
    double best = 0;
    for (const ObjectEntry& s : swapped.entries) {
      if (s.category == o.category) best = std::max(best, iou(s.box, o.box));
    }
    matched += best > 0.5;
  }
  EXPECT_GE(matched, int(offline.entries.size()) - 1);
  for (const ObjectEntry& s : swapped.entries) EXPECT_TRUE(s.obj_feat.empty());
}

}  // namespace
}  // namespace pom::test
