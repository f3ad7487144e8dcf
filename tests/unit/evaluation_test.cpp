// The metrics of evaluation.hpp on a ten-frame scene small enough to count by hand: the oracle
// memory built from the ground truth scores perfectly, and each corruption costs exactly what the
// definitions say.
#include "pom/eval/evaluation.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pom/io/memory_json.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/object_store.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

Aabb box(double x0, double y0, double z0, double x1, double y1, double z1) {
  return {Eigen::Vector3d(x0, y0, z0), Eigen::Vector3d(x1, y1, z1)};
}

template <typename T>
GtSegment<T> seg(FrameId from, FrameId to, T v) {
  return {from, to, std::move(v)};
}

// Frames 0..9. Tables 1 and 3; mug 2 on table 1 (0..4), in hand (5), on table 3 (6..9); fridge 4
// closed, open 4..6, closed; apple 6 in the fridge, detected while the fridge is open; book 5 on
// table 1, visible in 0..2 but never detected. One spurious detection in frame 7.
//   observations: table1 6 (0..5), mug 10, fridge 10, apple 3 (4..6), table3 4 (6..9).
GroundTruth scene() {
  GroundTruth gt;
  gt.scenario = "unit_scene";
  gt.noise = "none";
  gt.seed = 3;
  auto object = [&](int id, const char* name, const char* category, const char* kind) {
    GtObject o;
    o.id = id;
    o.name = name;
    o.category = category;
    o.kind = kind;
    return o;
  };
  GtObject table1 = object(1, "table_1", "table", "receptacle");
  table1.boxes = {seg(0, 9, box(0, 0, 0, 1, 1, 0.75))};
  table1.states = {seg(0, 9, ObjectState::kNormal)};
  GtObject mug = object(2, "mug_1", "mug", "pickable");
  mug.boxes = {seg(0, 4, box(0.2, 0.2, 0.75, 0.3, 0.3, 0.85)),
               seg(5, 5, box(1.2, 0.5, 1.0, 1.3, 0.6, 1.1)),
               seg(6, 9, box(2.4, 0.4, 0.75, 2.5, 0.5, 0.85))};
  mug.states = {seg(0, 4, ObjectState::kNormal), seg(5, 5, ObjectState::kInHand),
                seg(6, 9, ObjectState::kNormal)};
  mug.relations = {seg(0, 4, std::vector<RelatedObject>{{Relation::kOn, 1}}),
                   seg(5, 5, std::vector<RelatedObject>{}),
                   seg(6, 9, std::vector<RelatedObject>{{Relation::kOn, 3}})};
  GtObject table3 = object(3, "table_2", "table", "receptacle");
  table3.boxes = {seg(0, 9, box(2, 0, 0, 3, 1, 0.75))};
  GtObject fridge = object(4, "fridge", "fridge", "articulated");
  fridge.boxes = {seg(0, 9, box(4, 0, 0, 5, 1, 1.8))};
  fridge.states = {seg(0, 3, ObjectState::kClose), seg(4, 6, ObjectState::kOpen),
                   seg(7, 9, ObjectState::kClose)};
  GtObject book = object(5, "book_1", "book", "pickable");
  book.boxes = {seg(0, 9, box(0.5, 0.5, 0.75, 0.7, 0.6, 0.8))};
  book.relations = {seg(0, 9, std::vector<RelatedObject>{{Relation::kOn, 1}})};
  GtObject apple = object(6, "apple_1", "apple", "pickable");
  apple.boxes = {seg(0, 9, box(4.3, 0.3, 0.5, 4.4, 0.4, 0.6))};
  apple.relations = {seg(0, 9, std::vector<RelatedObject>{{Relation::kIn, 4}})};
  gt.objects = {table1, mug, table3, fridge, book, apple};

  const std::vector<std::vector<int>> detections = {
      {1, 2, 4},    {1, 2, 4},    {1, 2, 4},    {1, 2, 4}, {1, 2, 4, 6},
      {2, 4, 6, 1}, {3, 2, 4, 6}, {3, 2, 0, 4}, {3, 2, 4}, {2, 3, 4}};
  for (int f = 0; f < 10; ++f) {
    GtFrame fr;
    fr.frame = f;
    fr.stamp = StampNs(f) * 66'666'667;
    fr.detections = detections[std::size_t(f)];
    for (int g : fr.detections) {
      if (g != 0) fr.visible.push_back(g);
    }
    if (f <= 2) fr.visible.push_back(5);
    gt.frames.push_back(fr);
  }
  gt.events = {{5, "pick", 2, 1, "camera_wearer", "#C C picks the mug from the table"},
               {6, "place", 2, 3, "camera_wearer", "#C C places the mug on the table"}};
  return gt;
}

