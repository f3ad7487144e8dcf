// bench_tools: latency of every perception tool (pom::tools::Toolbox::call, in process, with a
// read-only store connection) on a synthetic memory of N objects and M frames: an apartment of
// 20 x 20 m with furniture and small objects on it, built-in colour features, relations, ten
// objects visible per frame, everything also in a SQLite store.
//   bench_tools [--objects 10000] [--frames 10000] [--calls 300] [--keep-db PATH] [--only TOOL]
// Prints p50 / p99 / max (ms) per tool. --keep-db writes the store to PATH (to serve it with
// pom_tool_server --store PATH and time the HTTP round trip).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "pom/memory/object_store.hpp"
#include "pom/tools/toolbox.hpp"

namespace {

using namespace pom;
using nlohmann::json;

struct Args {
  int objects = 10000, frames = 10000, calls = 300;
  std::string keep_db, only;
};

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--objects")
      a.objects = std::atoi(argv[i + 1]);
    else if (k == "--frames")
      a.frames = std::atoi(argv[i + 1]);
    else if (k == "--calls")
      a.calls = std::atoi(argv[i + 1]);
    else if (k == "--keep-db")
      a.keep_db = argv[i + 1];
    else if (k == "--only")
      a.only = argv[i + 1];
    else {
      std::fprintf(stderr, "bench_tools: unknown option %s\n", k.c_str());
      std::exit(2);
    }
  }
  return a;
}

