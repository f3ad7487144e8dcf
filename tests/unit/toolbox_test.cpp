// The perception tools (pom::tools::Toolbox) on the demo scene processed with the real engine
// and store: retrieval ranks the named object first, temporal_loc returns frames that show it,
// SQL is sandboxed, the VQA tools answer from the memory or through a (scripted) VLM, and the
// embodied-action preconditions follow Appendix G.

#include "pom/tools/toolbox.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <opencv2/imgcodecs.hpp>
#include <random>

#include "demo_scene.hpp"
#include "pom/llm/chat.hpp"
#include "pom/memory/memory_updater.hpp"
#include "pom/memory/object_store.hpp"
#include "pom/tools/object_index.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

using nlohmann::json;
using tools::Toolbox;
using tools::ToolError;

// The demo scene (red mug carried between two tables, a blue and a purple book, a green bowl,
// a yellow vase), processed once into a memory and its store.
struct Processed {
  test::TempDir dir{"toolbox"};
  std::string db = (dir.path / "memory.db").string();
  Memory memory;
  test::DemoSequence seq = test::make_demo_sequence(320, 240, 60);
  Processed() {
    UpdaterConfig config;
    MemoryUpdater updater(config);
    ObjectStore store(db);
    for (const FrameInput& f : seq.frames) updater.process(f, memory, &store);
  }
};

const Processed& demo() {
  static const Processed p;
  return p;
}

class ToolboxTest : public ::testing::Test {
 protected:
  ToolboxTest() : reader_(demo().db), box_(tools::ToolboxConfig{}, nullptr, nullptr) {
    src_.objects = &demo().memory;
    src_.frames = &demo().memory.frames();
    src_.store = &reader_;
  }
  json call(const std::string& tool, const json& args) { return run(tool, args).result; }
  tools::ToolResult run(const std::string& tool, const json& args) {
    return box_.call(tool, args, src_);
  }
  int status_of(const std::string& tool, const json& args) {
    try {
      run(tool, args);
    } catch (const ToolError& e) {
      return e.status();
    }
    return 200;
  }
  const ObjectEntry* only(const std::string& category) const {
    const ObjectEntry* found = nullptr;
    for (const auto& [id, e] : demo().memory.entries()) {
      if (e.category == category && e.status == TrackStatus::kConfirmed) {
        EXPECT_EQ(found, nullptr) << "two confirmed " << category;
        found = &e;
      }
    }
    return found;
  }
  StoreReader reader_;
  Toolbox box_;
  tools::ToolSources src_;
};

TEST_F(ToolboxTest, AppearanceRetrievalRanksTheNamedObjectFirst) {
  const json mug = call("retrieve_objects_by_appearance", {{"text", "red mug"}});
  ASSERT_FALSE(mug["objects"].empty());
  EXPECT_EQ(mug["objects"][0]["category"], "mug");
  EXPECT_NE(mug["objects"][0]["caption"].get<std::string>().find("red"), std::string::npos)
      << mug.dump();
  // Two books: the colour word decides which comes first.
  for (const char* colour : {"purple", "blue"}) {
    const json books =
        call("retrieve_objects_by_appearance", {{"text", std::string(colour) + " book"}, {"k", 2}});
    ASSERT_EQ(books["objects"].size(), 2u) << books.dump();
    EXPECT_EQ(books["objects"][0]["category"], "book");
    EXPECT_NE(books["objects"][0]["caption"].get<std::string>().find(colour), std::string::npos)
        << books.dump();
  }
  // The text the LLM reads (Appendix F's format).
  const std::string text = run("retrieve_objects_by_appearance", {{"text", "mug"}}).text;
  EXPECT_EQ(text.rfind(
                "The objects that satisfy 'mug' are " + std::to_string(only("mug")->id) + ": '", 0),
            0u)
      << text;
  EXPECT_EQ(run("retrieve_objects_by_appearance", {{"text", "giraffe"}}).text,
            "No object satisfies 'giraffe'.");
}

TEST_F(ToolboxTest, TemporalLocReturnsFramesThatShowTheObject) {
  const ObjectEntry* vase = only("vase");
  ASSERT_NE(vase, nullptr);
  const json r = call("temporal_loc", {{"text", "the yellow vase"}});
  ASSERT_EQ(r["frames"].size(), 5u) << r.dump();
  std::set<FrameId> seen;
  for (const json& f : r["frames"]) {
    const auto ids = f["visible_ids"].get<std::vector<ObjectId>>();
    EXPECT_NE(std::find(ids.begin(), ids.end(), vase->id), ids.end()) << f.dump();
    seen.insert(f["frame_id"].get<FrameId>());
  }
  EXPECT_EQ(seen.size(), 5u);
}