ObjectEntry& entry(MemorySnapshot& s, ObjectId id) {
  for (ObjectEntry& e : s.entries) {
    if (e.id == id) return e;
  }
  throw std::runtime_error("no entry " + std::to_string(id));
}

// Re-points the observations of GT object `g` at frames > k to memory id `to`.
void split_after(const GroundTruth& gt, MemorySnapshot& s, int g, FrameId k, ObjectId to) {
  for (FrameRecord& f : s.frames) {
    if (f.frame_id <= k) continue;
    for (FrameObservation& o : f.observations) {
      if (gt.frames[std::size_t(f.frame_id)].detections[std::size_t(o.detection)] == g) {
        o.object_id = to;
      }
    }
  }
}

TEST(Evaluation, OracleMemoryIsPerfect) {
  const GroundTruth gt = scene();
  const MemorySnapshot oracle = oracle_memory(gt);
  ASSERT_EQ(oracle.entries.size(), 5u);  // the book was never detected
  ASSERT_EQ(oracle.frames.size(), 10u);
  const Evaluation e = evaluate(gt, oracle);
  EXPECT_EQ(e.eval_frame, 9);
  EXPECT_EQ(e.gt_objects, 6);
  EXPECT_EQ(e.gt_detected, 5);
  EXPECT_EQ(e.matched, 5);
  EXPECT_DOUBLE_EQ(*e.precision, 1.0);
  EXPECT_DOUBLE_EQ(*e.recall, 1.0);
  EXPECT_NEAR(*e.mean_iou, 1.0, 1e-9);
  EXPECT_DOUBLE_EQ(*e.centre_error_m, 0.0);
  EXPECT_DOUBLE_EQ(*e.category_accuracy, 1.0);
  EXPECT_EQ(e.observations, 33);
  EXPECT_EQ(e.spurious_observations, 0);  // the oracle drops the spurious detection
  EXPECT_EQ(e.gt_observed, 5);
  EXPECT_DOUBLE_EQ(*e.purity, 1.0);
  EXPECT_DOUBLE_EQ(*e.fragmentation, 1.0);
  EXPECT_EQ(*e.id_switches, 0);
  EXPECT_EQ(*e.duplicates, 0);
  EXPECT_EQ(e.gt_moved, 1);  // the mug
  EXPECT_EQ(e.moved_evaluated, 1);
  EXPECT_DOUBLE_EQ(*e.dynamic_reid_rate, 1.0);
  EXPECT_EQ(*e.false_dynamic, 0);
  EXPECT_EQ(e.gt_relations, 2);      // mug on table 3, apple in fridge (the book is not detected)
  EXPECT_EQ(e.memory_relations, 2);  // both directions stored, counted once
  EXPECT_DOUBLE_EQ(*e.relation_precision, 1.0);
  EXPECT_DOUBLE_EQ(*e.relation_recall, 1.0);
  EXPECT_EQ(e.state_changed_objects, 2);  // mug (in hand) and fridge (open)
  EXPECT_DOUBLE_EQ(*e.state_accuracy, 1.0);
  EXPECT_EQ(e.where_is_queries, 5);
  EXPECT_EQ(e.where_is_answered, 5);
  EXPECT_DOUBLE_EQ(*e.where_is_l2_m, 0.0);
  EXPECT_DOUBLE_EQ(*e.where_is_success, 1.0);
  EXPECT_DOUBLE_EQ(*e.where_is_success_vq3d, 1.0);

  const GtObjectEvaluation& mug = e.objects[1];
  EXPECT_EQ(mug.gt_id, 2);
  EXPECT_TRUE(mug.moved);
  EXPECT_EQ(mug.move_frame, 6);  // first frame on table 3
  EXPECT_EQ(mug.majority_before, 2);
  EXPECT_EQ(mug.majority_after, 2);
  EXPECT_FALSE(e.objects[4].detected);  // the book
}

