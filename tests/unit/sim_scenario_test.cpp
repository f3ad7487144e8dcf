// Each named scenario's script is reflected in its ground truth: what moves, from where to
// where, the states, the relations, who moved it and what the camera saw. The scenarios run at
// a low resolution (the script and the geometry do not depend on it).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <set>

#include "pom/sim/simulator.hpp"

namespace pom::sim {
namespace {

SimOutput run(const std::string& scenario, int width = 96, int height = 72,
              std::optional<std::uint64_t> seed = std::nullopt,
              const std::function<void(const SimFrame&)>& sink = {}) {
  SimOptions o;
  o.scenario = scenario;
  o.seed = seed;
  o.width = width;
  o.height = height;
  return simulate(o, sink);
}

bool has_relation(const std::vector<RelatedObject>& rel, Relation r, int id) {
  return std::find(rel.begin(), rel.end(), RelatedObject{r, ObjectId(id)}) != rel.end();
}

std::vector<const GtObject*> moved_objects(const GroundTruth& gt) {
  std::vector<const GtObject*> out;
  for (const GtObject& o : gt.objects) {
    if (o.boxes.size() > 1 && o.kind != "articulated") out.push_back(&o);
  }
  return out;
}

// The receptacle an object rests on / in at a frame, by the GT relations (0 if none).
int support_of(const GtObject& o, FrameId f) {
  for (const RelatedObject& r : o.relations_at(f)) {
    if (r.relation == Relation::kOn || r.relation == Relation::kIn) return int(r.other_id);
  }
  return 0;
}

void expect_well_formed(const SimOutput& out) {
  const GroundTruth& gt = out.ground_truth;
  const FrameId last = FrameId(gt.frames.size()) - 1;
  ASSERT_EQ(int(gt.frames.size()), out.script.frames());
  for (std::size_t i = 0; i < gt.frames.size(); ++i) EXPECT_EQ(gt.frames[i].frame, FrameId(i));
  for (const GtObject& o : gt.objects) {
    // Segments are sorted, contiguous and cover the whole sequence.
    ASSERT_FALSE(o.boxes.empty());
    EXPECT_EQ(o.boxes.front().from, 0);
    EXPECT_EQ(o.boxes.back().to, last);
    for (std::size_t k = 1; k < o.boxes.size(); ++k)
      EXPECT_EQ(o.boxes[k].from, o.boxes[k - 1].to + 1);
    ASSERT_FALSE(o.states.empty());
    EXPECT_EQ(o.states.back().to, last);
    ASSERT_FALSE(o.relations.empty());
    EXPECT_EQ(o.relations.back().to, last);
  }
  // Narrations every 2 s, LaViLa style.
  ASSERT_FALSE(out.script.narrations.empty());
  for (std::size_t i = 0; i < out.script.narrations.size(); ++i) {
    const Narration& n = out.script.narrations[i];
    EXPECT_EQ(n.frame, FrameId(30 * i));
    EXPECT_EQ(n.stamp, StampNs(2'000'000'000LL * FrameId(i)));
    EXPECT_EQ(n.text.rfind("#C C ", 0), 0u) << n.text;
    EXPECT_EQ(n.objects.size(), n.object_ids.size());
  }
}

TEST(SimScenario, StaticWalkthroughMovesNothingAndSeesMostObjectsWhole) {
  std::map<int, int> whole;  // GT id -> frames where its box is clear of the 6 % border
  const int W = 160, H = 120;
  const SimOutput out = run("static_walkthrough", W, H, std::nullopt, [&](const SimFrame& f) {
    for (std::size_t i = 0; i < f.input.detections.size(); ++i) {
      const cv::Rect& b = f.input.detections[i].box;
      const double bx = 0.06 * W, by = 0.06 * H;
      if (b.x > bx && b.y > by && b.x + b.width < W - bx && b.y + b.height < H - by)
        ++whole[f.detection_ids[i]];
    }
  });
  expect_well_formed(out);
  const GroundTruth& gt = out.ground_truth;
  EXPECT_TRUE(gt.events.empty());
  EXPECT_GE(out.script.frames(), 300);
  EXPECT_LE(out.script.frames(), 700);
  for (const GtObject& o : gt.objects) {
    EXPECT_EQ(o.boxes.size(), 1u) << o.name;
    EXPECT_EQ(o.relations.size(), 1u) << o.name;
  }
  // Every small object rests where the generator put it, by the engine's relation rules on the
  // true boxes: on an open surface, in a fridge / shelf compartment.
  int pickable = 0, seen_whole = 0;
  for (const SimObject& o : out.apartment.objects) {
    if (o.kind != ObjectKind::kPickable) continue;
    ++pickable;
    const Surface& s = out.apartment.object(o.receptacle).surfaces.at(std::size_t(o.surface));
    EXPECT_TRUE(has_relation(gt.find(o.id)->relations_at(0),
                             s.inside ? Relation::kIn : Relation::kOn, o.receptacle))
        << o.name << " on " << out.apartment.object(o.receptacle).name;
    seen_whole += whole[o.id] >= 3;
  }
  EXPECT_GE(pickable, 20);
  EXPECT_LE(pickable, 60);
  // The walk looks at the main furniture of every room: most small objects are seen whole
  // (fully inside the border band the engine drops) in several frames. Food in the closed
  // fridge cannot be.
  EXPECT_GE(seen_whole, pickable / 2) << seen_whole << " of " << pickable;
  // The walk goes through all four rooms and back.
  std::set<int> rooms;
  for (const CameraSample& c : out.script.camera) rooms.insert(c.room);
  EXPECT_EQ(rooms.size(), 4u);
}

TEST(SimScenario, MoveOneObjectMovesExactlyOneObjectToAnotherReceptacle) {
  const SimOutput out = run("move_one_object");
  expect_well_formed(out);
  const GroundTruth& gt = out.ground_truth;
  const auto moved = moved_objects(gt);
  ASSERT_EQ(moved.size(), 1u);
  const GtObject& x = *moved.front();
  const FrameId last = FrameId(gt.frames.size()) - 1;
  const Aabb before = *x.box_at(0), after = *x.box_at(last);
  EXPECT_GT((after.center() - before.center()).norm(), 0.5);
  const int from = support_of(x, 0), to = support_of(x, last);
  EXPECT_NE(from, 0);
  EXPECT_NE(to, 0);
  EXPECT_NE(from, to);
  ASSERT_EQ(gt.events.size(), 2u);
  EXPECT_EQ(gt.events[0].type, "pick");
  EXPECT_EQ(gt.events[0].object, x.id);
  EXPECT_EQ(gt.events[0].receptacle, from);
  EXPECT_EQ(gt.events[1].type, "place");
  EXPECT_EQ(gt.events[1].receptacle, to);
  for (const GtEvent& e : gt.events) EXPECT_EQ(e.actor, "camera_wearer");
  // In hand from the pick to the place; the inverse relation follows the object.
  EXPECT_EQ(*x.state_at(gt.events[0].frame - 1), ObjectState::kNormal);
  EXPECT_EQ(*x.state_at(gt.events[0].frame), ObjectState::kInHand);
  EXPECT_EQ(*x.state_at(gt.events[1].frame - 1), ObjectState::kInHand);
  EXPECT_EQ(*x.state_at(gt.events[1].frame), ObjectState::kNormal);
  EXPECT_TRUE(x.relations_at(gt.events[0].frame + 2).empty());
  EXPECT_TRUE(has_relation(gt.find(from)->relations_at(0), Relation::kUphold, x.id));
  EXPECT_FALSE(has_relation(gt.find(from)->relations_at(last), Relation::kUphold, x.id));
  EXPECT_TRUE(has_relation(gt.find(to)->relations_at(last), Relation::kUphold, x.id));
  // The pick and the place are narrated at their frames, naming the object and receptacle.
  int narrated = 0;
  for (const Narration& n : out.script.narrations) {
    if (n.verb == "pick" || n.verb == "place") {
      ++narrated;
      EXPECT_EQ(n.object_ids.front(), x.id);
      EXPECT_NE(n.text.find(x.category), std::string::npos) << n.text;
    }
  }
  EXPECT_EQ(narrated, 2);
}

TEST(SimScenario, SwapSameCategoryExchangesTwoObjectsOfOneCategory) {
  const SimOutput out = run("swap_same_category");
  expect_well_formed(out);
  const GroundTruth& gt = out.ground_truth;
  const auto moved = moved_objects(gt);
  ASSERT_EQ(moved.size(), 2u);
  const GtObject& a = *moved[0];
  const GtObject& b = *moved[1];
  EXPECT_EQ(a.category, b.category);
  const FrameId last = FrameId(gt.frames.size()) - 1;
  const int ra = support_of(a, 0), rb = support_of(b, 0);
  ASSERT_NE(ra, 0);
  ASSERT_NE(rb, 0);
  EXPECT_NE(ra, rb);
  EXPECT_EQ(support_of(a, last), rb);
  EXPECT_EQ(support_of(b, last), ra);
  // The second one ends where the first one was.
  const GtObject& second = gt.events[2].object == a.id ? a : b;
  const GtObject& first = second.id == a.id ? b : a;
  EXPECT_LT((second.box_at(last)->center() - first.box_at(0)->center()).head<2>().norm(), 0.05);
  std::vector<std::string> types;
  for (const GtEvent& e : gt.events) types.push_back(e.type);
  EXPECT_EQ(types, (std::vector<std::string>{"pick", "place", "pick", "place"}));
}

TEST(SimScenario, FridgeOpenTakeCloseChangesStatesAndTakesFoodOutOfTheFridge) {
  const SimOutput out = run("fridge_open_take_close");
  expect_well_formed(out);
  const GroundTruth& gt = out.ground_truth;
  const FrameId last = FrameId(gt.frames.size()) - 1;
  const GtObject* fridge = nullptr;
  const GtObject* microwave = nullptr;
  for (const GtObject& o : gt.objects) {
    if (o.category == "fridge") fridge = &o;
    if (o.category == "microwave") microwave = &o;
  }
  ASSERT_TRUE(fridge && microwave);
  for (const GtObject* art : {fridge, microwave}) {
    ASSERT_EQ(art->states.size(), 3u) << art->name;
    EXPECT_EQ(art->states[0].value, ObjectState::kClose);
    EXPECT_EQ(art->states[1].value, ObjectState::kOpen);
    EXPECT_EQ(art->states[2].value, ObjectState::kClose);
    EXPECT_EQ(art->kind, "articulated");
    // The door turns: the box grows while open and is back to the closed box at the end.
    const Aabb closed = *art->box_at(0), open = *art->box_at(art->states[1].to);
    EXPECT_GT(open.volume(), closed.volume() * 1.2) << art->name;
    EXPECT_EQ(*art->box_at(last), closed);
  }
  // One object leaves "in fridge" and ends in the microwave.
  const auto moved = moved_objects(gt);
  ASSERT_EQ(moved.size(), 1u);
  const GtObject& food = *moved.front();
  EXPECT_TRUE(has_relation(food.relations_at(0), Relation::kIn, fridge->id));
  EXPECT_FALSE(has_relation(food.relations_at(last), Relation::kIn, fridge->id));
  EXPECT_TRUE(has_relation(food.relations_at(last), Relation::kIn, microwave->id));
  EXPECT_TRUE(has_relation(fridge->relations_at(0), Relation::kContain, food.id));
  EXPECT_FALSE(has_relation(fridge->relations_at(last), Relation::kContain, food.id));
  std::vector<std::string> types;
  for (const GtEvent& e : gt.events) types.push_back(e.type);
  EXPECT_EQ(types, (std::vector<std::string>{"open", "pick", "close", "open", "place", "close"}));
  // The fridge is open when the food is taken, the microwave when it is put in.
  EXPECT_EQ(*fridge->state_at(gt.events[1].frame), ObjectState::kOpen);
  EXPECT_EQ(*microwave->state_at(gt.events[4].frame), ObjectState::kOpen);
  // The food is visible inside the open fridge before it is taken.
  bool seen_in_fridge = false;
  for (FrameId f = gt.events[0].frame + 15; f < gt.events[1].frame; ++f) {
    const auto& vis = gt.frames[f].visible;
    seen_in_fridge = seen_in_fridge || std::count(vis.begin(), vis.end(), food.id);
  }
  EXPECT_TRUE(seen_in_fridge);
}

TEST(SimScenario, MovedWhileAwayIsMovedByAnotherPersonUnseen) {
  const SimOutput out = run("moved_while_away", 320, 240);
  expect_well_formed(out);
  const GroundTruth& gt = out.ground_truth;
  ASSERT_EQ(gt.events.size(), 1u);
  const GtEvent& e = gt.events.front();
  EXPECT_EQ(e.type, "move_by_other");
  EXPECT_EQ(e.actor, "other_person");
  EXPECT_TRUE(e.narration.empty());
  const GtObject& x = *gt.find(e.object);
  const FrameId last = FrameId(gt.frames.size()) - 1;
  ASSERT_EQ(x.boxes.size(), 2u);
  EXPECT_EQ(x.boxes[1].from, e.frame);
  EXPECT_NE(support_of(x, 0), support_of(x, last));
  EXPECT_EQ(support_of(x, last), e.receptacle);
  // Seen before and after, not around the move.
  auto visible = [&](FrameId f) {
    const auto& v = gt.frames[f].visible;
    return std::find(v.begin(), v.end(), x.id) != v.end();
  };
  bool before = false, after = false;
  for (FrameId f = 0; f < e.frame - 10; ++f) before = before || visible(f);
  for (FrameId f = e.frame + 10; f <= last; ++f) after = after || visible(f);
  EXPECT_TRUE(before);
  EXPECT_TRUE(after);
  for (FrameId f = e.frame - 10; f <= e.frame + 10; ++f) EXPECT_FALSE(visible(f)) << "frame " << f;
  // Nobody narrates the move: no narration but "looks at" names the object.
  for (const Narration& n : out.script.narrations) {
    const bool names_it = std::count(n.object_ids.begin(), n.object_ids.end(), x.id) > 0;
    EXPECT_FALSE(names_it && n.verb != "look") << n.text;
  }
}

TEST(SimScenario, LongRevisitHasDriftingPosesAndComesBack) {
  std::vector<double> err;
  const SimOutput out =
      run("long_revisit_noisy_pose", 64, 48, std::nullopt,
          [&](const SimFrame& f) { err.push_back((f.input.pose.t - f.true_pose.t).norm()); });
  expect_well_formed(out);
  const GroundTruth& gt = out.ground_truth;
  EXPECT_EQ(out.noise.name, "realistic");  // the scenario's default preset
  EXPECT_EQ(gt.noise, "realistic");
  ASSERT_EQ(err.size(), gt.frames.size());
  // The estimate drifts: small at the start, centimetres by the end.
  double start = 0, end = 0;
  for (std::size_t i = 0; i < 30; ++i) start += err[i] / 30;
  for (std::size_t i = err.size() - 100; i < err.size(); ++i) end += err[i] / 100;
  EXPECT_LT(start, 0.03);
  EXPECT_GT(end, 0.01);
  EXPECT_GT(end, start);
  // A loop: the kitchen at the start, every room, the kitchen again, then the next room again.
  std::vector<int> order;
  for (const CameraSample& c : out.script.camera) {
    if (c.room >= 0 && (order.empty() || order.back() != c.room)) order.push_back(c.room);
  }
  ASSERT_GE(order.size(), 6u);
  EXPECT_EQ(std::set<int>(order.begin(), order.end()).size(), 4u);
  const int kitchen = out.apartment.room_of_type(RoomType::kKitchen);
  EXPECT_EQ(order.front(), kitchen);
  EXPECT_GE(std::count(order.begin(), order.end(), kitchen), 2);
  // One object carried from the counter two rooms on.
  ASSERT_EQ(gt.events.size(), 2u);
  EXPECT_EQ(gt.events[0].type, "pick");
  EXPECT_EQ(gt.events[1].type, "place");
  EXPECT_NE(out.apartment.object(gt.events[0].receptacle).room,
            out.apartment.object(gt.events[1].receptacle).room);
  // The ground truth is the true geometry whatever the noise: the same run without noise has
  // the same boxes, states and relations.
  SimOptions clean;
  clean.scenario = "long_revisit_noisy_pose";
  clean.noise = "none";
  clean.width = 64;
  clean.height = 48;
  const SimOutput c = simulate(clean);
  ASSERT_EQ(c.ground_truth.objects.size(), gt.objects.size());
  for (std::size_t i = 0; i < gt.objects.size(); ++i) {
    ASSERT_EQ(c.ground_truth.objects[i].boxes.size(), gt.objects[i].boxes.size());
    for (std::size_t k = 0; k < gt.objects[i].boxes.size(); ++k) {
      EXPECT_EQ(c.ground_truth.objects[i].boxes[k].value, gt.objects[i].boxes[k].value);
    }
    EXPECT_EQ(c.ground_truth.objects[i].relations.size(), gt.objects[i].relations.size());
  }
}

// --seed changes the apartment, the scenario keeps its script. POM_SIM_SEEDS=N sweeps N seeds.
TEST(SimScenario, ScriptsHoldForOtherSeeds) {
  const char* env = std::getenv("POM_SIM_SEEDS");
  const int seeds = env ? std::atoi(env) : 2;
  const std::map<std::string, std::vector<std::string>> events = {
      {"static_walkthrough", {}},
      {"move_one_object", {"pick", "place"}},
      {"swap_same_category", {"pick", "place", "pick", "place"}},
      {"fridge_open_take_close", {"open", "pick", "close", "open", "place", "close"}},
      {"moved_while_away", {"move_by_other"}},
      {"long_revisit_noisy_pose", {"pick", "place"}},
  };
  const std::map<std::string, std::size_t> moved = {
      {"static_walkthrough", 0},     {"move_one_object", 1},  {"swap_same_category", 2},
      {"fridge_open_take_close", 1}, {"moved_while_away", 1}, {"long_revisit_noisy_pose", 1}};
  for (int seed = 101; seed < 101 + seeds; ++seed) {
    for (const ScenarioInfo& info : scenarios()) {
      SimOutput out;
      try {
        out = run(info.name, 40, 30, std::uint64_t(seed));
      } catch (const std::exception& e) {
        ADD_FAILURE() << info.name << " seed " << seed << ": " << e.what();
        continue;
      }
      std::vector<std::string> types;
      for (const GtEvent& e : out.ground_truth.events) types.push_back(e.type);
      EXPECT_EQ(types, events.at(info.name)) << info.name << " seed " << seed;
      EXPECT_EQ(moved_objects(out.ground_truth).size(), moved.at(info.name))
          << info.name << " seed " << seed;
      EXPECT_GE(out.script.frames(), 150) << info.name << " seed " << seed;
      EXPECT_LE(out.script.frames(), 900) << info.name << " seed " << seed;
      const FrameId last = out.script.frames() - 1;
      for (const GtObject* x : moved_objects(out.ground_truth)) {
        EXPECT_NE(support_of(*x, 0), support_of(*x, last))
            << info.name << " seed " << seed << " " << x->name;
        EXPECT_NE(support_of(*x, last), 0) << info.name << " seed " << seed << " " << x->name;
      }
    }
  }
}

}  // namespace
}  // namespace pom::sim