TEST_F(ToolboxTest, SpatialLocLandsAtTheNamedFurniture) {
  const json r = call("spatial_loc", {{"text", "vase"}});
  ASSERT_FALSE(r["positions"].empty()) << r.dump();
  const auto p = r["positions"][0]["position"].get<std::vector<double>>();
  const Eigen::Vector3d c = only("vase")->box.center();
  // The vase's cluster holds what stands within 0.5 m of it, so its centre is near the vase.
  EXPECT_LT((Eigen::Vector3d(p[0], p[1], p[2]) - c).norm(), 0.5) << r.dump();
}

// The retrieval tools keep their object index per generation of the sources: a change under
// the same generation would be missed, a new generation is seen.
TEST_F(ToolboxTest, TheObjectIndexFollowsTheGeneration) {
  Memory copy;
  copy.load(demo().memory.snapshot());
  src_.objects = &copy;
  src_.generation = 7;
  const json before = call("retrieve_objects_by_environment", {{"text", "vase"}});
  ASSERT_FALSE(before["objects"].empty()) << before.dump();
  const ObjectId vase = only("vase")->id;
  EXPECT_EQ(before["objects"][0]["object_id"].get<ObjectId>(), vase) << before.dump();
  // The vase leaves the memory; the next generation no longer names it.
  copy.replicate_removal(vase, copy.version() + 1);
  src_.generation = 8;
  const json after = call("retrieve_objects_by_environment", {{"text", "vase"}});
  for (const json& o : after["objects"]) EXPECT_NE(o["object_id"].get<ObjectId>(), vase);
  // Generation 0 (unknown) makes the index for the call.
  src_.generation = 0;
  EXPECT_EQ(call("retrieve_objects_by_environment", {{"text", "vase"}}), after);
}

// The grid finds what a scan of every point finds: clustered, spread and far-away queries.
TEST(NearestGrid, EqualsABruteForceScan) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (const double spread : {0.5, 5.0, 200.0}) {
    std::vector<Eigen::Vector3d> points;
    for (int i = 0; i < 400; ++i) {
      const double cluster = i % 4 == 0 ? 0.0 : spread;  // a dense clump and a spread field
      points.emplace_back(cluster * u(rng), cluster * u(rng), u(rng));
    }
    const double radius = 3.2;
    const tools::NearestGrid grid(points, radius);
    int found = 0;
    for (int q = 0; q < 2000; ++q) {
      const Eigen::Vector3d p(-8 + (spread + 16) * u(rng), -8 + (spread + 16) * u(rng), 2 * u(rng));
      double best = std::numeric_limits<double>::infinity();
      for (const Eigen::Vector3d& x : points) best = std::min(best, (x - p).squaredNorm());
      if (best > radius * radius) best = std::numeric_limits<double>::infinity();
      const double got = grid.nearest_squared(p);
      if (std::isinf(best)) {
        EXPECT_TRUE(std::isinf(got)) << p.transpose();
      } else {
        ++found;
        EXPECT_DOUBLE_EQ(got, best) << p.transpose();
      }
    }
    EXPECT_GT(found, 100) << spread;  // the test reaches points, not only empty space
  }
  EXPECT_TRUE(std::isinf(tools::NearestGrid({}, 1.0).nearest_squared(Eigen::Vector3d::Zero())));
}