TEST(Evaluation, SplittingTheMugAfterFrameSixCostsWhatTheDefinitionsSay) {
  const GroundTruth gt = scene();
  MemorySnapshot s = oracle_memory(gt);
  // Frames 7, 8, 9 of the mug go to a new object 99, 1 cm beside the mug (IoU 0.818 < 1, so the
  // matching keeps object 2 for the mug).
  ObjectEntry extra = entry(s, 2);
  extra.id = 99;
  extra.related.clear();
  extra.box.min.x() += 0.01;
  extra.box.max.x() += 0.01;
  s.entries.push_back(extra);
  split_after(gt, s, 2, 6, 99);
  const Evaluation e = evaluate(gt, s);
  // mug: 7 of 10 observations under id 2 -> purity (4 + 0.7) / 5; ids {2, 99}.
  EXPECT_DOUBLE_EQ(*e.purity, 4.7 / 5.0);
  EXPECT_DOUBLE_EQ(*e.fragmentation, 6.0 / 5.0);
  EXPECT_EQ(*e.id_switches, 1);
  EXPECT_EQ(*e.duplicates, 1);  // 99's majority GT object is the mug, as is 2's
  EXPECT_EQ(e.objects[1].memory_ids, 2);
  EXPECT_EQ(e.objects[1].majority_id, 2);
  // After the move (frames 6..9): ids 2, 99, 99, 99 -> 99; before: 2. Not re-identified.
  EXPECT_EQ(e.objects[1].majority_after, 99);
  EXPECT_DOUBLE_EQ(*e.dynamic_reid_rate, 0.0);
  // Six memory objects, five matched.
  EXPECT_EQ(e.matched, 5);
  EXPECT_DOUBLE_EQ(*e.precision, 5.0 / 6.0);
  EXPECT_DOUBLE_EQ(*e.recall, 1.0);
  EXPECT_EQ(e.objects[1].matched_id, 2);
  // "Where is the mug" still answers with object 2, which is where the mug is.
  EXPECT_DOUBLE_EQ(*e.where_is_success, 1.0);
  EXPECT_DOUBLE_EQ(*e.relation_precision, 1.0);

  // Split after frame 7 instead: after the move 2, 2, 99, 99 -> tie, the smaller id (2) wins.
  MemorySnapshot s2 = oracle_memory(gt);
  s2.entries.push_back(extra);
  split_after(gt, s2, 2, 7, 99);
  const Evaluation e2 = evaluate(gt, s2);
  EXPECT_DOUBLE_EQ(*e2.purity, 4.8 / 5.0);
  EXPECT_EQ(*e2.id_switches, 1);
  EXPECT_DOUBLE_EQ(*e2.dynamic_reid_rate, 1.0);
}

TEST(Evaluation, AlternatingIdsCountEverySwitch) {
  const GroundTruth gt = scene();
  MemorySnapshot s = oracle_memory(gt);
  // The fridge's observations alternate 4, 77, 4, 77, ... over its ten frames: 9 switches.
  for (FrameRecord& f : s.frames) {
    for (FrameObservation& o : f.observations) {
      if (o.object_id == 4 && f.frame_id % 2 == 1) o.object_id = 77;
    }
  }
  const Evaluation e = evaluate(gt, s);
  EXPECT_EQ(*e.id_switches, 9);
  EXPECT_DOUBLE_EQ(*e.purity, (4.0 + 0.5) / 5.0);  // 5 and 5: the tie goes to id 4
  EXPECT_EQ(e.objects[3].majority_id, 4);
  EXPECT_EQ(*e.duplicates, 1);
  // 77 is not an entry: nothing changes in the final memory.
  EXPECT_DOUBLE_EQ(*e.precision, 1.0);
}

