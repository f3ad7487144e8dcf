#include "pom/eval/ground_truth.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "pom/memory/errors.hpp"
#include "pom/memory/up_axis.hpp"

namespace pom {

namespace {

using json = nlohmann::json;
using ojson = nlohmann::ordered_json;

constexpr const char* kFormat = "pom_ground_truth_v1";

// The segment covering `frame` in a sorted, non-overlapping list, or nullptr.
template <typename T>
const GtSegment<T>* segment_at(const std::vector<GtSegment<T>>& segs, FrameId frame) {
  auto it = std::upper_bound(segs.begin(), segs.end(), frame,
                             [](FrameId f, const GtSegment<T>& s) { return f < s.from; });
  if (it == segs.begin()) return nullptr;
  --it;
  return frame <= it->to ? &*it : nullptr;
}

std::string index_path(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}
std::string key_path(const std::string& path, const char* key) {
  return path.empty() ? std::string(key) : path + "." + key;
}

// Reads one document, failing with "ground truth SOURCE: PATH: rule".
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw InputError("ground truth " + source_ + ": " + (path.empty() ? "" : path + ": ") + what);
  }

  void expect_object(const json& v, const std::string& path) const {
    if (!v.is_object()) fail(path, "expected an object, got " + type_of(v));
  }
  const json* optional(const json& obj, const std::string& path, const char* key) const {
    expect_object(obj, path);
    const auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }
  const json& required(const json& obj, const std::string& path, const char* key) const {
    const json* v = optional(obj, path, key);
    if (v == nullptr) fail(key_path(path, key), "missing (required)");
    return *v;
  }
  std::int64_t integer(const json& v, const std::string& path) const {
    if (!v.is_number_integer()) fail(path, "expected an integer, got " + type_of(v));
    if (v.is_number_unsigned() &&
        v.get<std::uint64_t>() > std::uint64_t(std::numeric_limits<std::int64_t>::max())) {
      fail(path, "integer out of range");
    }
    return v.get<std::int64_t>();
  }
  int object_id(const json& v, const std::string& path, bool allow_zero) const {
    const std::int64_t id = integer(v, path);
    if (id < (allow_zero ? 0 : 1) || id > std::numeric_limits<int>::max()) {
      fail(path, "object id " + std::to_string(id) + " is not " + (allow_zero ? ">= 0" : "> 0"));
    }
    return int(id);
  }
  FrameId frame(const json& v, const std::string& path) const {
    const std::int64_t f = integer(v, path);
    if (f < 0) fail(path, "frame " + std::to_string(f) + " is negative");
    return f;
  }
  std::string string(const json& v, const std::string& path) const {
    if (!v.is_string()) fail(path, "expected a string, got " + type_of(v));
    return v.get<std::string>();
  }
  const json& array(const json& v, const std::string& path) const {
    if (!v.is_array()) fail(path, "expected an array, got " + type_of(v));
    return v;
  }
  Eigen::Vector3d vec3(const json& v, const std::string& path) const {
    if (!v.is_array() || v.size() != 3 ||
        !std::all_of(v.begin(), v.end(), [](const json& x) { return x.is_number(); })) {
      fail(path, "expected 3 finite numbers [x, y, z], got " + v.dump());
    }
    const Eigen::Vector3d p(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
    if (!p.allFinite()) fail(path, "expected 3 finite numbers [x, y, z], got " + v.dump());
    return p;
  }
  std::vector<int> id_list(const json& v, const std::string& path, bool allow_zero) const {
    std::vector<int> out;
    array(v, path);
    for (std::size_t i = 0; i < v.size(); ++i) {
      out.push_back(object_id(v[i], index_path(path, i), allow_zero));
    }
    return out;
  }

  // A sorted list of inclusive, non-overlapping segments; `value` parses one segment's payload.
  template <typename T, typename F>
  std::vector<GtSegment<T>> segments(const json& v, const std::string& path, F value) const {
    std::vector<GtSegment<T>> out;
    array(v, path);
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string p = index_path(path, i);
      GtSegment<T> s;
      s.from = frame(required(v[i], p, "from"), key_path(p, "from"));
      s.to = frame(required(v[i], p, "to"), key_path(p, "to"));
      if (s.to < s.from) {
        fail(key_path(p, "to"), "segment ends (" + std::to_string(s.to) + ") before it starts (" +
                                    std::to_string(s.from) + ")");
      }
      if (!out.empty() && s.from <= out.back().to) {
        fail(key_path(p, "from"),
             "segment starts at " + std::to_string(s.from) + ", not after the previous one ends (" +
                 std::to_string(out.back().to) + "): segments must be sorted and must not overlap");
      }
      s.value = value(v[i], p);
      out.push_back(std::move(s));
    }
    return out;
  }

