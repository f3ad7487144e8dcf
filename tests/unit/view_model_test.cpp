// The browser view's model (nodes/view/view_model.hpp): what the page is sent when the owner
// publishes, removes, goes away or is replaced, how far the event log reaches, and what the
// time slider sees of the history; and the asset server's containment rule.
#include "view_model.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "temp_dir.hpp"
#include "view_http.hpp"

namespace pom::view {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

ObjectEntry mug(ObjectId id, double x, StampNs seen) {
  ObjectEntry e;
  e.id = id;
  e.category = "mug";
  e.box = {Eigen::Vector3d(x, 1, 0.75), Eigen::Vector3d(x + 0.1, 1.1, 0.86)};
  e.last_seen_stamp = seen;
  e.last_seen_frame = seen / 1000;
  e.obj_feat = {"builtin_color_v1", std::vector<float>(512, 0.5f)};
  return e;
}

std::vector<ViewEvent> all_after(const ViewModel& m, std::uint64_t after) {
  std::vector<ViewEvent> out;
  EXPECT_TRUE(m.events_after(after, out, 0ms));
  return out;
}

TEST(ViewModel, APublicationReachesTheStreamAsOneObjectsEvent) {
  ViewModel m;
  std::uint64_t seq = 0;
  m.snapshot(&seq);
  m.upsert(mug(3, 1.0, 1000), 7, 123456789);
  m.upsert(mug(4, 2.0, 1000), 7, 123456790);
  m.flush();
  const auto events = all_after(m, seq);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].name, "objects");
  const json d = json::parse(events[0].data);
  EXPECT_EQ(d["version"], 7);
  EXPECT_EQ(d["count"], 2);
  ASSERT_EQ(d["upserts"].size(), 2u);
  EXPECT_EQ(d["upserts"][0]["id"], 3);
  EXPECT_EQ(d["upserts"][0]["category"], "mug");
  EXPECT_DOUBLE_EQ(d["upserts"][0]["min"][0].get<double>(), 1.0);
  EXPECT_EQ(d["upserts"][0]["published_ns"], 123456789);
  // The snapshot holds both, without their feature vectors (the model names only).
  const json s = m.snapshot(nullptr);
  ASSERT_EQ(s["objects"].size(), 2u);
  EXPECT_EQ(s["objects"][1]["features"]["obj"], "builtin_color_v1");
  // A removal is sent as such.
  m.remove(3, 8, 123456800);
  m.flush();
  const auto removal = all_after(m, events[0].seq);
  ASSERT_EQ(removal.size(), 1u);
  EXPECT_EQ(json::parse(removal[0].data)["removed"][0]["id"], 3);
  EXPECT_EQ(m.object_count(), 1u);
}

TEST(ViewModel, AnotherOwnerReplacesTheObjectsInsteadOfAddingToThem) {
  ViewModel m;
  m.set_owner(true, "pid 1", false);
  m.upsert(mug(3, 1.0, 1000), 7, 1);
  m.flush();
  m.set_owner(false, "pid 1", false);
  EXPECT_EQ(m.owner()["alive"], false);
  std::uint64_t seq = 0;
  m.snapshot(&seq);
  // The new owner: a reset first, then its own entries of the same ids.
  m.set_owner(true, "pid 2", true);
  m.upsert(mug(3, 1.0, 1000), 7, 2);
  m.flush();
  const auto events = all_after(m, seq);
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events[0].name, "reset");
  EXPECT_EQ(events[1].name, "owner");
  EXPECT_EQ(json::parse(events[1].data)["alive"], true);
  EXPECT_EQ(events[2].name, "objects");
  EXPECT_EQ(m.snapshot(nullptr)["objects"].size(), 1u);
}

TEST(ViewModel, AClientTooFarBehindIsToldToTakeASnapshot) {
  ViewModelConfig c;
  c.max_events = 3;
  ViewModel m(c);
  for (int i = 0; i < 5; ++i) {
    m.upsert(mug(i, i, 1000), std::uint64_t(i + 1), 1);
    m.flush();
  }
  std::vector<ViewEvent> out;
  EXPECT_FALSE(m.events_after(0, out, 0ms));  // events 1 and 2 are gone
  EXPECT_TRUE(m.events_after(2, out, 0ms));
  EXPECT_EQ(out.size(), 3u);
  out.clear();
  // Nothing new: waits, then returns true with nothing.
  EXPECT_TRUE(m.events_after(5, out, 10ms));
  EXPECT_TRUE(out.empty());
  m.close();
  EXPECT_FALSE(m.events_after(5, out, 1000ms));
}

