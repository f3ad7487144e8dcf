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

// Two mugs of different colours on one table exchange places while the camera looks away; the
// camera then looks at the table again from the other side.
struct SwapRun {
  ObjectId red_before = -1, blue_before = -1;  // ids at the places before the swap
  ObjectId red_after = -1, blue_after = -1;    // ids where each colour is after it
  int swaps = 0;                               // vetoed static matches
  int mugs = 0;                                // non-tentative mugs at the end
};

// One oracle frame of a box scene seen from `eye` towards `target`, frame `id` at 10 Hz.
FrameInput box_scene_frame(const std::vector<test::SceneBox>& scene, const Intrinsics& K,
                           const Eigen::Vector3d& eye, const Eigen::Vector3d& target, FrameId id,
                           const std::map<int, std::string>& categories) {
  const Pose pose = look_at(eye, target);
  const test::Render r = test::render(scene, K, pose);
  FrameInput f;
  f.frame_id = id;
  f.stamp = id * 100'000'000;
  f.intrinsics = K;
  f.pose = pose;
  f.rgb = r.rgb;
  f.depth = r.depth;
  f.detections = test::oracle_detections(r, categories, 50);
  return f;
}

SwapRun run_swap(const UpdaterConfig& config) {
  const Intrinsics K = Intrinsics::from_hfov(320, 240, 70 * M_PI / 180);
  const Aabb table{Eigen::Vector3d(1.0, -0.6, 0.0), Eigen::Vector3d(2.0, 0.6, 0.75)};
  const Aabb left{Eigen::Vector3d(1.45, -0.35, 0.75), Eigen::Vector3d(1.55, -0.25, 0.86)};
  const Aabb right{Eigen::Vector3d(1.45, 0.25, 0.75), Eigen::Vector3d(1.55, 0.35, 0.86)};
  const cv::Vec3b red(40, 40, 200), blue(200, 60, 30);  // BGR
  auto scene_with = [&](const Aabb& red_at, const Aabb& blue_at) {
    auto scene = test::room(-2, -3, 4, 3);
    test::SceneBox t;
    t.box = table;
    t.colour = cv::Vec3b(90, 120, 150);
    scene.push_back(t);
    test::SceneBox a;
    a.instance = 1;
    a.category = "mug";
    a.box = red_at;
    a.colour = red;
    scene.push_back(a);
    test::SceneBox b = a;
    b.instance = 2;
    b.box = blue_at;
    b.colour = blue;
    scene.push_back(b);
    return scene;
  };
  Memory m;
  MemoryUpdater updater(config);
  SwapRun out;
  FrameId id = 0;
  auto look = [&](const std::vector<test::SceneBox>& scene, const Eigen::Vector3d& eye) {
    const FrameInput f = box_scene_frame(scene, K, eye, Eigen::Vector3d(1.5, 0, 0.8), id++,
                                         {{1, "mug"}, {2, "mug"}});
    out.swaps += updater.process(f, m).swaps;
  };
  auto mug_at = [&](const Aabb& place) -> ObjectId {
    for (const auto& [oid, e] : m.entries()) {
      if (e.category == "mug" && e.status == TrackStatus::kConfirmed && !e.dynamic &&
          iou(e.box, place) > 0.3) {
        return oid;
      }
    }
    return -1;
  };
  const auto before = scene_with(left, right);
  for (int i = 0; i < 8; ++i) look(before, Eigen::Vector3d(0.2, -0.1 + 0.03 * i, 1.5));
  out.red_before = mug_at(left);
  out.blue_before = mug_at(right);
  out.swaps = 0;
  const auto after = scene_with(right, left);
  for (int i = 0; i < 8; ++i) look(after, Eigen::Vector3d(2.9, 0.1 - 0.03 * i, 1.5));
  out.red_after = mug_at(right);
  out.blue_after = mug_at(left);
  for (const auto& [oid, e] : m.entries()) {
    out.mugs += e.category == "mug" && e.status != TrackStatus::kTentative;
  }
  return out;
}