TEST(Evaluation, ShiftedBoxesLowerPrecisionRecallAndWhereIs) {
  const GroundTruth gt = scene();
  {
    MemorySnapshot s = oracle_memory(gt);
    entry(s, 1).box.min.x() += 1.0;  // table 1 one metre off: IoU 0 with its truth
    entry(s, 1).box.max.x() += 1.0;
    const Evaluation e = evaluate(gt, s);
    EXPECT_EQ(e.matched, 4);
    EXPECT_DOUBLE_EQ(*e.precision, 0.8);
    EXPECT_DOUBLE_EQ(*e.recall, 0.8);
    EXPECT_DOUBLE_EQ(*e.centre_error_m, 0.0);  // the four others are exact
    EXPECT_EQ(e.objects[0].matched_id, -1);
    EXPECT_DOUBLE_EQ(*e.where_is_l2_m, 1.0 / 5.0);
    EXPECT_DOUBLE_EQ(*e.where_is_success, 0.8);  // 1 m is beyond 0.5 m
    // 6 exp(-diagonal of 1 x 1 x 0.75 = 1.6008) = 1.21 m > 1 m: a VQ3D success.
    EXPECT_DOUBLE_EQ(*e.where_is_success_vq3d, 1.0);
    EXPECT_DOUBLE_EQ(*e.relation_precision, 1.0);  // table 1 has no relation at the end
  }
  {
    MemorySnapshot s = oracle_memory(gt);
    entry(s, 1).box.min.x() += 0.05;  // 5 cm: IoU 0.95 / 1.05
    entry(s, 1).box.max.x() += 0.05;
    const Evaluation e = evaluate(gt, s);
    EXPECT_EQ(e.matched, 5);
    EXPECT_NEAR(e.objects[0].match_iou, 0.95 / 1.05, 1e-9);
    EXPECT_NEAR(*e.mean_iou, (4.0 + 0.95 / 1.05) / 5.0, 1e-9);
    EXPECT_NEAR(*e.centre_error_m, 0.05 / 5.0, 1e-12);
    EXPECT_NEAR(*e.where_is_l2_m, 0.01, 1e-12);
  }
  {
    MemorySnapshot s = oracle_memory(gt);
    entry(s, 2).box.min.x() += 1.0;  // the mug off: its relation cannot be right any more
    entry(s, 2).box.max.x() += 1.0;
    const Evaluation e = evaluate(gt, s);
    EXPECT_DOUBLE_EQ(*e.relation_precision, 0.5);  // apple in fridge is still right
    EXPECT_DOUBLE_EQ(*e.relation_recall, 0.5);
    EXPECT_EQ(e.state_evaluated, 1);  // the mug's state is not judged without a match
    EXPECT_EQ(e.state_changed_objects, 2);
  }
}

TEST(Evaluation, CategoryMustAgreeForAMatch) {
  const GroundTruth gt = scene();
  MemorySnapshot s = oracle_memory(gt);
  entry(s, 6).category = "orange";  // the apple, right box, wrong label
  const Evaluation e = evaluate(gt, s);
  EXPECT_EQ(e.matched, 4);
  EXPECT_DOUBLE_EQ(*e.precision, 0.8);
  EXPECT_EQ(e.category_pairs, 5);
  EXPECT_DOUBLE_EQ(*e.category_accuracy, 0.8);
  EvaluationConfig any;
  any.match_same_category = false;
  EXPECT_DOUBLE_EQ(*evaluate(gt, s, true, any).precision, 1.0);
}

