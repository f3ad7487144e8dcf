#include "pom/memory/memory_updater.hpp"

#include <gtest/gtest.h>

#include "demo_scene.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/spatial.hpp"

namespace pom {
namespace {

// One rendering of the demo scene shared by the tests (about a second at 320x240).
const test::DemoSequence& demo() {
  static const test::DemoSequence seq = test::make_demo_sequence(320, 240, 60);
  return seq;
}

struct DemoRun {
  Memory memory;
  std::vector<FrameReport> reports;
  ObjectId mug_before = -1;  // the mug's id just before it is carried away
};

DemoRun run(const UpdaterConfig& config) {
  DemoRun r;
  MemoryUpdater updater(config);
  const auto& seq = demo();
  for (const FrameInput& f : seq.frames) {
    if (f.frame_id == seq.move_frame) {
      for (const auto& [id, e] : r.memory.entries()) {
        if (e.category == "mug") r.mug_before = id;
      }
    }
    r.reports.push_back(updater.process(f, r.memory));
  }
  return r;
}

std::vector<const ObjectEntry*> of_category(const Memory& m, const std::string& c) {
  std::vector<const ObjectEntry*> out;
  for (const auto& [id, e] : m.entries()) {
    if (e.category == c) out.push_back(&e);
  }
  return out;
}

TEST(MemoryUpdater, ObjectMovedBetweenTablesKeepsItsId) {
  const DemoRun r = run({});
  const auto& seq = demo();
  ASSERT_GE(r.mug_before, 0) << "the mug was never seen before the move";
  const auto mugs = of_category(r.memory, "mug");
  ASSERT_EQ(mugs.size(), 1u) << "the moved mug was duplicated";
  EXPECT_EQ(mugs[0]->id, r.mug_before);
  EXPECT_FALSE(mugs[0]->dynamic);
  const Aabb truth = seq.objects[seq.moved_instance - 1].box_after;
  EXPECT_LT((mugs[0]->box.center() - truth.center()).norm(), 0.05);
  int marked = 0, reidentified = 0;
  for (const auto& rep : r.reports) {
    marked += rep.newly_dynamic;
    reidentified += rep.dynamic_matches;
  }
  EXPECT_GE(marked, 1);
  EXPECT_GE(reidentified, 1);
  // One memory object per scene object: 2 tables, 2 books, mug, bowl, vase.
  EXPECT_EQ(r.memory.size(), 7u);
  EXPECT_EQ(of_category(r.memory, "table").size(), 2u);
  EXPECT_EQ(of_category(r.memory, "book").size(), 2u);
  for (const auto& o : seq.objects) {
    // Each scene object is matched by a memory object of its category with 3D IoU >= 0.25.
    double best = 0;
    for (const ObjectEntry* e : of_category(r.memory, o.category))
      best = std::max(best, iou(e->box, o.box_after));
    EXPECT_GE(best, 0.25) << o.category << " " << o.instance;
  }
}

TEST(MemoryUpdater, RelationsFollowTheMove) {
  const DemoRun r = run({});
  const ObjectEntry& mug = *of_category(r.memory, "mug")[0];
  ASSERT_EQ(mug.related.size(), 1u);
  EXPECT_EQ(mug.related[0].relation, Relation::kOn);
  const ObjectEntry& table = *r.memory.find(mug.related[0].other_id);
  EXPECT_EQ(table.category, "table");
  EXPECT_GT(table.box.min.x(), 3.0);  // table B
  // The old table no longer upholds it; the new one does.
  for (const ObjectEntry* t : of_category(r.memory, "table")) {
    const bool upholds = std::count(t->related.begin(), t->related.end(),
                                    RelatedObject{Relation::kUphold, mug.id}) == 1;
    EXPECT_EQ(upholds, t->id == table.id);
  }
}

TEST(MemoryUpdater, WithoutDynamicModeTheMovedObjectIsDuplicated) {
  // The ablation the paper's dynamic split exists for.
  UpdaterConfig c;
  c.dynamic_mode = false;
  const DemoRun r = run(c);
  EXPECT_EQ(of_category(r.memory, "mug").size(), 2u);
}

TEST(MemoryUpdater, FrameRecordsListTheVisibleObjects) {
  const DemoRun r = run({});
  ASSERT_EQ(r.memory.frames().size(), demo().frames.size());
  for (std::size_t i = 0; i < r.memory.frames().size(); ++i) {
    const FrameRecord& f = r.memory.frames()[i];
    EXPECT_EQ(f.frame_id, demo().frames[i].frame_id);
    for (ObjectId id : f.visible_ids) EXPECT_NE(r.memory.find(id), nullptr);
    EXPECT_FALSE(f.ctx_feat.empty());
    // Every lifted detection says which object it became, and that object was visible.
    EXPECT_EQ(int(f.observations.size()), r.reports[i].lifted);
    for (const FrameObservation& o : f.observations) {
      EXPECT_TRUE(std::count(f.visible_ids.begin(), f.visible_ids.end(), o.object_id) == 1);
      ASSERT_LT(o.detection, int(demo().frames[i].detections.size()));
      const std::string& seen_as = demo().frames[i].detections[o.detection].category;
      EXPECT_EQ(r.memory.find(o.object_id)->category_votes.count(seen_as), 1u) << seen_as;
    }
  }
}

TEST(MemoryUpdater, BadFramesAreRejectedAndLeaveTheMemoryUnchanged) {
  Memory m;
  MemoryUpdater updater({});
  updater.process(demo().frames[0], m);
  const auto before = m.snapshot();
  auto expect_rejected = [&](FrameInput f, const std::string& needle) {
    f.frame_id = 1000;
    try {
      updater.process(f, m);
      ADD_FAILURE() << "accepted a frame with " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_EQ(m.version(), before.version);
    EXPECT_EQ(m.size(), before.entries.size());
  };
  FrameInput f = demo().frames[1];
  f.pose.t.x() = NAN;
  expect_rejected(f, "translation");
  f = demo().frames[1];
  f.pose.R(0, 0) = INFINITY;
  expect_rejected(f, "rotation");
  f = demo().frames[1];
  f.detections[0].mask = cv::Mat::ones(10, 10, CV_8UC1);
  expect_rejected(f, "mask is 10x10");
  f = demo().frames[1];
  f.depth = cv::Mat();
  expect_rejected(f, "depth image is empty");
  f = demo().frames[1];
  f.detections[0].box = cv::Rect(-50, -50, 10, 10);
  expect_rejected(f, "outside the image");
  // Zero / NaN depth everywhere is not an error: nothing can be lifted, nothing changes.
  f = demo().frames[1];
  f.frame_id = 1001;
  f.depth.setTo(0.0f);
  const FrameReport rep = updater.process(f, m);
  EXPECT_EQ(rep.lifted, 0);
  EXPECT_EQ(m.size(), before.entries.size());
  f.frame_id = 1002;
  f.depth.setTo(std::numeric_limits<float>::quiet_NaN());
  EXPECT_EQ(updater.process(f, m).lifted, 0);
  // Empty masks are dropped with a reason.
  f = demo().frames[1];
  f.frame_id = 1003;
  for (auto& d : f.detections) d.mask = cv::Mat::zeros(d.mask.size(), CV_8UC1);
  const FrameReport empty = updater.process(f, m);
  EXPECT_EQ(empty.lifted, 0);
  const int border = empty.rejected.count("touches the image border")
                         ? empty.rejected.at("touches the image border")
                         : 0;
  ASSERT_LT(border, int(f.detections.size()));
  EXPECT_EQ(empty.rejected.at("empty mask"), int(f.detections.size()) - border);
}

TEST(MemoryUpdater, SameFramesGiveTheSameMemory) {
  const DemoRun a = run({}), b = run({});
  ASSERT_EQ(a.memory.size(), b.memory.size());
  for (const auto& [id, e] : a.memory.entries()) {
    const ObjectEntry* o = b.memory.find(id);
    ASSERT_NE(o, nullptr);
    EXPECT_EQ(o->box, e.box);
    EXPECT_EQ(o->category, e.category);
    EXPECT_EQ(o->obj_feat, e.obj_feat);
  }
}

}  // namespace
}  // namespace pom

namespace pom {
namespace {

// Step 8b: an object seen at its new place before its old place came into view exists twice;
// when the old place is found empty, the copy is folded into the old object.
TEST(MemoryUpdater, ObjectSeenAtItsNewPlaceFirstIsFoldedBackIntoItsOldId) {
  const Intrinsics K = Intrinsics::from_hfov(320, 240, 70 * M_PI / 180);
  const Aabb table_a{Eigen::Vector3d(1.0, -0.5, 0.0), Eigen::Vector3d(2.0, 0.5, 0.75)};
  const Aabb mug_a{Eigen::Vector3d(1.45, -0.05, 0.75), Eigen::Vector3d(1.55, 0.05, 0.86)};
  const Aabb mug_b{Eigen::Vector3d(1.45, 2.95, 0.75), Eigen::Vector3d(1.55, 3.05, 0.86)};
  Memory m;
  MemoryUpdate u;
  u.update_id = "setup";
  auto create = [&](ObjectId ph, const Aabb& box, FrameId first, FrameId last) {
    MemoryOp op;
    op.kind = OpKind::kCreate;
    op.object_id = ph;
    op.entry.category = "mug";
    op.entry.category_votes["mug"] = 3;
    op.entry.box = box;
    op.entry.obj_feat = {"builtin_color_v1", {1, 0, 0}};
    op.entry.dino_feat = {"builtin_texture_v1", {0, 1, 0}};
    op.entry.observation_count = op.entry.box_observation_count = 3;
    op.entry.first_seen_frame = first;
    op.entry.last_seen_frame = last;
    u.ops.push_back(op);
  };
  create(-1, mug_a, 0, 5);  // id 0: the mug, last seen on table A at frame 5
  create(-2, mug_b, 8, 9);  // id 1: the same mug, first seen at its new place at frame 8
  m.apply(u);
  // Frame 10 looks at table A: the mug is gone.
  auto scene = test::room(-2, -2, 4, 5);
  test::SceneBox t;
  t.box = table_a;
  scene.push_back(t);
  const Pose pose = look_at(Eigen::Vector3d(-0.5, 0, 1.5), Eigen::Vector3d(1.5, 0, 0.8));
  const test::Render r = test::render(scene, K, pose);
  FrameInput f;
  f.frame_id = 10;
  f.intrinsics = K;
  f.pose = pose;
  f.rgb = r.rgb;
  f.depth = r.depth;
  UpdaterConfig config;
  config.compute_features = false;  // the stored features decide the gate
  MemoryUpdater updater(config);
  const FrameReport rep = updater.process(f, m);
  EXPECT_EQ(rep.late_dynamic_matches, 1);
  ASSERT_EQ(m.size(), 1u);
  const ObjectEntry& mug = m.entries().begin()->second;
  EXPECT_EQ(mug.id, 0);  // the old id
  EXPECT_FALSE(mug.dynamic);
  EXPECT_EQ(mug.box, mug_b);  // at the new place
  EXPECT_EQ(mug.observation_count, 6u);
  // With the step off, the paper's algorithm keeps both.
  Memory m2;
  m2.apply(u);
  config.late_dynamic_reid = false;
  MemoryUpdater paper(config);
  paper.process(f, m2);
  EXPECT_EQ(m2.size(), 2u);
  EXPECT_TRUE(m2.find(0)->dynamic);
}

}  // namespace
}  // namespace pom
