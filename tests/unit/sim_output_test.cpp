// What pom_sim writes: the same seed gives identical files, another seed another apartment,
// the folder reads back through libmemory's Dataset and ground-truth reader, the noise presets
// change what they should (and only that), and bad arguments are refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "pom/eval/ground_truth.hpp"
#include "pom/io/dataset.hpp"
#include "pom/sim/sim_cli.hpp"
#include "pom/sim/simulator.hpp"
#include "temp_dir.hpp"

namespace pom::sim {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream is(p, std::ios::binary);
  std::ostringstream ss;
  ss << is.rdbuf();
  return ss.str();
}

SimOptions small(const std::string& scenario, const std::string& noise = "") {
  SimOptions o;
  o.scenario = scenario;
  o.noise = noise;
  o.width = 64;
  o.height = 48;
  return o;
}

TEST(SimOutput, SameSeedWritesIdenticalFiles) {
  const pom::test::TempDir tmp("sim_det");
  const std::string a = tmp / "a", b = tmp / "b";
  const SimOptions o = small("moved_while_away", "hard");  // noise streams are seeded too
  write_scenario(o, a);
  write_scenario(o, b);
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), a));
  }
  std::size_t count_b = 0;
  for (const auto& e : fs::recursive_directory_iterator(b)) count_b += e.is_regular_file();
  ASSERT_GT(files.size(), 100u);
  EXPECT_EQ(files.size(), count_b);
  for (const fs::path& f : files) {
    ASSERT_TRUE(fs::exists(fs::path(b) / f)) << f;
    EXPECT_EQ(slurp(fs::path(a) / f), slurp(fs::path(b) / f)) << f;
  }
}

TEST(SimOutput, DifferentSeedsGiveDifferentApartments) {
  const Apartment a = generate_apartment(1), b = generate_apartment(2), a2 = generate_apartment(1);
  ASSERT_EQ(a.objects.size(), a2.objects.size());
  EXPECT_EQ(a.rooms[0].max, a2.rooms[0].max);
  EXPECT_NE(a.rooms[0].max, b.rooms[0].max);
  auto layout = [](const Apartment& apt) {
    std::vector<std::string> rooms;
    for (const Room& r : apt.rooms) rooms.push_back(r.name);
    std::multiset<std::string> cats;
    for (const SimObject& o : apt.objects) cats.insert(o.category);
    return std::make_pair(rooms, cats);
  };
  EXPECT_NE(layout(a), layout(b));
  // --seed changes the apartment under the same script.
  SimOptions o = small("move_one_object");
  o.seed = 3;
  const SimOutput s3 = simulate(o);
  o.seed = 4;
  const SimOutput s4 = simulate(o);
  EXPECT_FALSE(s3.ground_truth.objects.size() == s4.ground_truth.objects.size() &&
               *s3.ground_truth.objects[0].box_at(0) == *s4.ground_truth.objects[0].box_at(0));
  for (const SimOutput* s : {&s3, &s4}) {
    ASSERT_EQ(s->ground_truth.events.size(), 2u);
    EXPECT_EQ(s->ground_truth.events[0].type, "pick");
    EXPECT_EQ(s->ground_truth.events[1].type, "place");
  }
}

