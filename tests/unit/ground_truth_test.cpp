// ground_truth.json (ground_truth.hpp): a written file reads back equal, the accessors follow the
// inclusive segments, and every malformed value is refused with the JSON path that holds it.
#include "pom/eval/ground_truth.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "pom/memory/errors.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

Aabb box(double x0, double y0, double z0, double x1, double y1, double z1) {
  return {Eigen::Vector3d(x0, y0, z0), Eigen::Vector3d(x1, y1, z1)};
}

// A counter (7) holding a mug (3) that is picked at frame 2 and placed back at frame 4; values
// that do not survive a careless writer (0.1 + 0.2, 1e-17, a negative zero).
GroundTruth small() {
  GroundTruth gt;
  gt.scenario = "move_one_object";
  gt.seed = 7;
  gt.noise = "realistic";
  gt.up_axis = "z";
  for (int f = 0; f < 6; ++f) {
    GtFrame fr;
    fr.frame = f;
    fr.stamp = StampNs(f) * 66'666'667;
    fr.visible = {3, 7};
    fr.detections = f == 3 ? std::vector<int>{7, 0} : std::vector<int>{3, 7};
    gt.frames.push_back(fr);
  }
  GtObject counter;
  counter.id = 7;
  counter.name = "counter_1";
  counter.category = "counter";
  counter.kind = "receptacle";
  counter.boxes = {{0, 5, box(0, 0, 0, 2, 0.6, 0.9)}};
  counter.states = {{0, 5, ObjectState::kNormal}};
  counter.relations = {
      {0, 1, {{Relation::kUphold, 3}}}, {2, 3, {}}, {4, 5, {{Relation::kUphold, 3}}}};
  GtObject mug;
  mug.id = 3;
  mug.name = "mug_1";
  mug.category = "mug";
  mug.kind = "pickable";
  mug.boxes = {{0, 1, box(0.1 + 0.2, 0.1, 0.9, 0.4, 0.2, 1.0)},
               {2, 3, box(-0.0, 1e-17, 1.1, 0.1, 0.1, 1.2)},
               {4, 5, box(1.5, 0.1, 0.9, 1.6, 0.2, 1.0)}};
  mug.states = {
      {0, 1, ObjectState::kNormal}, {2, 3, ObjectState::kInHand}, {4, 5, ObjectState::kNormal}};
  mug.relations = {{0, 1, {{Relation::kOn, 7}}}, {4, 5, {{Relation::kOn, 7}}}};
  gt.objects = {counter, mug};
  gt.events = {{2, "pick", 3, 7, "camera_wearer", "#C C picks the mug from the counter"},
               {4, "place", 3, 7, "camera_wearer", "#C C places the mug on the counter"}};
  return gt;
}

using test::TempDir;

TEST(GroundTruth, WriteThenReadGivesTheSameGroundTruth) {
  const GroundTruth gt = small();
  TempDir d("ground_truth");
  const std::string path = (d.path / "ground_truth.json").string();
  write_ground_truth(gt, path);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  const GroundTruth back = read_ground_truth(path);
  EXPECT_EQ(back.scenario, gt.scenario);
  EXPECT_EQ(back.seed, gt.seed);
  EXPECT_EQ(back.noise, gt.noise);
  EXPECT_EQ(back.up_axis, gt.up_axis);
  ASSERT_EQ(back.frames.size(), gt.frames.size());
  for (std::size_t i = 0; i < gt.frames.size(); ++i) {
    EXPECT_EQ(back.frames[i].frame, gt.frames[i].frame);
    EXPECT_EQ(back.frames[i].stamp, gt.frames[i].stamp);
    EXPECT_EQ(back.frames[i].visible, gt.frames[i].visible);
    EXPECT_EQ(back.frames[i].detections, gt.frames[i].detections);
  }
  ASSERT_EQ(back.objects.size(), gt.objects.size());
  for (std::size_t i = 0; i < gt.objects.size(); ++i) {
    const GtObject &a = gt.objects[i], &b = back.objects[i];
    EXPECT_EQ(b.id, a.id);
    EXPECT_EQ(b.name, a.name);
    EXPECT_EQ(b.category, a.category);
    EXPECT_EQ(b.kind, a.kind);
    ASSERT_EQ(b.boxes.size(), a.boxes.size());
    for (std::size_t k = 0; k < a.boxes.size(); ++k) {
      EXPECT_EQ(b.boxes[k].from, a.boxes[k].from);
      EXPECT_EQ(b.boxes[k].to, a.boxes[k].to);
      EXPECT_TRUE(b.boxes[k].value == a.boxes[k].value);  // bit for bit
    }
    ASSERT_EQ(b.states.size(), a.states.size());
    for (std::size_t k = 0; k < a.states.size(); ++k) {
      EXPECT_EQ(b.states[k].value, a.states[k].value);
      EXPECT_EQ(b.states[k].to, a.states[k].to);
    }
    ASSERT_EQ(b.relations.size(), a.relations.size());
    for (std::size_t k = 0; k < a.relations.size(); ++k) {
      EXPECT_EQ(b.relations[k].value, a.relations[k].value);
      EXPECT_EQ(b.relations[k].from, a.relations[k].from);
    }
  }
  ASSERT_EQ(back.events.size(), 2u);
  EXPECT_EQ(back.events[1].frame, 4);
  EXPECT_EQ(back.events[1].type, "place");
  EXPECT_EQ(back.events[1].object, 3);
  EXPECT_EQ(back.events[1].receptacle, 7);
  EXPECT_EQ(back.events[1].actor, "camera_wearer");
  EXPECT_EQ(back.events[1].narration, gt.events[1].narration);
  // The text is the file: writing what was read gives the same bytes.
  EXPECT_EQ(ground_truth_to_json(back), ground_truth_to_json(gt));
}

