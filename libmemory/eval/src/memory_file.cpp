#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "final_frame.hpp"
#include "pom/eval/evaluation.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/store_reader.hpp"

// Memories to score: pom_offline's memory.json, a POM SQLite file, and the oracle's memory.

namespace pom {

namespace {

using json = nlohmann::json;

}  // namespace

MemorySnapshot read_memory_json(const std::string& path) {
  const std::string where = "memory " + path;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(where + ": cannot open the file");
  json doc;
  try {
    doc = json::parse(in);
  } catch (const json::exception& e) {
    throw InputError(where + ": not valid JSON: " + e.what());
  }
  auto fail = [&](const std::string& p, const std::string& what) {
    throw InputError(where + ": " + p + ": " + what);
  };
  if (!doc.is_array()) fail("(top level)", "expected the list of entries of memory_to_json");
  auto number = [&](const json& v, const std::string& p) {
    if (!v.is_number()) fail(p, "expected a number, got " + v.dump());
    return v.get<double>();
  };
  auto integer = [&](const json& v, const std::string& p) {
    if (!v.is_number_integer()) fail(p, "expected an integer, got " + v.dump());
    return v.get<std::int64_t>();
  };
  auto string = [&](const json& v, const std::string& p) {
    if (!v.is_string()) fail(p, "expected a string, got " + v.dump());
    return v.get<std::string>();
  };
  auto vec3 = [&](const json& v, const std::string& p) {
    if (!v.is_array() || v.size() != 3) fail(p, "expected [x, y, z], got " + v.dump());
    return Eigen::Vector3d(number(v[0], p + "[0]"), number(v[1], p + "[1]"),
                           number(v[2], p + "[2]"));
  };
  MemorySnapshot s;
  std::set<ObjectId> ids;
  for (std::size_t i = 0; i < doc.size(); ++i) {
    const json& j = doc[i];
    const std::string p = "[" + std::to_string(i) + "]";
    if (!j.is_object()) fail(p, "expected an object");
    for (const char* key : {"id", "category", "min", "max"}) {
      if (!j.contains(key)) fail(p + "." + key, "missing (required)");
    }
    ObjectEntry e;
    e.id = integer(j["id"], p + ".id");
    if (e.id < 0 || !ids.insert(e.id).second) fail(p + ".id", "negative or repeated id");
    e.category = string(j["category"], p + ".category");
    e.box.min = vec3(j["min"], p + ".min");
    e.box.max = vec3(j["max"], p + ".max");
    if (!e.box.valid()) fail(p + ".max", "not a finite box with min <= max");
    try {
      if (j.contains("state")) e.state = object_state_from_string(string(j["state"], p + ".state"));
    } catch (const InputError& x) {
      fail(p + ".state", x.what());
    }
    if (j.contains("relations")) {
      const json& rel = j["relations"];
      if (!rel.is_array()) fail(p + ".relations", "expected an array");
      for (std::size_t k = 0; k < rel.size(); ++k) {
        const std::string rp = p + ".relations[" + std::to_string(k) + "]";
        if (!rel[k].is_object() || !rel[k].contains("relation") || !rel[k].contains("id")) {
          fail(rp, "expected {\"relation\": ..., \"id\": ...}");
        }
        RelatedObject r;
        try {
          r.relation = relation_from_string(string(rel[k]["relation"], rp + ".relation"));
        } catch (const InputError& x) {
          fail(rp + ".relation", x.what());
        }
        r.other_id = integer(rel[k]["id"], rp + ".id");
        e.related.push_back(r);
      }
      std::sort(e.related.begin(), e.related.end());
    }
    try {
      if (j.contains("status")) {
        e.status = track_status_from_string(string(j["status"], p + ".status"));
      }
    } catch (const InputError& x) {
      fail(p + ".status", x.what());
    }
    if (j.contains("dynamic")) {
      if (!j["dynamic"].is_boolean()) fail(p + ".dynamic", "expected true or false");
      e.dynamic = j["dynamic"].get<bool>();
    }
    if (j.contains("observations")) {
      e.observation_count = std::uint32_t(integer(j["observations"], p + ".observations"));
    }
    if (j.contains("first_seen_frame")) {
      e.first_seen_frame = integer(j["first_seen_frame"], p + ".first_seen_frame");
    }
    if (j.contains("last_seen_frame")) {
      e.last_seen_frame = integer(j["last_seen_frame"], p + ".last_seen_frame");
    }
    if (j.contains("revision")) e.revision = std::uint64_t(integer(j["revision"], p + ".revision"));
    if (j.contains("category_votes")) {
      if (!j["category_votes"].is_object()) fail(p + ".category_votes", "expected an object");
      for (const auto& [k, v] : j["category_votes"].items()) {
        e.category_votes[k] = int(integer(v, p + ".category_votes." + k));
      }
    }
    s.next_id = std::max(s.next_id, e.id + 1);
    s.entries.push_back(std::move(e));
  }
  std::sort(s.entries.begin(), s.entries.end(),
            [](const ObjectEntry& a, const ObjectEntry& b) { return a.id < b.id; });
  return s;
}

LoadedMemory load_memory(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError("memory " + path + ": no such file");
  char head[16] = {};
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError("memory " + path + ": cannot open the file");
    in.read(head, sizeof head);
  }
  LoadedMemory out;
  if (std::string(head, sizeof head) == std::string("SQLite format 3\0", 16)) {
    out.kind = "sqlite";
    out.has_observations = true;
    out.snapshot = StoreReader(path).load();  // read-only: the owner may still be writing it
  } else {
    out.kind = "json";
    out.has_observations = false;
    out.snapshot = read_memory_json(path);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// The oracle

MemorySnapshot oracle_memory(const GroundTruth& gt, FrameId at_frame) {
  const FrameId t = at_frame >= 0 ? at_frame : std::numeric_limits<FrameId>::max();
  MemorySnapshot s;
  std::map<int, ObjectEntry> entries;
  for (const GtFrame& f : gt.frames) {
    if (f.frame > t) break;
    FrameRecord rec;
    rec.frame_id = f.frame;
    rec.stamp = f.stamp;
    for (std::size_t d = 0; d < f.detections.size(); ++d) {
      const int g = f.detections[d];
      if (g == 0) continue;
      rec.observations.push_back({int(d), ObjectId(g)});
      rec.visible_ids.push_back(g);
      ObjectEntry& e = entries[g];
      if (e.observation_count == 0) {
        e.first_seen_frame = f.frame;
        e.first_seen_stamp = f.stamp;
      }
      ++e.observation_count;
      e.last_seen_frame = f.frame;
      e.last_seen_stamp = f.stamp;
    }
    std::sort(rec.visible_ids.begin(), rec.visible_ids.end());
    rec.visible_ids.erase(std::unique(rec.visible_ids.begin(), rec.visible_ids.end()),
                          rec.visible_ids.end());
    s.frames.push_back(std::move(rec));
  }
  const FrameId last = gt.frames.empty() ? t : std::min(t, gt.frames.back().frame);
  for (auto& [g, e] : entries) {
    const GtObject* o = gt.find(g);
    if (o == nullptr) {
      throw InputError("ground truth: a detection names object " + std::to_string(g) +
                       ", which is not in its objects");
    }
    const FrameId ff = eval_detail::final_frame_of(*o, last);
    e.id = g;
    e.category = o->category;
    e.category_votes[o->category] = int(e.observation_count);
    e.box = o->box_at(ff).value_or(Aabb{});
    e.state = o->state_at(ff).value_or(ObjectState::kNormal);
    e.box_observation_count = e.observation_count;
    e.revision = e.observation_count;
  }
  for (auto& [g, e] : entries) {
    const GtObject* o = gt.find(g);
    for (const RelatedObject& r : o->relations_at(eval_detail::final_frame_of(*o, last))) {
      const auto other = entries.find(int(r.other_id));
      if (other == entries.end()) continue;
      e.related.push_back(r);
      other->second.related.push_back({inverse(r.relation), ObjectId(g)});
    }
  }
  for (auto& [g, e] : entries) {
    std::sort(e.related.begin(), e.related.end());
    e.related.erase(std::unique(e.related.begin(), e.related.end()), e.related.end());
    s.next_id = std::max<ObjectId>(s.next_id, g + 1);
    s.entries.push_back(std::move(e));
  }
  s.version = s.frames.size();
  return s;
}

}  // namespace pom