  static std::string type_of(const json& v) {
    if (v.is_null()) return "null";
    if (v.is_boolean()) return "a boolean";
    if (v.is_number()) return "a number (" + v.dump() + ")";
    if (v.is_string()) return "a string (" + v.dump() + ")";
    if (v.is_array()) return "an array";
    return "an object";
  }

 private:
  std::string source_;
};

GtObject parse_object(const Reader& r, const json& j, const std::string& p) {
  static const std::set<std::string> kKinds = {"pickable", "receptacle", "articulated", "fixed"};
  GtObject o;
  o.id = r.object_id(r.required(j, p, "id"), key_path(p, "id"), false);
  o.category = r.string(r.required(j, p, "category"), key_path(p, "category"));
  if (o.category.empty()) r.fail(key_path(p, "category"), "empty category");
  if (const json* v = r.optional(j, p, "name")) o.name = r.string(*v, key_path(p, "name"));
  if (const json* v = r.optional(j, p, "kind")) {
    o.kind = r.string(*v, key_path(p, "kind"));
    if (!kKinds.count(o.kind)) {
      r.fail(key_path(p, "kind"),
             "unknown kind '" + o.kind + "' (expected pickable, receptacle, articulated or fixed)");
    }
  }
  o.boxes = r.segments<Aabb>(r.required(j, p, "boxes"), key_path(p, "boxes"),
                             [&](const json& s, const std::string& sp) {
                               Aabb b;
                               b.min = r.vec3(r.required(s, sp, "min"), key_path(sp, "min"));
                               b.max = r.vec3(r.required(s, sp, "max"), key_path(sp, "max"));
                               if (!b.valid()) {
                                 r.fail(key_path(sp, "max"), "box max is below min on some axis");
                               }
                               return b;
                             });
  if (const json* v = r.optional(j, p, "states")) {
    o.states = r.segments<ObjectState>(
        *v, key_path(p, "states"), [&](const json& s, const std::string& sp) {
          const std::string word = r.string(r.required(s, sp, "state"), key_path(sp, "state"));
          try {
            return object_state_from_string(word);
          } catch (const InputError& e) {
            r.fail(key_path(sp, "state"), e.what());
          }
        });
  }
  if (const json* v = r.optional(j, p, "relations")) {
    o.relations = r.segments<std::vector<RelatedObject>>(
        *v, key_path(p, "relations"), [&](const json& s, const std::string& sp) {
          const std::string lp = key_path(sp, "relations");
          const json& list = r.array(r.required(s, sp, "relations"), lp);
          std::vector<RelatedObject> rel;
          for (std::size_t k = 0; k < list.size(); ++k) {
            const std::string rp = index_path(lp, k);
            RelatedObject ro;
            const std::string word =
                r.string(r.required(list[k], rp, "relation"), key_path(rp, "relation"));
            try {
              ro.relation = relation_from_string(word);
            } catch (const InputError& e) {
              r.fail(key_path(rp, "relation"), e.what());
            }
            ro.other_id = r.object_id(r.required(list[k], rp, "id"), key_path(rp, "id"), false);
            rel.push_back(ro);
          }
          return rel;
        });
  }
  return o;
}

// Checks every id names an object, and the detected / visible objects exist at that frame.
void check_references(const Reader& r, const GroundTruth& gt) {
  std::map<int, const GtObject*> by_id;
  for (std::size_t i = 0; i < gt.objects.size(); ++i) {
    const GtObject& o = gt.objects[i];
    if (!by_id.emplace(o.id, &o).second) {
      r.fail(key_path(index_path("objects", i), "id"),
             "object id " + std::to_string(o.id) + " is used twice");
    }
  }
  auto existing = [&](int id, const std::string& path) -> const GtObject& {
    const auto it = by_id.find(id);
    if (it == by_id.end()) r.fail(path, "object " + std::to_string(id) + " is not in \"objects\"");
    return *it->second;
  };
  for (std::size_t i = 0; i < gt.frames.size(); ++i) {
    const GtFrame& f = gt.frames[i];
    const std::string fp = index_path("frames", i);
    std::set<int> seen;
    for (std::size_t k = 0; k < f.visible.size(); ++k) {
      const std::string p = index_path(key_path(fp, "visible"), k);
      const GtObject& o = existing(f.visible[k], p);
      if (!seen.insert(o.id).second) r.fail(p, "object " + std::to_string(o.id) + " listed twice");
      if (!o.box_at(f.frame)) {
        r.fail(p, "object " + std::to_string(o.id) + " has no box at frame " +
                      std::to_string(f.frame));
      }
    }
    for (std::size_t k = 0; k < f.detections.size(); ++k) {
      if (f.detections[k] == 0) continue;  // spurious
      const std::string p = index_path(key_path(fp, "detections"), k);
      const GtObject& o = existing(f.detections[k], p);
      if (!o.box_at(f.frame)) {
        r.fail(p, "object " + std::to_string(o.id) + " has no box at frame " +
                      std::to_string(f.frame));
      }
    }
  }
  for (std::size_t i = 0; i < gt.objects.size(); ++i) {
    const GtObject& o = gt.objects[i];
    const std::string op = key_path(index_path("objects", i), "relations");
    for (std::size_t s = 0; s < o.relations.size(); ++s) {
      const std::string sp = key_path(index_path(op, s), "relations");
      for (std::size_t k = 0; k < o.relations[s].value.size(); ++k) {
        const std::string p = key_path(index_path(sp, k), "id");
        const int other = int(o.relations[s].value[k].other_id);
        existing(other, p);
        if (other == o.id) r.fail(p, "object " + std::to_string(o.id) + " is related to itself");
      }
    }
  }
  for (std::size_t i = 0; i < gt.events.size(); ++i) {
    const std::string p = index_path("events", i);
    existing(gt.events[i].object, key_path(p, "object"));
    if (gt.events[i].receptacle != 0) existing(gt.events[i].receptacle, key_path(p, "receptacle"));
  }
}