TEST(GroundTruth, FileHasOneLinePerFrameAndObject) {
  const std::string text = ground_truth_to_json(small());
  const nlohmann::json j = nlohmann::json::parse(text);
  EXPECT_EQ(j["format"], "pom_ground_truth_v1");
  EXPECT_EQ(j["frames"].size(), 6u);
  EXPECT_EQ(j["objects"][1]["states"][1]["state"], "in hand");
  EXPECT_EQ(j["objects"][1]["relations"][0]["relations"][0]["relation"], "on");
  // "{", 5 header lines, then each list: its key line, one line per element, its closing line.
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1 + 5 + (6 + 2) + (2 + 2) + (2 + 2) + 1);
}

TEST(GroundTruth, AccessorsFollowInclusiveSegments) {
  const GroundTruth gt = small();
  const GtObject* mug = gt.find(3);
  ASSERT_NE(mug, nullptr);
  EXPECT_EQ(gt.find(4), nullptr);
  EXPECT_DOUBLE_EQ(mug->box_at(1)->min.z(), 0.9);
  EXPECT_DOUBLE_EQ(mug->box_at(2)->min.z(), 1.1);  // "from" is inclusive
  EXPECT_DOUBLE_EQ(mug->box_at(3)->min.z(), 1.1);  // "to" is inclusive
  EXPECT_DOUBLE_EQ(mug->box_at(5)->min.x(), 1.5);
  EXPECT_FALSE(mug->box_at(6).has_value());
  EXPECT_FALSE(mug->box_at(-1).has_value());
  EXPECT_EQ(*mug->state_at(2), ObjectState::kInHand);
  EXPECT_EQ(*mug->state_at(4), ObjectState::kNormal);
  EXPECT_EQ(mug->relations_at(0), (std::vector<RelatedObject>{{Relation::kOn, 7}}));
  EXPECT_TRUE(mug->relations_at(2).empty());  // a gap: no relation
  EXPECT_EQ(mug->first_frame(), 0);
  EXPECT_EQ(mug->last_frame(), 5);
  EXPECT_EQ(GtObject{}.last_frame(), -1);
}

// Parses the text of small() after `edit`, expecting an InputError whose message holds `path`.
void expect_refused(const std::function<void(nlohmann::json&)>& edit, const std::string& path,
                    const std::string& rule = "") {
  nlohmann::json j = nlohmann::json::parse(ground_truth_to_json(small()));
  edit(j);
  try {
    parse_ground_truth(j.dump(), "gt.json");
    ADD_FAILURE() << "accepted a file with a bad " << path;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("ground truth gt.json: " + path + ":"), std::string::npos) << what;
    EXPECT_NE(what.find(rule), std::string::npos) << what;
  }
}