TEST(SimOutput, WrittenScenarioReadsBackThroughTheEngine) {
  const pom::test::TempDir tmp("sim_readback");
  const std::string dir = tmp / "out";
  SimOptions o = small("fridge_open_take_close");
  o.width = 80;
  o.height = 60;
  const SimOutput out = write_scenario(o, dir);
  const Dataset ds = Dataset::open(dir);
  EXPECT_EQ(ds.layout(), "pom");
  ASSERT_EQ(ds.size(), std::size_t(out.script.frames()));
  EXPECT_EQ(ds.intrinsics().width, 80);
  EXPECT_NEAR(ds.intrinsics().fx, out.intrinsics.fx, 1e-9);
  EXPECT_DOUBLE_EQ(ds.depth_scale(), 1000.0);
  const GroundTruth gt = read_ground_truth((fs::path(dir) / "ground_truth.json").string());
  ASSERT_EQ(gt.frames.size(), ds.size());
  EXPECT_EQ(gt.scenario, "fridge_open_take_close");
  EXPECT_EQ(gt.objects.size(), out.apartment.objects.size());
  EXPECT_EQ(gt.events.size(), out.ground_truth.events.size());
  std::size_t detections = 0;
  for (std::size_t i = 0; i < ds.size(); ++i) {
    const DatasetFrameSpec& spec = ds.spec(i);
    ASSERT_EQ(spec.detections.size(), gt.frames[i].detections.size()) << "frame " << i;
    for (std::size_t k = 0; k < spec.detections.size(); ++k) {
      const int id = gt.frames[i].detections[k];
      ASSERT_GT(id, 0);  // no noise: no spurious detection
      EXPECT_EQ(spec.detections[k].category, gt.find(id)->category);
    }
    detections += spec.detections.size();
    EXPECT_LT((spec.pose.t - out.script.camera[i].pose.t).norm(), 1e-9);  // no noise
  }
  EXPECT_GT(detections, ds.size());
  // A frame loads: depth in metres, masks of their box's size (Detection::mask).
  const FrameInput f = ds.load(200);
  EXPECT_EQ(f.depth.cols, 80);
  ASSERT_FALSE(f.detections.empty());
  EXPECT_EQ(f.detections[0].mask.size(), f.detections[0].box.size());
  // detections.jsonl carries the GT id of each detection; narrations.jsonl one line per 2 s.
  std::ifstream dets(fs::path(dir) / "detections.jsonl");
  std::string line;
  std::getline(dets, line);
  const auto j = nlohmann::json::parse(line);
  ASSERT_FALSE(j["detections"].empty());
  EXPECT_EQ(j["detections"][0]["instance"].get<int>(), gt.frames[0].detections[0]);
  std::ifstream nar(fs::path(dir) / "narrations.jsonl");
  std::size_t lines = 0;
  bool open_fridge = false;
  while (std::getline(nar, line)) {
    const auto n = nlohmann::json::parse(line);
    EXPECT_EQ(n["frame"].get<int>(), int(30 * lines));
    EXPECT_EQ(n["objects"].size(), n["object_ids"].size());
    open_fridge = open_fridge || n["text"] == "#C C opens the fridge";
    ++lines;
  }
  EXPECT_EQ(lines, out.script.narrations.size());
  EXPECT_TRUE(open_fridge);
}

struct NoiseFigures {
  double pose_error = 0;  // mean translation error, m
  double holes = 0;       // share of pixels with depth where the truth has some but the output none
  double depth_error = 0;  // mean |z - z_true| where both have depth, m
  long detections = 0, spurious = 0;
  double mask_change = 0;  // mean share of mask pixels that differ from the instance mask
};

NoiseFigures figures(const std::string& noise) {
  NoiseFigures n;
  long pixels = 0, both = 0, frames = 0, masks = 0;
  simulate(small("move_one_object", noise), [&](const SimFrame& f) {
    ++frames;
    n.pose_error += (f.input.pose.t - f.true_pose.t).norm();
    for (int v = 0; v < f.input.depth.rows; ++v) {
      for (int u = 0; u < f.input.depth.cols; ++u) {
        const float z = f.input.depth.at<float>(v, u), zt = f.truth.depth.at<float>(v, u);
        if (zt <= 0) continue;
        ++pixels;
        if (z <= 0) {
          ++n.holes;
        } else {
          ++both;
          n.depth_error += std::abs(z - zt);
        }
      }
    }
    for (std::size_t i = 0; i < f.input.detections.size(); ++i) {
      const int id = f.detection_ids[i];
      ++n.detections;
      if (id == 0) {
        ++n.spurious;
        continue;
      }
      const Detection& d = f.input.detections[i];
      cv::Mat truth = f.truth.instance == id;
      cv::Mat diff;
      cv::bitwise_xor(truth, d.mask, diff);
      n.mask_change += double(cv::countNonZero(diff)) / std::max(1, cv::countNonZero(truth));
      ++masks;
    }
  });
  n.pose_error /= std::max<long>(1, frames);
  n.holes /= std::max<long>(1, pixels);
  n.depth_error /= std::max<long>(1, both);
  n.mask_change /= std::max<long>(1, masks);
  return n;
}

TEST(SimOutput, NoisePresetsChangeWhatTheyShould) {
  const NoiseFigures none = figures("none"), real = figures("realistic"), hard = figures("hard");
  // none: the pose, depth and masks are exact, nothing is spurious.
  EXPECT_EQ(none.pose_error, 0.0);
  EXPECT_EQ(none.holes, 0.0);
  EXPECT_EQ(none.depth_error, 0.0);
  EXPECT_EQ(none.spurious, 0);
  EXPECT_EQ(none.mask_change, 0.0);
  // realistic: millimetres to centimetres of pose error, some holes and depth noise, masks a
  // little off, a few spurious detections; hard: more of everything.
  EXPECT_GT(real.pose_error, 0.001);
  EXPECT_GT(hard.pose_error, real.pose_error);
  EXPECT_GT(real.holes, 0.003);
  EXPECT_GT(hard.holes, real.holes);
  EXPECT_GT(real.depth_error, 0.0005);
  EXPECT_GT(hard.depth_error, real.depth_error);
  EXPECT_GT(real.mask_change, 0.01);
  EXPECT_GT(hard.mask_change, real.mask_change);
  EXPECT_GT(hard.spurious, real.spurious);
  EXPECT_GT(hard.spurious, 0);
  EXPECT_LT(hard.detections - hard.spurious, none.detections);  // missed detections
}