GroundTruth parse_document(const json& doc, const Reader& r) {
  GroundTruth gt;
  r.expect_object(doc, "");
  const std::string format = r.string(r.required(doc, "", "format"), "format");
  if (format != kFormat) {
    r.fail("format", "unknown format '" + format + "' (expected " + kFormat + ")");
  }
  if (const json* v = r.optional(doc, "", "scenario")) gt.scenario = r.string(*v, "scenario");
  if (const json* v = r.optional(doc, "", "noise")) gt.noise = r.string(*v, "noise");
  if (const json* v = r.optional(doc, "", "seed")) gt.seed = long(r.integer(*v, "seed"));
  if (const json* v = r.optional(doc, "", "up_axis")) {
    gt.up_axis = r.string(*v, "up_axis");
    try {
      UpAxis::parse(gt.up_axis);
    } catch (const InputError& e) {
      r.fail("up_axis", e.what());
    }
  }

  const json& frames = r.array(r.required(doc, "", "frames"), "frames");
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string p = index_path("frames", i);
    GtFrame f;
    f.frame = r.frame(r.required(frames[i], p, "frame"), key_path(p, "frame"));
    if (!gt.frames.empty() && f.frame <= gt.frames.back().frame) {
      r.fail(key_path(p, "frame"), "frame " + std::to_string(f.frame) + " does not follow frame " +
                                       std::to_string(gt.frames.back().frame) +
                                       " (frames must be strictly increasing)");
    }
    if (const json* v = r.optional(frames[i], p, "stamp_ns")) {
      f.stamp = r.integer(*v, key_path(p, "stamp_ns"));
    }
    f.visible = r.id_list(r.required(frames[i], p, "visible"), key_path(p, "visible"), false);
    f.detections =
        r.id_list(r.required(frames[i], p, "detections"), key_path(p, "detections"), true);
    gt.frames.push_back(std::move(f));
  }

  const json& objects = r.array(r.required(doc, "", "objects"), "objects");
  for (std::size_t i = 0; i < objects.size(); ++i) {
    gt.objects.push_back(parse_object(r, objects[i], index_path("objects", i)));
  }

  if (const json* v = r.optional(doc, "", "events")) {
    r.array(*v, "events");
    for (std::size_t i = 0; i < v->size(); ++i) {
      const json& j = (*v)[i];
      const std::string p = index_path("events", i);
      GtEvent e;
      e.frame = r.frame(r.required(j, p, "frame"), key_path(p, "frame"));
      e.type = r.string(r.required(j, p, "type"), key_path(p, "type"));
      if (e.type.empty()) r.fail(key_path(p, "type"), "empty event type");
      e.object = r.object_id(r.required(j, p, "object"), key_path(p, "object"), false);
      if (const json* x = r.optional(j, p, "receptacle")) {
        e.receptacle = r.object_id(*x, key_path(p, "receptacle"), true);
      }
      if (const json* x = r.optional(j, p, "actor")) e.actor = r.string(*x, key_path(p, "actor"));
      if (const json* x = r.optional(j, p, "narration")) {
        e.narration = r.string(*x, key_path(p, "narration"));
      }
      gt.events.push_back(std::move(e));
    }
  }
  check_references(r, gt);
  return gt;
}

ojson vec3_json(const Eigen::Vector3d& p) { return ojson::array({p.x(), p.y(), p.z()}); }