TEST(GroundTruth, MalformedValuesAreRefusedWithTheirJsonPath) {
  using nlohmann::json;
  expect_refused(
      [](json& j) {
        j["objects"][1]["boxes"][0]["min"] = {0, 1};
      },
      "objects[1].boxes[0].min", "3 finite numbers");
  expect_refused([](json& j) { j["objects"][1]["boxes"][0]["min"][2] = "high"; },
                 "objects[1].boxes[0].min");
  expect_refused([](json& j) { j["objects"][0]["boxes"][0]["max"][0] = -1.0; },
                 "objects[0].boxes[0].max", "below min");
  expect_refused([](json& j) { j["objects"][1]["boxes"][1]["from"] = 1; },
                 "objects[1].boxes[1].from", "overlap");
  expect_refused([](json& j) { j["objects"][1]["boxes"][2]["to"] = 3; }, "objects[1].boxes[2].to",
                 "before it starts");
  expect_refused([](json& j) { j["objects"][1]["boxes"][0].erase("to"); }, "objects[1].boxes[0].to",
                 "missing");
  expect_refused([](json& j) { j["objects"][1]["states"][1]["state"] = "juggled"; },
                 "objects[1].states[1].state", "unknown object state");
  expect_refused(
      [](json& j) { j["objects"][1]["relations"][0]["relations"][0]["relation"] = "under"; },
      "objects[1].relations[0].relations[0].relation", "unknown relation");
  expect_refused([](json& j) { j["objects"][1]["relations"][0]["relations"][0]["id"] = 99; },
                 "objects[1].relations[0].relations[0].id", "not in \"objects\"");
  expect_refused([](json& j) { j["objects"][1]["relations"][0]["relations"][0]["id"] = 3; },
                 "objects[1].relations[0].relations[0].id", "itself");
  expect_refused([](json& j) { j["objects"][1]["id"] = 7; }, "objects[1].id", "used twice");
  expect_refused([](json& j) { j["objects"][1]["id"] = 0; }, "objects[1].id", "> 0");
  expect_refused([](json& j) { j["objects"][1]["kind"] = "edible"; }, "objects[1].kind");
  expect_refused([](json& j) { j["objects"][0].erase("category"); }, "objects[0].category",
                 "missing");
  expect_refused([](json& j) { j["frames"][2]["frame"] = 1; }, "frames[2].frame",
                 "strictly increasing");
  expect_refused([](json& j) { j["frames"][1]["detections"][0] = 42; }, "frames[1].detections[0]",
                 "object 42 is not in \"objects\"");
  expect_refused([](json& j) { j["frames"][1]["detections"][0] = -3; }, "frames[1].detections[0]",
                 ">= 0");
  expect_refused(
      [](json& j) {
        j["frames"][0]["visible"] = {3, 3};
      },
      "frames[0].visible[1]", "twice");
  expect_refused([](json& j) { j["frames"][0]["visible"] = "all"; }, "frames[0].visible",
                 "expected an array");
  expect_refused([](json& j) { j["frames"][0].erase("detections"); }, "frames[0].detections",
                 "missing");
  expect_refused(
      [](json& j) {  // the mug is detected at frame 5 but its boxes end at frame 4
        j["objects"][1]["boxes"][2]["to"] = 4;
        j["frames"][5]["visible"] = {7};
      },
      "frames[5].detections[0]", "has no box at frame 5");
  expect_refused([](json& j) { j["events"][0]["object"] = 12; }, "events[0].object");
  expect_refused([](json& j) { j["events"][0]["frame"] = 1.5; }, "events[0].frame",
                 "expected an integer");
  expect_refused([](json& j) { j["format"] = "pom_ground_truth_v0"; }, "format", "unknown format");
  expect_refused([](json& j) { j.erase("format"); }, "format", "missing");
  expect_refused([](json& j) { j["up_axis"] = "w"; }, "up_axis");
  expect_refused([](json& j) { j["seed"] = "seven"; }, "seed");
  expect_refused([](json& j) { j["objects"] = json::object(); }, "objects", "expected an array");
}

TEST(GroundTruth, UnknownKeysAndOptionalFieldsAreAccepted) {
  nlohmann::json j = nlohmann::json::parse(ground_truth_to_json(small()));
  j["generator"] = "pom_sim 0.1";  // a producer may add fields
  j["frames"][0]["pixels"] = {{"3", 800}};
  j.erase("events");
  j.erase("scenario");
  j["objects"][0].erase("states");
  j["objects"][0].erase("relations");
  j["objects"][0].erase("kind");
  const GroundTruth gt = parse_ground_truth(j.dump(), "gt.json");
  EXPECT_TRUE(gt.events.empty());
  EXPECT_EQ(gt.scenario, "");
  EXPECT_FALSE(gt.objects[0].state_at(0).has_value());
  EXPECT_TRUE(gt.objects[0].relations_at(0).empty());
}

TEST(GroundTruth, UnreadableFilesAndBadJson) {
  TempDir d("ground_truth");
  const std::string path = (d.path / "gt.json").string();
  try {
    read_ground_truth(path);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": cannot open"), std::string::npos) << e.what();
  }
  std::ofstream(path) << "{\"format\": \"pom_ground_truth_v1\", \"frames\": [";
  try {
    read_ground_truth(path);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": not valid JSON"), std::string::npos) << e.what();
  }
  std::ofstream(path) << "[1, 2]";
  EXPECT_THROW(read_ground_truth(path), InputError);
}

TEST(GroundTruth, WriterRefusesWhatTheReaderWouldRefuse) {
  TempDir d("ground_truth");
  const std::string path = (d.path / "gt.json").string();
  GroundTruth gt = small();
  gt.objects[1].boxes[0].value.min.x() = std::nan("");
  try {
    write_ground_truth(gt, path);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("objects[1].boxes[0].min"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  gt = small();
  gt.frames[2].detections = {3, 8};  // no object 8
  EXPECT_THROW(ground_truth_to_json(gt), InputError);
  EXPECT_THROW(write_ground_truth(small(), (d.path / "no" / "such" / "dir.json").string()),
               InputError);
}

}  // namespace
}  // namespace pom