TEST(Evaluation, FlippedAndOneSidedRelations) {
  const GroundTruth gt = scene();
  {
    MemorySnapshot s = oracle_memory(gt);
    entry(s, 2).related = {{Relation::kIn, 3}};  // mug IN the table
    entry(s, 3).related = {{Relation::kContain, 2}};
    const Evaluation e = evaluate(gt, s);
    EXPECT_EQ(e.memory_relations, 2);
    EXPECT_EQ(e.correct_relations, 1);
    EXPECT_DOUBLE_EQ(*e.relation_precision, 0.5);
    EXPECT_DOUBLE_EQ(*e.relation_recall, 0.5);
  }
  {
    MemorySnapshot s = oracle_memory(gt);  // only the inverses are stored
    entry(s, 2).related.clear();
    entry(s, 6).related.clear();
    const Evaluation e = evaluate(gt, s);
    EXPECT_DOUBLE_EQ(*e.relation_precision, 1.0);
    EXPECT_DOUBLE_EQ(*e.relation_recall, 1.0);
  }
  {
    MemorySnapshot s = oracle_memory(gt);  // an extra, wrong one: mug on table 1 (stale)
    entry(s, 2).related.push_back({Relation::kOn, 1});
    const Evaluation e = evaluate(gt, s);
    EXPECT_DOUBLE_EQ(*e.relation_precision, 2.0 / 3.0);
    EXPECT_DOUBLE_EQ(*e.relation_recall, 1.0);
  }
}

TEST(Evaluation, WrongFinalStateAndFalseDynamic) {
  const GroundTruth gt = scene();
  MemorySnapshot s = oracle_memory(gt);
  entry(s, 4).state = ObjectState::kOpen;  // the fridge was closed again at frame 7
  entry(s, 1).dynamic = true;              // table 1 never moved
  entry(s, 2).dynamic = true;              // the mug did: not a false mark
  const Evaluation e = evaluate(gt, s);
  EXPECT_EQ(e.state_changed_objects, 2);
  EXPECT_EQ(e.state_correct, 1);
  EXPECT_DOUBLE_EQ(*e.state_accuracy, 0.5);
  EXPECT_EQ(e.dynamic_flagged, 2);
  EXPECT_EQ(*e.false_dynamic, 1);
}

TEST(Evaluation, SpuriousDetectionsBecomeUnmatchedMemoryObjects) {
  const GroundTruth gt = scene();
  MemorySnapshot s = oracle_memory(gt);
  ObjectEntry ghost;
  ghost.id = 50;
  ghost.category = "vase";
  ghost.box = box(7, 7, 0, 7.2, 7.2, 0.3);
  s.entries.push_back(ghost);
  s.frames[7].observations.push_back({2, 50});  // frame 7, detection 2 is spurious
  const Evaluation e = evaluate(gt, s);
  EXPECT_EQ(e.spurious_observations, 1);
  EXPECT_DOUBLE_EQ(*e.precision, 5.0 / 6.0);
  EXPECT_DOUBLE_EQ(*e.purity, 1.0);
  EXPECT_EQ(*e.duplicates, 0);  // 50 has no majority GT object
}

TEST(Evaluation, AtFrameJudgesTheMemoryAsOfThatFrame) {
  const GroundTruth gt = scene();
  EvaluationConfig at4;
  at4.at_frame = 4;
  const Evaluation e = evaluate(gt, oracle_memory(gt, 4), true, at4);
  EXPECT_EQ(e.eval_frame, 4);
  EXPECT_EQ(e.gt_detected, 4);  // table 3 is first detected at frame 6
  EXPECT_DOUBLE_EQ(*e.precision, 1.0);
  EXPECT_DOUBLE_EQ(*e.recall, 1.0);
  EXPECT_EQ(e.gt_moved, 0);
  EXPECT_FALSE(e.dynamic_reid_rate.has_value());
  EXPECT_EQ(e.gt_relations, 2);  // mug on table 1, apple in fridge
  EXPECT_DOUBLE_EQ(*e.relation_recall, 1.0);
  // The full memory judged at frame 4 is wrong about the mug (it is on table 3 by then).
  const Evaluation late = evaluate(gt, oracle_memory(gt), true, at4);
  EXPECT_DOUBLE_EQ(*late.precision, 3.0 / 5.0);  // table 3 unmatched too (not in G_det yet)
}