TEST_F(ToolboxTest, QueryDbCountsAndRefusesHostileSql) {
  const json r = call("query_db", {{"sql", "SELECT count(*) FROM Objects WHERE category='book'"}});
  int books = 0;
  for (const auto& [id, e] : demo().memory.entries()) books += e.category == "book";
  EXPECT_EQ(r["rows"][0][0], std::to_string(books));
  EXPECT_EQ(books, 2);
  EXPECT_EQ(run("query_db", {{"sql", "SELECT count(*) FROM Objects WHERE category='book'"}}).text,
            "[(2,)]");
  const std::string before =
      call("query_db", {{"sql", "SELECT count(*) FROM Objects"}})["rows"][0][0];
  for (const char* sql :
       {"DELETE FROM Objects", "DROP TABLE Objects", "UPDATE Objects SET category = 'x'",
        "ATTACH DATABASE '/tmp/x.db' AS x", "PRAGMA writable_schema = 1",
        "SELECT 1; DELETE FROM Objects", "INSERT INTO Objects VALUES (999, 'x', 1)"}) {
    EXPECT_EQ(status_of("query_db", {{"sql", sql}}), 400) << sql;
  }
  // A recursive CTE that never ends is stopped by the time limit; a 10-million-row result is cut.
  tools::ToolboxConfig fast;
  fast.max_query_seconds = 0.2;
  fast.max_rows = 50;
  const Toolbox limited(fast, nullptr, nullptr);
  try {
    limited.call("query_db",
                 {{"sql",
                   "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) SELECT "
                   "count(*) FROM c"}},
                 src_);
    ADD_FAILURE() << "an endless query returned";
  } catch (const ToolError& e) {
    EXPECT_EQ(e.status(), 400);
    EXPECT_NE(std::string(e.what()).find("time limit of 0.2 s"), std::string::npos) << e.what();
  }
  const json big = limited
                       .call("query_db",
                             {{"sql",
                               "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c "
                               "LIMIT 10000000) SELECT x FROM c"}},
                             src_)
                       .result;
  EXPECT_EQ(big["row_count"], 50);
  EXPECT_TRUE(big.contains("note")) << big.dump();
  EXPECT_EQ(call("query_db", {{"sql", "SELECT count(*) FROM Objects"}})["rows"][0][0], before);
}

TEST_F(ToolboxTest, ArgumentsAreChecked) {
  EXPECT_EQ(status_of("no_such_tool", json::object()), 404);
  EXPECT_EQ(status_of("retrieve_objects_by_appearance", json::object()), 400);  // missing
  EXPECT_EQ(status_of("retrieve_objects_by_appearance", {{"text", 3}}), 400);   // type
  EXPECT_EQ(status_of("retrieve_objects_by_appearance", {{"text", "a"}, {"x", 1}}), 400);
  EXPECT_EQ(status_of("retrieve_objects_by_appearance", {{"text", "a"}, {"k", 0}}), 400);
  EXPECT_EQ(status_of("retrieve_objects_by_appearance", {{"text", "  "}}), 400);
  EXPECT_EQ(status_of("get_object", {{"object_id", 123456}}), 404);
  EXPECT_EQ(status_of("get_frame", {{"frame_id", 99999}}), 404);
  EXPECT_EQ(status_of("list_objects", {{"state", "melted"}}), 400);
  EXPECT_EQ(status_of("retrieve_objects_by_appearance", json::array({"mug"})), 400);
  // An id given as a string (LLMs quote numbers) is read as the number.
  EXPECT_EQ(call("get_object", {{"object_id", std::to_string(only("vase")->id)}})["category"],
            "vase");
}

TEST_F(ToolboxTest, VqaFromTheMemorySaysWhatItCannotAnswer) {
  const ObjectEntry* mug = only("mug");
  const json colour =
      call("object_vqa", {{"question", "What color is this object?"}, {"object_id", mug->id}});
  EXPECT_NE(colour["answer"].get<std::string>().find("red"), std::string::npos) << colour.dump();
  EXPECT_FALSE(colour["needs_vlm"].get<bool>());
  const json other =
      call("object_vqa", {{"question", "Is it dishwasher safe?"}, {"object_id", mug->id}});
  EXPECT_TRUE(other["needs_vlm"].get<bool>());
  EXPECT_NE(other["answer"].get<std::string>().find("needs a VLM"), std::string::npos);
  // A frame that shows two objects of one category: the count comes from the objects in it.
  bool asked = false;
  for (const FrameRecord& f : demo().memory.frames()) {
    std::map<std::string, int> n;
    for (ObjectId id : f.visible_ids) {
      if (const ObjectEntry* e = demo().memory.find(id)) ++n[e->category];
    }
    for (const auto& [category, count] : n) {
      if (count != 2 || asked) continue;
      const tools::ToolResult r =
          run("frame_vqa",
              {{"question", "How many " + category + "s are there?"}, {"frame_id", f.frame_id}});
      EXPECT_EQ(r.result["answer"], "2 " + category + ".");
      EXPECT_EQ(r.text.rfind("Description: ", 0), 0u);
      EXPECT_NE(r.text.find("\nAnswer to the question: 2 " + category + "."), std::string::npos)
          << r.text;
      asked = true;
    }
  }
  EXPECT_TRUE(asked) << "no frame shows two objects of a category";
}