TEST(SimOutput, HardNoiseConfusesCategoriesAndDropsDetections) {
  long total = 0, confused = 0, spurious = 0;
  std::map<FrameId, std::size_t> clean_count;
  const SimOutput clean = simulate(small("static_walkthrough", "none"));
  for (const GtFrame& f : clean.ground_truth.frames) clean_count[f.frame] = f.detections.size();
  long kept = 0, clean_total = 0;
  const SimOutput out = simulate(small("static_walkthrough", "hard"), [&](const SimFrame& f) {
    for (std::size_t i = 0; i < f.input.detections.size(); ++i) {
      const int id = f.detection_ids[i];
      if (id == 0) {
        ++spurious;
        continue;
      }
      ++total;
      ++kept;
      confused += f.input.detections[i].category != clean.apartment.object(id).category;
    }
    clean_total += long(clean_count[f.input.frame_id]);
  });
  EXPECT_EQ(out.ground_truth.frames.size(), clean.ground_truth.frames.size());
  ASSERT_GT(total, 500);
  const double confusion = double(confused) / total, miss = 1.0 - double(kept) / clean_total;
  EXPECT_GT(confusion, 0.03);
  EXPECT_LT(confusion, 0.15);
  EXPECT_GT(miss, 0.08);
  EXPECT_LT(miss, 0.3);
  EXPECT_GT(spurious, 0);
}

TEST(SimOutput, BadArgumentsAreRefusedWithAReason) {
  auto err = [](std::vector<std::string> args) { return parse_sim_cli(args).error; };
  EXPECT_EQ(err({"--scenario", "move_one_object", "--out", "/tmp/x"}), "");
  EXPECT_EQ(
      err({"--scenario", "move_one_object", "--seed", "7", "--noise", "hard", "--out", "/tmp/x"}),
      "");
  EXPECT_NE(err({"--scenario", "no_such", "--out", "/tmp/x"}).find("unknown scenario 'no_such'"),
            std::string::npos);
  EXPECT_NE(err({"--scenario", "move_one_object"}).find("--out is required"), std::string::npos);
  EXPECT_NE(err({"--out", "/tmp/x"}).find("--scenario is required"), std::string::npos);
  EXPECT_NE(err({"--scenario", "move_one_object", "--seed", "-1", "--out", "/x"}).find("--seed"),
            std::string::npos);
  EXPECT_NE(err({"--scenario", "move_one_object", "--seed", "12abc", "--out", "/x"}).find("--seed"),
            std::string::npos);
  EXPECT_NE(err({"--scenario", "move_one_object", "--noise", "medium", "--out", "/x"})
                .find("unknown preset 'medium'"),
            std::string::npos);
  EXPECT_NE(err({"--scenario", "move_one_object", "--width", "10", "--out", "/x"}).find("--width"),
            std::string::npos);
  EXPECT_NE(err({"--scenario", "move_one_object", "--out"}).find("--out needs a value"),
            std::string::npos);
  EXPECT_NE(err({"--frobnicate"}).find("unknown argument '--frobnicate'"), std::string::npos);
  const SimCli ok =
      parse_sim_cli({"--scenario", "swap_same_category", "--seed", "9", "--out", "d"});
  EXPECT_EQ(ok.options.scenario, "swap_same_category");
  ASSERT_TRUE(ok.options.seed.has_value());
  EXPECT_EQ(*ok.options.seed, 9u);
  EXPECT_EQ(ok.out, "d");
  EXPECT_TRUE(parse_sim_cli({"--list"}).error.empty());
  // The library refuses what the parser would (for callers that skip it).
  SimOptions bad;
  bad.scenario = "nope";
  EXPECT_THROW(simulate(bad), std::invalid_argument);
  bad.scenario = "move_one_object";
  bad.noise = "loud";
  EXPECT_THROW(simulate(bad), std::invalid_argument);
}

}  // namespace
}  // namespace pom::sim