TEST(Evaluation, EmptyMemoryAndEmptyGroundTruth) {
  const GroundTruth gt = scene();
  const Evaluation e = evaluate(gt, MemorySnapshot{});
  EXPECT_FALSE(e.precision.has_value());
  EXPECT_DOUBLE_EQ(*e.recall, 0.0);
  EXPECT_FALSE(e.purity.has_value());
  EXPECT_FALSE(e.fragmentation.has_value());
  EXPECT_EQ(*e.id_switches, 0);
  EXPECT_EQ(*e.duplicates, 0);
  EXPECT_FALSE(e.dynamic_reid_rate.has_value());
  EXPECT_EQ(*e.false_dynamic, 0);
  EXPECT_FALSE(e.relation_precision.has_value());
  EXPECT_DOUBLE_EQ(*e.relation_recall, 0.0);
  EXPECT_FALSE(e.state_accuracy.has_value());
  EXPECT_FALSE(e.where_is_l2_m.has_value());
  EXPECT_DOUBLE_EQ(*e.where_is_success, 0.0);  // nothing answered: every query fails

  const Evaluation none = evaluate(GroundTruth{}, MemorySnapshot{});
  EXPECT_EQ(none.eval_frame, -1);
  EXPECT_FALSE(none.precision.has_value());
  EXPECT_FALSE(none.recall.has_value());
  EXPECT_FALSE(none.where_is_success.has_value());
  // A memory of objects against an empty truth: every object is a false positive.
  MemorySnapshot s = oracle_memory(gt);
  s.frames.clear();
  EXPECT_DOUBLE_EQ(*evaluate(GroundTruth{}, s).precision, 0.0);
}

TEST(Evaluation, MemoryOfAnotherSequenceIsAClearError) {
  const GroundTruth gt = scene();
  MemorySnapshot s = oracle_memory(gt);
  s.frames.push_back(FrameRecord{});
  s.frames.back().frame_id = 42;
  try {
    evaluate(gt, s);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("memory frame 42 is not in the ground truth"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("0..9"), std::string::npos) << e.what();
  }
  MemorySnapshot s2 = oracle_memory(gt);
  s2.frames[3].observations.push_back({7, 1});  // frame 3 has 3 detections
  try {
    evaluate(gt, s2);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("memory frame 3: observation of detection 7"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("lists 3 detections"), std::string::npos) << e.what();
  }
}

using test::TempDir;