TEST(MemoryUpdater, SwappedLookAlikesKeepTheirIds) {
  const SwapRun r = run_swap(UpdaterConfig{});
  ASSERT_GE(r.red_before, 0);
  ASSERT_GE(r.blue_before, 0);
  EXPECT_GE(r.swaps, 1);
  EXPECT_EQ(r.red_after, r.red_before);
  EXPECT_EQ(r.blue_after, r.blue_before);
  EXPECT_EQ(r.mugs, 2);
  // With the veto off, static re-ID keeps the ids at their places: the ids are exchanged.
  UpdaterConfig paper;
  paper.static_reid.swap_veto = false;
  const SwapRun p = run_swap(paper);
  EXPECT_EQ(p.swaps, 0);
  EXPECT_EQ(p.red_after, p.blue_before);
  EXPECT_EQ(p.blue_after, p.red_before);
}

// The demo sequence seen through poses that drift away from the scene: by the last frame the
// pose source's world is 12 cm and 2 degrees off. Returns the mean distance of each demo
// object's final place to the nearest memory object of its category, and the object count.
struct DriftRun {
  double mean_error = 0;
  int objects = 0;
};

DriftRun run_drifted(const UpdaterConfig& config) {
  const auto& seq = demo();
  MemoryUpdater updater(config);
  Memory memory;
  const Eigen::Vector3d about = seq.frames.front().pose.t;
  const double n = double(seq.frames.size() - 1);
  for (std::size_t k = 0; k < seq.frames.size(); ++k) {
    FrameInput f = seq.frames[k];
    const double a = double(k) / n;
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(2.0 * a * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    f.pose.t = R * (f.pose.t - about) + about + a * Eigen::Vector3d(0.12, -0.08, 0.0);
    f.pose.R = R * f.pose.R;
    updater.process(f, memory);
  }
  DriftRun out;
  for (const test::DemoObject& o : seq.objects) {
    double best = 1e9;
    for (const ObjectEntry* e : of_category(memory, o.category)) {
      best = std::min(best, (e->box.center() - o.box_after.center()).norm());
    }
    out.mean_error += best / double(seq.objects.size());
  }
  for (const auto& [id, e] : memory.entries()) out.objects += e.status != TrackStatus::kTentative;
  return out;
}

TEST(MemoryUpdater, PoseDriftIsCorrectedAgainstTheMemory) {
  UpdaterConfig config;
  config.drift.enabled = false;
  const DriftRun as_given = run_drifted(config);
  // The default: each frame aligned with the room's surfaces.
  config.drift.enabled = true;
  const DriftRun surface = run_drifted(config);
  // The Kalman filter on the memory's objects. The drift is fast for the four seconds of the
  // sequence: tell the filter so.
  config.drift.method = "anchors";
  config.drift.drift_m_per_sqrt_s = 0.06;
  config.drift.drift_deg_per_sqrt_s = 1.0;
  const DriftRun anchors = run_drifted(config);
  std::cout << "mean distance of the objects to their places: as given " << as_given.mean_error
            << " m, surface " << surface.mean_error << " m, anchors " << anchors.mean_error
            << " m\n";
  for (const DriftRun* r : {&surface, &anchors}) {
    EXPECT_EQ(r->objects, int(demo().objects.size()));
    EXPECT_LT(r->mean_error, 0.5 * as_given.mean_error);
    EXPECT_LT(r->mean_error, 0.03);
  }
  // With the true poses the boxes themselves are 1.0 cm off on this sequence.
  EXPECT_LT(surface.mean_error, 0.02);
}

// A bowl 5 cm high is moved from table A to table B while the camera looks away. Seen from
// above, its empty place shows the table top where its box's bottom is, as the bowl itself
// would: only the visual test can tell it is gone. At B it is first seen half hidden behind a
// box (a copy with a small box, too small for VolSim), then whole.
struct ThinMoveRun {
  ObjectId before = -1;  // the bowl's id at A
  ObjectId after = -1;   // the id of the bowl at B at the end
  int bowls = 0;         // non-tentative bowls at the end
  int late_matches = 0;  // copies folded into the moved bowl
};

ThinMoveRun run_thin_move(const UpdaterConfig& config) {
  const Intrinsics K = Intrinsics::from_hfov(320, 240, 70 * M_PI / 180);
  const Aabb table_a{Eigen::Vector3d(1.0, -0.5, 0.0), Eigen::Vector3d(2.0, 0.5, 0.75)};
  const Aabb table_b{Eigen::Vector3d(1.0, 2.5, 0.0), Eigen::Vector3d(2.0, 3.5, 0.75)};
  const Aabb at_a{Eigen::Vector3d(1.42, -0.08, 0.75), Eigen::Vector3d(1.58, 0.08, 0.80)};
  const Aabb at_b{Eigen::Vector3d(1.42, 2.92, 0.75), Eigen::Vector3d(1.58, 3.08, 0.80)};
  auto scene_with = [&](const Aabb& bowl_at, bool occluder) {
    auto scene = test::room(-2, -3, 4, 6);
    for (const Aabb& t : {table_a, table_b}) {
      test::SceneBox s;
      s.box = t;
      s.colour = cv::Vec3b(90, 120, 150);
      scene.push_back(s);
    }
    if (occluder) {  // hides the near half of the bowl at B from the camera at x = 0.2
      test::SceneBox s;
      s.box = {Eigen::Vector3d(1.25, 2.9, 0.75), Eigen::Vector3d(1.3, 3.0, 0.95)};
      s.colour = cv::Vec3b(60, 60, 60);
      scene.push_back(s);
    }
    test::SceneBox bowl;
    bowl.instance = 1;
    bowl.category = "bowl";
    bowl.box = bowl_at;
    bowl.colour = cv::Vec3b(30, 160, 220);
    scene.push_back(bowl);
    return scene;
  };
  Memory m;
  MemoryUpdater updater(config);
  ThinMoveRun out;
  FrameId id = 0;
  auto look = [&](const std::vector<test::SceneBox>& scene, const Eigen::Vector3d& eye,
                  const Eigen::Vector3d& target) {
    const FrameInput f = box_scene_frame(scene, K, eye, target, id++, {{1, "bowl"}});
    out.late_matches += updater.process(f, m).late_dynamic_matches;
  };
  auto bowl_id = [&]() -> ObjectId {
    for (const auto& [oid, e] : m.entries()) {
      if (e.category == "bowl" && e.status == TrackStatus::kConfirmed && !e.dynamic) return oid;
    }
    return -1;
  };
  const Eigen::Vector3d a(1.5, 0, 0.78), b(1.5, 3, 0.78);
  const auto before = scene_with(at_a, false);
  for (int i = 0; i < 8; ++i) look(before, Eigen::Vector3d(0.3, -0.2 + 0.05 * i, 1.6), a);
  out.before = bowl_id();
  const auto moved_hidden = scene_with(at_b, true), moved = scene_with(at_b, false);
  for (int i = 0; i < 6; ++i) look(moved, Eigen::Vector3d(0.3, 0.2 - 0.05 * i, 1.6), a);
  for (int i = 0; i < 4; ++i) look(moved_hidden, Eigen::Vector3d(0.2, 3.0, 0.9), b);
  for (int i = 0; i < 16; ++i) look(moved, Eigen::Vector3d(0.3, 2.8 + 0.025 * i, 1.6), b);
  out.after = bowl_id();
  for (const auto& [oid, e] : m.entries()) {
    out.bowls += e.category == "bowl" && e.status != TrackStatus::kTentative;
  }
  return out;
}

TEST(MemoryUpdater, AThinObjectMovedWhileAwayKeepsItsId) {
  const ThinMoveRun r = run_thin_move(UpdaterConfig{});
  ASSERT_GE(r.before, 0);
  EXPECT_EQ(r.after, r.before);
  EXPECT_EQ(r.bowls, 1);
  EXPECT_GE(r.late_matches, 1);
  // Without the visual test of undecided places the bowl stays at A; without the late dynamic
  // re-ID of objects already in D its copy at B stays a second bowl.
  UpdaterConfig depth_only;
  depth_only.split.visual_when_undecided = false;
  EXPECT_EQ(run_thin_move(depth_only).bowls, 2);
  UpdaterConfig no_late;
  no_late.late_dynamic_reid = false;
  EXPECT_EQ(run_thin_move(no_late).bowls, 2);
}

}  // namespace
}  // namespace pom