// A VLM that records what it was sent and replies in the paper's format.
class ScriptedVlm : public llm::ChatBackend {
 public:
  const std::string& name() const override { return name_; }
  llm::ChatReply complete(const llm::ChatRequest& r) override {
    requests.push_back(r);
    llm::ChatReply reply;
    reply.text = "Description: A red mug on a wooden table.\nAnswer to the question: Yes.";
    return reply;
  }
  std::vector<llm::ChatRequest> requests;

 private:
  std::string name_ = "scripted";
};

TEST_F(ToolboxTest, ObjectVqaSendsTheBestKeyframeWithTheBoxDrawn) {
  auto vlm = std::make_shared<ScriptedVlm>();
  const Toolbox with_vlm(tools::ToolboxConfig{}, nullptr, vlm);
  bool released = false;
  tools::ToolSources src = src_;
  src.release_before_vlm = [&] { released = true; };
  const ObjectEntry* mug = only("mug");
  const tools::ToolResult r = with_vlm.call(
      "object_vqa", {{"question", "Is it dishwasher safe?"}, {"object_id", mug->id}}, src);
  EXPECT_TRUE(released);
  EXPECT_EQ(r.text, "Description: A red mug on a wooden table.\nAnswer to the question: Yes.");
  ASSERT_EQ(vlm->requests.size(), 1u);
  ASSERT_EQ(vlm->requests[0].messages.size(), 1u);
  ASSERT_EQ(vlm->requests[0].messages[0].images.size(), 1u);
  EXPECT_NE(vlm->requests[0].messages[0].text.find("Is it dishwasher safe?"), std::string::npos);
  const std::string& jpeg = vlm->requests[0].messages[0].images[0].bytes;
  const cv::Mat img = cv::imdecode(
      cv::Mat(1, int(jpeg.size()), CV_8UC1, const_cast<char*>(jpeg.data())), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  // The drawn box: pure red pixels (the scene's mug is dark red, never (0, 0, 255)).
  int red = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      red += p[2] > 230 && p[1] < 40 && p[0] < 40;
    }
  }
  EXPECT_GT(red, 50);
  const FrameId key = r.result["keyframe_id"];
  const std::vector<FrameId> seen = reader_.frames_of(mug->id);
  EXPECT_NE(std::find(seen.begin(), seen.end(), key), seen.end());
}

TEST_F(ToolboxTest, ActionPreconditionsFollowAppendixG) {
  const ObjectEntry* mug = only("mug");
  const ObjectEntry* vase = only("vase");
  const json near = json::array({mug->box.center().x() + 0.5, mug->box.center().y(), 1.5});
  EXPECT_TRUE(call("check_action",
                   {{"action", "PICK"}, {"object_id", mug->id}, {"agent_position", near}})["ok"]);
  const json far = json::array({mug->box.center().x() + 5, mug->box.center().y(), 1.5});
  const json r =
      call("check_action", {{"action", "pick"}, {"object_id", mug->id}, {"agent_position", far}});
  EXPECT_FALSE(r["ok"]);
  EXPECT_NE(r["message"].get<std::string>().find("too far away"), std::string::npos);
  ObjectId table = -1;
  for (const auto& [id, e] : demo().memory.entries()) {
    if (e.category == "table") table = id;
  }
  EXPECT_NE(call("check_action",
                 {{"action", "PICK"}, {"object_id", table}, {"agent_position", near}})["message"]
                .get<std::string>()
                .find("cannot be picked up"),
            std::string::npos);
  EXPECT_EQ(call("check_action", {{"action", "PLACE"}, {"object_id", table}})["message"],
            "You have no object in your hand! Cannot perform PLACE action.");
  EXPECT_NE(call("check_action",
                 {{"action", "OPEN"}, {"object_id", vase->id}, {"agent_position", near}})["message"]
                .get<std::string>()
                .find("is not an articulated receptacle"),
            std::string::npos);
  EXPECT_EQ(call("check_action", {{"action", "PICK"}, {"object_id", 98765}})["message"],
            "Object 98765 does not exist!");
  EXPECT_EQ(status_of("check_action", {{"action", "FLY"}, {"object_id", mug->id}}), 400);
  EXPECT_EQ(run("inventory", json::object()).text, "You have nothing in your hand.");
}