// One line per frame / object / event, so that the file is readable and diffs well.
std::string to_text(const GroundTruth& gt) {
  std::ostringstream out;
  auto dump = [](const ojson& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); };
  auto list = [&](const char* key, const std::vector<ojson>& items, bool last) {
    out << "  " << ojson(key).dump() << ": [";
    for (std::size_t i = 0; i < items.size(); ++i) {
      out << (i == 0 ? "\n    " : ",\n    ") << dump(items[i]);
    }
    out << (items.empty() ? "]" : "\n  ]") << (last ? "\n" : ",\n");
  };
  out << "{\n";
  out << "  \"format\": " << ojson(kFormat).dump() << ",\n";
  out << "  \"scenario\": " << dump(gt.scenario) << ",\n";
  out << "  \"seed\": " << gt.seed << ",\n";
  out << "  \"noise\": " << dump(gt.noise) << ",\n";
  out << "  \"up_axis\": " << dump(gt.up_axis) << ",\n";

  std::vector<ojson> frames;
  for (const GtFrame& f : gt.frames) {
    frames.push_back({{"frame", f.frame},
                      {"stamp_ns", f.stamp},
                      {"visible", f.visible},
                      {"detections", f.detections}});
  }
  list("frames", frames, false);

  std::vector<ojson> objects;
  for (const GtObject& o : gt.objects) {
    ojson boxes = ojson::array(), states = ojson::array(), relations = ojson::array();
    for (const auto& s : o.boxes) {
      boxes.push_back({{"from", s.from},
                       {"to", s.to},
                       {"min", vec3_json(s.value.min)},
                       {"max", vec3_json(s.value.max)}});
    }
    for (const auto& s : o.states) {
      states.push_back(
          {{"from", s.from}, {"to", s.to}, {"state", std::string(to_string(s.value))}});
    }
    for (const auto& s : o.relations) {
      ojson rel = ojson::array();
      for (const RelatedObject& r : s.value) {
        rel.push_back({{"relation", std::string(to_string(r.relation))}, {"id", r.other_id}});
      }
      relations.push_back({{"from", s.from}, {"to", s.to}, {"relations", rel}});
    }
    objects.push_back({{"id", o.id},
                       {"name", o.name},
                       {"category", o.category},
                       {"kind", o.kind},
                       {"boxes", boxes},
                       {"states", states},
                       {"relations", relations}});
    if (o.kind.empty()) objects.back().erase("kind");  // optional; "" is not a kind
  }
  list("objects", objects, false);

  std::vector<ojson> events;
  for (const GtEvent& e : gt.events) {
    events.push_back({{"frame", e.frame},
                      {"type", e.type},
                      {"object", e.object},
                      {"receptacle", e.receptacle},
                      {"actor", e.actor},
                      {"narration", e.narration}});
  }
  list("events", events, true);
  out << "}\n";
  return out.str();
}

}  // namespace

std::optional<Aabb> GtObject::box_at(FrameId frame) const {
  const auto* s = segment_at(boxes, frame);
  return s ? std::optional<Aabb>(s->value) : std::nullopt;
}

std::optional<ObjectState> GtObject::state_at(FrameId frame) const {
  const auto* s = segment_at(states, frame);
  return s ? std::optional<ObjectState>(s->value) : std::nullopt;
}

std::vector<RelatedObject> GtObject::relations_at(FrameId frame) const {
  const auto* s = segment_at(relations, frame);
  return s ? s->value : std::vector<RelatedObject>{};
}

FrameId GtObject::first_frame() const { return boxes.empty() ? -1 : boxes.front().from; }
FrameId GtObject::last_frame() const { return boxes.empty() ? -1 : boxes.back().to; }

const GtObject* GroundTruth::find(int id) const {
  for (const GtObject& o : objects) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

GroundTruth parse_ground_truth(const std::string& text, const std::string& source) {
  const Reader r(source);
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {
    r.fail("", std::string("not valid JSON: ") + e.what());
  }
  return parse_document(doc, r);
}

GroundTruth read_ground_truth(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("ground truth " + path + ": cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError("ground truth " + path + ": read error");
  return parse_ground_truth(text.str(), path);
}

std::string ground_truth_to_json(const GroundTruth& gt) {
  std::string text = to_text(gt);
  parse_ground_truth(text, "(being written)");  // the writer keeps the reader's rules
  return text;
}

void write_ground_truth(const GroundTruth& gt, const std::string& path) {
  const std::string text = to_text(gt);
  parse_ground_truth(text, path + " (being written)");
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError("ground truth " + path + ": cannot write " + tmp);
    out << text;
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw InputError("ground truth " + path + ": write error on " + tmp);
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw InputError("ground truth " + path + ": cannot rename " + tmp + " to it");
  }
}

}  // namespace pom