TEST(Evaluation, SqliteAndJsonGiveTheSameNumbersForWhatBothHold) {
  const GroundTruth gt = scene();
  MemorySnapshot s = oracle_memory(gt);  // a corrupted one, so the numbers are not all 1
  entry(s, 1).box.min.x() += 0.05;
  entry(s, 1).box.max.x() += 0.05;
  entry(s, 4).state = ObjectState::kOpen;
  entry(s, 2).related = {{Relation::kIn, 3}};
  entry(s, 3).related = {{Relation::kContain, 2}};
  split_after(gt, s, 2, 6, 1);
  TempDir d("evaluation");
  const std::string db = (d.path / "memory.db").string(), js = (d.path / "memory.json").string();
  {
    ObjectStore store(db);
    store.save(s);
  }
  Memory memory;
  memory.load(s);
  std::ofstream(js) << memory_to_json(memory);

  const LoadedMemory from_db = load_memory(db), from_json = load_memory(js);
  EXPECT_EQ(from_db.kind, "sqlite");
  EXPECT_EQ(from_json.kind, "json");
  EXPECT_TRUE(from_db.has_observations);
  EXPECT_FALSE(from_json.has_observations);
  const Evaluation a = evaluate(gt, from_db.snapshot, from_db.has_observations);
  const Evaluation b = evaluate(gt, from_json.snapshot, from_json.has_observations);
  const Evaluation direct = evaluate(gt, s);
  for (const Evaluation* e : {&a, &b}) {
    EXPECT_EQ(e->matched, direct.matched);
    EXPECT_EQ(*e->precision, *direct.precision);
    EXPECT_EQ(*e->recall, *direct.recall);
    EXPECT_EQ(*e->centre_error_m, *direct.centre_error_m);
    EXPECT_EQ(*e->mean_iou, *direct.mean_iou);
    EXPECT_EQ(*e->category_accuracy, *direct.category_accuracy);
    EXPECT_EQ(*e->relation_precision, *direct.relation_precision);
    EXPECT_EQ(*e->relation_recall, *direct.relation_recall);
    EXPECT_EQ(*e->state_accuracy, *direct.state_accuracy);
  }
  EXPECT_DOUBLE_EQ(*direct.relation_precision, 0.5);
  EXPECT_DOUBLE_EQ(*direct.state_accuracy, 0.5);
  // The identity metrics need the observations: the database has them, memory.json does not.
  EXPECT_DOUBLE_EQ(*a.purity, *direct.purity);
  EXPECT_EQ(*a.id_switches, *direct.id_switches);
  EXPECT_EQ(*a.duplicates, *direct.duplicates);
  EXPECT_EQ(*a.where_is_l2_m, *direct.where_is_l2_m);
  EXPECT_DOUBLE_EQ(*a.purity, 4.7 / 5.0);
  EXPECT_FALSE(b.purity.has_value());
  EXPECT_FALSE(b.fragmentation.has_value());
  EXPECT_FALSE(b.id_switches.has_value());
  EXPECT_FALSE(b.duplicates.has_value());
  EXPECT_FALSE(b.dynamic_reid_rate.has_value());
  EXPECT_FALSE(b.false_dynamic.has_value());
  EXPECT_FALSE(b.where_is_success.has_value());
  ASSERT_FALSE(b.notes.empty());
  EXPECT_NE(b.notes.front().find("no per-frame observations"), std::string::npos);

  // The JSON report: the keys of issue 3, null where a figure is not available.
  const nlohmann::json ja = nlohmann::json::parse(evaluation_to_json(a));
  const nlohmann::json jb = nlohmann::json::parse(evaluation_to_json(b));
  for (const char* key :
       {"precision", "recall", "purity", "fragmentation", "id_switches", "duplicates",
        "dynamic_reid_rate", "false_dynamic", "relation_precision", "relation_recall",
        "state_accuracy", "centre_error_m", "where_is_l2_m", "where_is_success"}) {
    EXPECT_TRUE(ja.contains(key)) << key;
    EXPECT_TRUE(jb.contains(key)) << key;
  }
  EXPECT_DOUBLE_EQ(ja["purity"].get<double>(), 4.7 / 5.0);
  EXPECT_TRUE(jb["purity"].is_null());
  EXPECT_EQ(ja["objects"].size(), 6u);
  EXPECT_EQ(ja["counts"]["matched"], 5);
  const std::string table = evaluation_table(a, true);
  EXPECT_NE(table.find("purity"), std::string::npos);
  EXPECT_NE(table.find("mug_1"), std::string::npos);
}

TEST(Evaluation, MalformedMemoryJsonNamesTheEntryAndField) {
  TempDir d("evaluation");
  const std::string js = (d.path / "memory.json").string();
  std::ofstream(js) << R"([{"id": 0, "category": "mug", "min": [0, 0, 0], "max": [1, 1]}])";
  try {
    load_memory(js);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("[0].max"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_memory((d.path / "absent.db").string()), InputError);
}

}  // namespace
}  // namespace pom