TEST_F(ToolboxTest, ListingsFilterAndTellTheHistory) {
  const json mugs = call("list_objects", {{"category", "mug"}});
  EXPECT_EQ(mugs["total"], 1);
  const json on = call("list_objects", {{"relation", "on"}});
  EXPECT_GE(on["total"].get<int>(), 5) << on.dump();  // the small objects stand on the tables
  const json obj = call("get_object", {{"object_id", only("mug")->id}});
  EXPECT_GT(obj["frames"]["count"].get<int>(), 5);
  bool moved = false;
  for (const json& h : obj["history"]) moved = moved || h["field"] == "box";
  EXPECT_TRUE(moved) << "the carried mug's box history is empty";
  EXPECT_FALSE(call("list_relations", json::object())["relations"].empty());
}

TEST(KeyframeStore, KeyframesFollowTheCadenceAndTheBudgetThinsTheOldest) {
  test::TempDir dir("keyframes");
  const std::string db = (dir.path / "m.db").string();
  const auto seq = test::make_demo_sequence(160, 120, 20);
  UpdaterConfig config;
  config.compute_features = false;
  config.keyframes.min_interval_s = 0.2;  // the scene runs at 15 Hz: every third frame
  MemoryUpdater updater(config);
  Memory memory;
  {
    ObjectStore store(db);
    for (std::size_t i = 0; i < 30; ++i) updater.process(seq.frames[i], memory, &store);
  }
  StoreReader reader(db);
  std::vector<FrameId> ids = reader.keyframe_ids();
  ASSERT_EQ(ids.size(), 10u);
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(ids[i], FrameId(3 * i));
  const std::optional<Keyframe> k = reader.keyframe(3);
  ASSERT_TRUE(k);
  EXPECT_EQ(k->intrinsics.width, 160);
  EXPECT_FALSE(
      cv::imdecode(cv::Mat(1, int(k->jpeg.size()), CV_8UC1, const_cast<char*>(k->jpeg.data())),
                   cv::IMREAD_COLOR)
          .empty());
  EXPECT_FALSE(reader.keyframe(4));
  // The in-process memory keeps no images.
  for (const FrameRecord& f : memory.frames()) EXPECT_EQ(f.keyframe, nullptr);

  // A budget of about four keyframes: the store stays under it, the newest is kept and the
  // older part of the stream is the sparser one.
  ObjectStore store(db);
  const std::uint64_t per = store.keyframe_bytes() / 10;
  store.set_keyframe_budget_bytes(4 * per + per / 2);
  for (std::size_t i = 30; i < seq.frames.size(); ++i)
    updater.process(seq.frames[i], memory, &store);
  EXPECT_LE(store.keyframe_bytes(), 4 * per + per / 2 + per);  // JPEG sizes vary a little
  ids = reader.keyframe_ids();
  ASSERT_GE(ids.size(), 2u);
  const FrameId last_frame = seq.frames.back().frame_id;
  EXPECT_GE(ids.back(), last_frame - 3);
  EXPECT_GE(ids[1] - ids[0], ids.back() - ids[ids.size() - 2]);
  EXPECT_EQ(store.keyframe_bytes(), [&] {
    std::uint64_t sum = 0;
    for (FrameId id : ids) sum += reader.keyframe(id)->jpeg.size();
    return sum;
  }());
}

TEST(KeyframeStore, AVersion2StoreIsUpgradedInPlace) {
  test::TempDir dir("upgrade");
  const std::string db = (dir.path / "old.db").string();
  { ObjectStore store(db); }
  {
    // Make it look like a store of the previous schema.
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
    ASSERT_EQ(
        sqlite3_exec(
            raw, "DROP TABLE keyframes; UPDATE meta SET value = '2' WHERE key = 'schema_version'",
            nullptr, nullptr, nullptr),
        SQLITE_OK);
    sqlite3_close(raw);
  }
  ObjectStore store(db);
  StoreReader reader(db);
  EXPECT_EQ(reader.query("SELECT value FROM meta WHERE key = 'schema_version'", 10, 1)[1][0], "3");
  EXPECT_TRUE(reader.keyframe_ids().empty());
}

}  // namespace
}  // namespace pom