TEST(ViewModel, TheTimeSliderSeesWhereAnObjectWasAndWhenItWasGone) {
  ViewModel m;
  FrameRecord f;
  f.frame_id = 1;
  f.stamp = 1'000'000'000;
  m.add_frame(f);
  m.upsert(mug(3, 1.0, 1'000'000'000), 1, 1);
  f.frame_id = 2;
  f.stamp = 2'000'000'000;
  f.pose.t = Eigen::Vector3d(0.5, 0, 1.5);
  m.add_frame(f);
  m.upsert(mug(3, 4.0, 2'000'000'000), 2, 2);  // moved 3 m
  f.frame_id = 3;
  f.stamp = 3'000'000'000;
  m.add_frame(f);
  m.remove(3, 3, 3);
  const json t1 = m.at(1'500'000'000);
  ASSERT_EQ(t1["objects"].size(), 1u);
  EXPECT_DOUBLE_EQ(t1["objects"][0]["min"][0].get<double>(), 1.0);
  EXPECT_EQ(t1["objects"][0]["category"], "mug");
  EXPECT_EQ(t1["trajectory"].size(), 1u);
  const json t2 = m.at(2'500'000'000);
  ASSERT_EQ(t2["objects"].size(), 1u);
  EXPECT_DOUBLE_EQ(t2["objects"][0]["min"][0].get<double>(), 4.0);
  EXPECT_EQ(t2["trajectory"].size(), 2u);
  EXPECT_DOUBLE_EQ(t2["trajectory"][1]["t"][2].get<double>(), 1.5);
  EXPECT_EQ(m.at(3'500'000'000)["objects"].size(), 0u);  // removed
  EXPECT_EQ(m.at(500'000'000)["objects"].size(), 0u);    // not yet seen
  const json s = m.snapshot(nullptr);
  EXPECT_EQ(s["timeline"]["first"], 1'000'000'000);
  EXPECT_EQ(s["timeline"]["last"], 3'000'000'000);
}

TEST(ViewModel, TheStoresHistoryComesBeforeTheBusAndIsNotRecordedTwice) {
  MemorySnapshot snap;
  snap.entries.push_back(mug(3, 1.0, 1'000'000'000));
  // The change points the owner recorded when it created the object (every field).
  for (HistoryField f : {HistoryField::kBox, HistoryField::kState, HistoryField::kRelations,
                         HistoryField::kPresence, HistoryField::kDynamic}) {
    snap.history.push_back({3, f, 1, 1'000'000'000, history_value(snap.entries[0], f)});
  }
  ViewModel m;
  m.load_history(snap);
  // The bus brings the same entry: no new change point, and the time slider still has it.
  m.upsert(mug(3, 1.0, 1'000'000'000), 1, 1);
  EXPECT_EQ(m.snapshot(nullptr)["timeline"]["events"], 5);
  EXPECT_EQ(m.at(1'000'000'000)["objects"].size(), 1u);
}

TEST(ViewHttp, AssetPathsStayInsideTheirFolder) {
  pom::test::TempDir dir("view_assets");
  namespace fs = std::filesystem;
  const fs::path root = dir.path / "assets";
  fs::create_directories(root / "sub");
  std::ofstream(root / "index.html") << "<html>";
  std::ofstream(root / "sub" / "a.js") << "x";
  std::ofstream(dir.path / "secret.txt") << "secret";
  fs::create_symlink(dir.path / "secret.txt", root / "link.txt");
  EXPECT_TRUE(contained_file(root, "index.html"));
  EXPECT_TRUE(contained_file(root, "sub/a.js"));
  EXPECT_TRUE(contained_file(root, "sub/../index.html"));
  EXPECT_FALSE(contained_file(root, "../secret.txt"));
  EXPECT_FALSE(contained_file(root, "sub/../../secret.txt"));
  EXPECT_FALSE(contained_file(root, "/etc/passwd"));  // taken relative: assets/etc/passwd
  EXPECT_FALSE(contained_file(root, "link.txt"));     // a symlink out of the folder
  EXPECT_FALSE(contained_file(root, "sub"));          // a folder
  EXPECT_FALSE(contained_file(root, ""));
  EXPECT_FALSE(contained_file(root, std::string("index.html\0x", 12)));
}

}  // namespace
}  // namespace pom::view