MemorySnapshot synthetic_memory(const Args& a, const tools::TextMatcher& m) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  const char* furniture[] = {"table",  "counter", "desk", "shelf",
                             "fridge", "sofa",    "bed",  "cabinet"};
  const char* small[] = {"mug",    "book",   "bowl",   "vase",    "plate",  "bottle",
                         "phone",  "laptop", "remote", "apple",   "banana", "box",
                         "candle", "jar",    "cup",    "keyboard"};
  const char* colours[] = {"red",  "orange", "yellow", "green", "blue", "purple",
                           "pink", "brown",  "black",  "white", "gray"};
  MemorySnapshot s;
  const int n_furniture = std::max(1, a.objects / 8);
  for (int i = 0; i < a.objects; ++i) {
    ObjectEntry e;
    e.id = i;
    const bool is_furniture = i < n_furniture;
    e.category = is_furniture ? furniture[i % 8] : small[i % 16];
    e.category_votes[e.category] = 5;
    Feature f = *m.colour_feature(colours[rng() % 11]);
    for (float& v : f.values) v += float(0.05 * (u(rng) - 0.5));
    e.obj_feat = f;
    e.ctx_feat = f;
    if (is_furniture) {
      const Eigen::Vector3d c(20 * u(rng), 20 * u(rng), 0);
      e.box = {c, c + Eigen::Vector3d(1.2, 0.7, 0.8)};
    } else {
      const int on = int(rng() % n_furniture);
      const Aabb& top = s.entries[std::size_t(on)].box;
      const Eigen::Vector3d c(top.min.x() + 1.0 * u(rng), top.min.y() + 0.5 * u(rng), top.max.z());
      e.box = {c, c + Eigen::Vector3d(0.1, 0.1, 0.12)};
      e.related.push_back({Relation::kOn, on});
      s.entries[std::size_t(on)].related.push_back({Relation::kUphold, e.id});
    }
    e.observation_count = 10;
    e.first_seen_frame = 0;
    e.last_seen_frame = a.frames - 1;
    s.entries.push_back(std::move(e));
  }
  for (ObjectEntry& e : s.entries) std::sort(e.related.begin(), e.related.end());
  for (int f = 0; f < a.frames; ++f) {
    FrameRecord r;
    r.frame_id = f;
    r.stamp = std::int64_t(f) * 33'333'333;
    r.pose.t = Eigen::Vector3d(20 * u(rng), 20 * u(rng), 1.5);
    r.ctx_feat = *m.colour_feature(colours[f % 11]);
    for (int k = 0; k < 10; ++k) r.visible_ids.push_back(ObjectId(rng() % a.objects));
    std::sort(r.visible_ids.begin(), r.visible_ids.end());
    r.visible_ids.erase(std::unique(r.visible_ids.begin(), r.visible_ids.end()),
                        r.visible_ids.end());
    s.frames.push_back(std::move(r));
  }
  s.version = 1;
  s.next_id = a.objects;
  return s;
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(p * double(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  const tools::TextMatcher matcher;
  MemorySnapshot snap = synthetic_memory(a, matcher);
  const std::string db = a.keep_db.empty()
                             ? (std::filesystem::temp_directory_path() / "bench_tools.db").string()
                             : a.keep_db;
  std::filesystem::remove(db);
  ObjectStore(db).save(snap);
  Memory memory;
  memory.load(snap);
  const StoreReader reader(db);
  const tools::Toolbox box(tools::ToolboxConfig{}, nullptr, nullptr);
  tools::ToolSources src;
  src.objects = &memory;
  src.frames = &memory.frames();
  src.store = &reader;
  src.generation = 1;  // the memory does not change between calls (as in the tool server)
  const std::int64_t mid = a.objects / 2, frame = a.frames / 2;
  const std::vector<std::pair<std::string, json>> calls = {
      {"query_db", {{"sql", "SELECT count(*) FROM Objects WHERE category = 'mug'"}}},
      {"query_db",
       {{"sql",
         "SELECT o.object_id FROM Objects o JOIN Objects_Frames f USING (object_id) WHERE "
         "f.frame_id = " +
             std::to_string(frame)}}},
      {"retrieve_objects_by_appearance", {{"text", "red mug"}}},
      {"retrieve_objects_by_environment", {{"text", "kitchen"}}},
      {"temporal_loc", {{"text", "blue book"}}},
      {"spatial_loc", {{"text", "bedroom"}}},
      {"list_objects", {{"category", "mug"}, {"limit", 20}}},
      {"list_objects", {{"relation", "on"}, {"related_to", 3}}},
      {"get_object", {{"object_id", mid}}},
      {"list_relations", {{"object_id", mid}}},
      {"get_frame", {{"frame_id", frame}}},
      {"inventory", json::object()},
      {"check_action", {{"action", "PICK"}, {"object_id", mid}}},
      {"check_action", {{"action", "PLACE"}, {"object_id", 3}}},
      {"frame_vqa", {{"question", "How many mugs are there?"}, {"frame_id", frame}}},
      {"object_vqa", {{"question", "What color is it?"}, {"object_id", mid}}},
  };
  std::printf(
      "bench_tools: %d objects, %d frames, %d calls per tool (in process, built-in text "
      "matching, no VLM)\n",
      a.objects, a.frames, a.calls);
  std::printf("%-34s %9s %9s %9s\n", "tool", "p50_ms", "p99_ms", "max_ms");
  // `changed`: the memory changes before every call, so the call also makes the tools' object
  // index (the first call after an update in the tool server).
  auto run = [&](const std::string& tool, const json& args, bool changed) {
    std::vector<double> ms;
    for (int i = 0; i < a.calls; ++i) {
      if (changed) ++src.generation;
      const auto t0 = std::chrono::steady_clock::now();
      const tools::ToolResult r = box.call(tool, args, src);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      if (r.text.empty()) std::printf("  (%s gave no text)\n", tool.c_str());
    }
    std::string label = tool;
    if (tool == "query_db" || tool == "list_objects" || tool == "check_action") {
      label += " (" + args.begin().value().dump().substr(0, 14) + ")";
    }
    if (changed) label += " (after a change)";
    std::printf("%-34s %9.3f %9.3f %9.3f\n", label.c_str(), percentile(ms, 0.5),
                percentile(ms, 0.99), percentile(ms, 1.0));
  };
  for (const auto& [tool, args] : calls) {
    if (a.only.empty() || tool == a.only) run(tool, args, false);
  }
  for (const auto& [tool, args] : calls) {
    const bool indexed = tool == "retrieve_objects_by_appearance" ||
                         tool == "retrieve_objects_by_environment" || tool == "temporal_loc" ||
                         tool == "spatial_loc";
    if (indexed && (a.only.empty() || tool == a.only)) run(tool, args, true);
  }
  if (a.keep_db.empty()) std::filesystem::remove(db);
  return 0;
}
