#include "pom/eval/evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <tuple>

#include "pom/memory/errors.hpp"
#include "pom/memory/matching.hpp"
#include "pom/memory/object_store.hpp"
#include "pom/memory/spatial.hpp"

namespace pom {

namespace {

using json = nlohmann::json;
using ojson = nlohmann::ordered_json;

constexpr FrameId kNoFrame = -1;

// The last frame <= t covered by a box segment of o, or -1.
FrameId final_frame_of(const GtObject& o, FrameId t) {
  FrameId best = kNoFrame;
  for (const auto& s : o.boxes) {
    if (s.from > t) break;
    best = std::min(s.to, t);
  }
  return best;
}

// The key holding the largest count; ties go to the smaller key (std::map order).
template <typename K>
K majority(const std::map<K, int>& counts, K none) {
  K best = none;
  int n = 0;
  for (const auto& [k, c] : counts) {
    if (c > n) {
      n = c;
      best = k;
    }
  }
  return best;
}

// on(a, b) = {0, a, b}, in(a, b) = {1, a, b}; uphold and contain are turned around.
using CanonicalRelation = std::tuple<int, long long, long long>;
CanonicalRelation canonical(long long a, Relation r, long long b) {
  switch (r) {
    case Relation::kOn:
      return {0, a, b};
    case Relation::kUphold:
      return {0, b, a};
    case Relation::kIn:
      return {1, a, b};
    case Relation::kContain:
      return {1, b, a};
  }
  return {0, a, b};
}

std::optional<double> ratio(double num, double den) {
  return den > 0 ? std::optional<double>(num / den) : std::nullopt;
}

// Observation of one GT object: (frame, detection, memory id), in (frame, detection) order.
struct Seen {
  FrameId frame;
  int detection;
  ObjectId id;
};

// 3D IoU without the epsilon of the re-ID score (spatial.hpp): identical boxes give exactly 1.
double box_iou(const Aabb& a, const Aabb& b) {
  const double inter = intersection_volume(a, b);
  const double uni = a.volume() + b.volume() - inter;
  return uni > 0.0 ? inter / uni : 0.0;
}

struct Matching {
  std::vector<std::pair<int, int>> pairs;  // (index into gt list, index into entries)
  std::vector<double> iou;
};

Matching match_boxes(const std::vector<const GtObject*>& gts, const std::vector<Aabb>& gt_boxes,
                     const std::vector<ObjectEntry>& entries, double min_iou, bool same_category) {
  std::vector<MatchEdge> edges;
  std::map<std::pair<int, int>, double> weight;
  for (std::size_t g = 0; g < gts.size(); ++g) {
    for (std::size_t m = 0; m < entries.size(); ++m) {
      if (same_category && entries[m].category != gts[g]->category) continue;
      if (!entries[m].box.valid()) continue;
      const double v = box_iou(gt_boxes[g], entries[m].box);
      if (v >= min_iou && v > 0.0) {
        edges.push_back({int(g), int(m), v});
        weight[{int(g), int(m)}] = v;
      }
    }
  }
  Matching out;
  out.pairs = max_cardinality_matching(int(gts.size()), int(entries.size()), edges);
  for (const auto& p : out.pairs) out.iou.push_back(weight.at(p));
  return out;
}

}  // namespace

Evaluation evaluate(const GroundTruth& gt, const MemorySnapshot& memory, bool has_observations,
                    const EvaluationConfig& config) {
  if (!(config.match_iou > 0.0 && config.match_iou <= 1.0)) {
    throw InputError("evaluation config: match_iou must be in (0, 1], got " +
                     std::to_string(config.match_iou));
  }
  if (!(config.move_threshold_m > 0.0) || !(config.where_is_radius_m > 0.0)) {
    throw InputError("evaluation config: move_threshold_m and where_is_radius_m must be > 0");
  }
  if (config.at_frame < -1) {
    throw InputError("evaluation config: at_frame must be >= 0 (or -1 for the last GT frame)");
  }

  Evaluation ev;
  ev.config = config;
  ev.has_observations = has_observations;
  ev.gt_objects = int(gt.objects.size());
  ev.memory_objects = int(memory.entries.size());
  ev.memory_frames = int(memory.frames.size());
  const FrameId t = config.at_frame >= 0 ? config.at_frame
                    : gt.frames.empty()  ? std::numeric_limits<FrameId>::max()
                                         : gt.frames.back().frame;
  ev.eval_frame = config.at_frame >= 0 ? config.at_frame
                  : gt.frames.empty()  ? kNoFrame
                                       : gt.frames.back().frame;

  // The memory must belong to this ground truth: its frames are GT frames, its observations
  // name detections of those frames.
  std::map<FrameId, const GtFrame*> gt_frame;
  for (const GtFrame& f : gt.frames) gt_frame[f.frame] = &f;
  const std::string gt_range = gt.frames.empty()
                                   ? "the ground truth has no frames"
                                   : "its frames are " + std::to_string(gt.frames.front().frame) +
                                         ".." + std::to_string(gt.frames.back().frame);
  std::vector<const FrameRecord*> frames;
  for (const FrameRecord& f : memory.frames) {
    const auto it = gt_frame.find(f.frame_id);
    if (it == gt_frame.end()) {
      throw InputError("memory frame " + std::to_string(f.frame_id) +
                       " is not in the ground truth (" + gt_range +
                       "): the memory was not built from this sequence");
    }
    for (const FrameObservation& o : f.observations) {
      if (o.detection < 0 || std::size_t(o.detection) >= it->second->detections.size()) {
        throw InputError(
            "memory frame " + std::to_string(f.frame_id) + ": observation of detection " +
            std::to_string(o.detection) + " but the ground truth lists " +
            std::to_string(it->second->detections.size()) + " detections for that frame");
      }
    }
    frames.push_back(&f);
  }
  std::sort(frames.begin(), frames.end(),
            [](const FrameRecord* a, const FrameRecord* b) { return a->frame_id < b->frame_id; });
  if (!frames.empty() && !gt.frames.empty() && frames.back()->frame_id < ev.eval_frame) {
    ev.notes.push_back("the memory's last frame (" + std::to_string(frames.back()->frame_id) +
                       ") is before the evaluation frame (" + std::to_string(ev.eval_frame) +
                       "): objects detected later count as missed (see --at-frame)");
  }

  // G_det and final frames.
  std::set<int> known, detected;
  for (const GtObject& o : gt.objects) known.insert(o.id);
  for (const GtFrame& f : gt.frames) {
    for (int g : f.detections) {
      if (g != 0 && !known.count(g)) {
        throw InputError("ground truth frame " + std::to_string(f.frame) +
                         ": a detection names "
                         "object " +
                         std::to_string(g) + ", which is not in its objects");
      }
      if (g != 0 && f.frame <= t) detected.insert(g);
    }
  }
  std::vector<const GtObject*> det;  // G_det, in file order
  std::vector<Aabb> det_box;
  std::map<int, int> det_index;  // GT id -> index into det
  for (const GtObject& o : gt.objects) {
    GtObjectEvaluation r;
    r.gt_id = o.id;
    r.name = o.name;
    r.category = o.category;
    r.final_frame = final_frame_of(o, t);
    r.detected = detected.count(o.id) && r.final_frame >= 0;
    if (r.detected) {
      det_index[o.id] = int(det.size());
      det.push_back(&o);
      det_box.push_back(*o.box_at(r.final_frame));
    }
    ev.objects.push_back(r);
  }
  ev.gt_detected = int(det.size());
  std::map<int, GtObjectEvaluation*> result_of;
  for (GtObjectEvaluation& r : ev.objects) result_of[r.gt_id] = &r;
  std::map<ObjectId, const ObjectEntry*> entry_of;
  for (const ObjectEntry& e : memory.entries) entry_of[e.id] = &e;

  // DETECTION.
  const Matching m =
      match_boxes(det, det_box, memory.entries, config.match_iou, config.match_same_category);
  std::map<ObjectId, int> gt_of_entry;  // memory id -> matched GT id
  double centre_sum = 0.0, iou_sum = 0.0;
  for (std::size_t k = 0; k < m.pairs.size(); ++k) {
    const auto [gi, mi] = m.pairs[k];
    const ObjectEntry& e = memory.entries[std::size_t(mi)];
    GtObjectEvaluation& r = *result_of.at(det[std::size_t(gi)]->id);
    r.matched_id = e.id;
    r.match_iou = m.iou[k];
    r.centre_error_m = (det_box[std::size_t(gi)].center() - e.box.center()).norm();
    centre_sum += *r.centre_error_m;
    iou_sum += m.iou[k];
    gt_of_entry[e.id] = r.gt_id;
  }
  ev.matched = int(m.pairs.size());
  ev.precision = ratio(ev.matched, ev.memory_objects);
  ev.recall = ratio(ev.matched, ev.gt_detected);
  ev.centre_error_m = ratio(centre_sum, ev.matched);
  ev.mean_iou = ratio(iou_sum, ev.matched);
  {
    const Matching blind = match_boxes(det, det_box, memory.entries, config.match_iou, false);
    int same = 0;
    for (const auto& [gi, mi] : blind.pairs) {
      same += memory.entries[std::size_t(mi)].category == det[std::size_t(gi)]->category;
    }
    ev.category_pairs = int(blind.pairs.size());
    ev.category_accuracy = ratio(same, ev.category_pairs);
  }

  // IDENTITY.
  std::map<int, std::vector<Seen>> seen;          // GT id -> its observations
  std::map<ObjectId, std::map<int, int>> gts_of;  // memory id -> GT id -> observations
  for (const FrameRecord* f : frames) {
    if (f->frame_id > t) break;
    std::vector<FrameObservation> obs = f->observations;
    std::sort(obs.begin(), obs.end(),
              [](const auto& a, const auto& b) { return a.detection < b.detection; });
    const GtFrame& g = *gt_frame.at(f->frame_id);
    for (const FrameObservation& o : obs) {
      ++ev.observations;
      const int id = g.detections[std::size_t(o.detection)];
      if (id == 0) {
        ++ev.spurious_observations;
        continue;
      }
      seen[id].push_back({f->frame_id, o.detection, o.object_id});
      ++gts_of[o.object_id][id];
    }
  }
  std::map<int, std::map<ObjectId, int>> ids_of;  // GT id -> memory id -> observations
  int switches = 0;
  double purity_sum = 0.0, fragments = 0.0;
  for (const auto& [g, list] : seen) {
    GtObjectEvaluation& r = *result_of.at(g);
    std::map<ObjectId, int>& counts = ids_of[g];
    for (std::size_t k = 0; k < list.size(); ++k) {
      ++counts[list[k].id];
      if (k > 0 && list[k].id != list[k - 1].id) ++r.id_switches;
    }
    r.observations = int(list.size());
    r.memory_ids = int(counts.size());
    r.majority_id = majority<ObjectId>(counts, -1);
    r.purity = double(counts.at(r.majority_id)) / double(list.size());
    purity_sum += *r.purity;
    fragments += r.memory_ids;
    switches += r.id_switches;
  }
  std::map<ObjectId, int> majority_gt;  // memory id -> its majority GT id
  std::map<int, int> ids_per_gt;
  for (const auto& [id, counts] : gts_of) {
    const int g = majority<int>(counts, 0);
    majority_gt[id] = g;
    ++ids_per_gt[g];
  }
  ev.gt_observed = int(seen.size());
  if (has_observations) {
    ev.purity = ratio(purity_sum, ev.gt_observed);
    ev.fragmentation = ratio(fragments, ev.gt_observed);
    ev.id_switches = switches;
    int dups = 0;
    for (const auto& [g, n] : ids_per_gt) dups += std::max(0, n - 1);
    ev.duplicates = dups;
  } else {
    ev.notes.push_back(
        "the memory has no per-frame observations (memory.json): purity, fragmentation, "
        "id_switches, duplicates, dynamic_reid_rate, false_dynamic and where_is_* are not "
        "available; use memory.db");
  }

  // DYNAMIC.
  std::set<int> moved;
  int reid_ok = 0;
  for (const GtObject& o : gt.objects) {
    std::vector<Eigen::Vector3d> c;
    std::vector<FrameId> from;
    for (const auto& s : o.boxes) {
      if (s.from > t) break;
      c.push_back(s.value.center());
      from.push_back(s.from);
    }
    if (c.empty()) continue;
    std::size_t run = c.size() - 1;  // earliest segment of the final run near the final place
    while (run > 0 && (c[run - 1] - c.back()).norm() <= config.move_threshold_m) --run;
    if (run == 0) continue;  // never farther than the threshold from where it ended
    GtObjectEvaluation& r = *result_of.at(o.id);
    r.moved = true;
    r.move_frame = from[run];
    moved.insert(o.id);
    ++ev.gt_moved;
    const auto it = seen.find(o.id);
    if (it == seen.end()) continue;
    std::map<ObjectId, int> before, after;
    for (const Seen& s : it->second) ++(s.frame < r.move_frame ? before : after)[s.id];
    if (before.empty() || after.empty()) continue;
    r.majority_before = majority<ObjectId>(before, -1);
    r.majority_after = majority<ObjectId>(after, -1);
    ++ev.moved_evaluated;
    reid_ok += r.majority_before == r.majority_after;
  }
  for (const ObjectEntry& e : memory.entries) ev.dynamic_flagged += e.dynamic;
  if (has_observations) {
    ev.dynamic_reid_rate = ratio(reid_ok, ev.moved_evaluated);
    int false_dynamic = 0;
    for (const ObjectEntry& e : memory.entries) {
      if (!e.dynamic) continue;
      const auto g = majority_gt.find(e.id);
      if (g != majority_gt.end() && g->second != 0 && !moved.count(g->second)) ++false_dynamic;
    }
    ev.false_dynamic = false_dynamic;
  }

  // RELATIONS at the final frames, through the detection matching.
  {
    std::set<CanonicalRelation> truth, claimed;
    for (const GtObject* o : det) {
      for (const RelatedObject& r : o->relations_at(result_of.at(o->id)->final_frame)) {
        if (det_index.count(int(r.other_id)))
          truth.insert(canonical(o->id, r.relation, r.other_id));
      }
    }
    // An unmatched memory id maps to -1 - id: distinct from every GT id (> 0) and every other.
    auto mapped = [&](ObjectId id) -> long long {
      const auto it = gt_of_entry.find(id);
      return it != gt_of_entry.end() ? it->second : -1 - id;
    };
    for (const ObjectEntry& e : memory.entries) {
      for (const RelatedObject& r : e.related) {
        claimed.insert(canonical(mapped(e.id), r.relation, mapped(r.other_id)));
      }
    }
    for (const CanonicalRelation& r : claimed) ev.correct_relations += truth.count(r);
    ev.gt_relations = int(truth.size());
    ev.memory_relations = int(claimed.size());
    ev.relation_precision = ratio(ev.correct_relations, ev.memory_relations);
    ev.relation_recall = ratio(ev.correct_relations, ev.gt_relations);
  }

  // STATE at the final frames, through the detection matching.
  for (const GtObject* o : det) {
    GtObjectEvaluation& r = *result_of.at(o->id);
    std::set<ObjectState> values;
    for (const auto& s : o->states) {
      if (s.from > t) break;
      values.insert(s.value);
    }
    r.state_changed = values.size() >= 2;
    r.gt_state = o->state_at(r.final_frame);
    if (r.matched_id >= 0) r.memory_state = entry_of.at(r.matched_id)->state;
    if (!r.state_changed) continue;
    ++ev.state_changed_objects;
    if (r.matched_id < 0 || !r.gt_state) continue;
    ++ev.state_evaluated;
    ev.state_correct += *r.memory_state == *r.gt_state;
  }
  ev.state_accuracy = ratio(ev.state_correct, ev.state_evaluated);
  if (ev.state_changed_objects == 0) {
    ev.notes.push_back("no detected GT object changes state: state_accuracy is null");
  } else if (ev.state_evaluated < ev.state_changed_objects) {
    ev.notes.push_back(std::to_string(ev.state_changed_objects - ev.state_evaluated) +
                       " GT object(s) whose state changed have no matched memory object and are "
                       "left out of state_accuracy");
  }

  // WHERE IS X.
  ev.where_is_queries = int(det.size());
  if (has_observations) {
    std::vector<double> l2;
    int success = 0, success_vq3d = 0;
    for (std::size_t i = 0; i < det.size(); ++i) {
      GtObjectEvaluation& r = *result_of.at(det[i]->id);
      if (r.majority_id < 0 || !entry_of.count(r.majority_id)) continue;
      const double d = (entry_of.at(r.majority_id)->box.center() - det_box[i].center()).norm();
      r.where_is_l2_m = d;
      r.where_is_success = d < config.where_is_radius_m;
      success += r.where_is_success;
      success_vq3d += d < 6.0 * std::exp(-det_box[i].extent().norm());
      l2.push_back(d);
    }
    ev.where_is_answered = int(l2.size());
    double sum = 0.0;
    for (double d : l2) sum += d;
    ev.where_is_l2_m = ratio(sum, double(l2.size()));
    if (!l2.empty()) {
      std::sort(l2.begin(), l2.end());
      const std::size_t n = l2.size();
      ev.where_is_l2_median_m = n % 2 ? l2[n / 2] : 0.5 * (l2[n / 2 - 1] + l2[n / 2]);
    }
    ev.where_is_success = ratio(success, ev.where_is_queries);
    ev.where_is_success_answered = ratio(success, ev.where_is_answered);
    ev.where_is_success_vq3d = ratio(success_vq3d, ev.where_is_queries);
  }
  ev.notes.push_back(
      "state, relations and dynamic flags are judged on the final memory only: it keeps no "
      "history of them");
  return ev;
}

// ---------------------------------------------------------------------------------------------
// Output

namespace {

ojson opt(const std::optional<double>& v) { return v ? ojson(*v) : ojson(nullptr); }
ojson opt(const std::optional<int>& v) { return v ? ojson(*v) : ojson(nullptr); }
ojson opt_id(ObjectId id) { return id >= 0 ? ojson(id) : ojson(nullptr); }
ojson opt_state(const std::optional<ObjectState>& s) {
  return s ? ojson(std::string(to_string(*s))) : ojson(nullptr);
}

std::string fmt(const std::optional<double>& v, int decimals = 3) {
  if (!v) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, *v);
  return buf;
}
std::string fmt(const std::optional<int>& v) { return v ? std::to_string(*v) : "n/a"; }

}  // namespace

std::string evaluation_to_json(const Evaluation& e, int indent) {
  ojson j;
  j["precision"] = opt(e.precision);
  j["recall"] = opt(e.recall);
  j["purity"] = opt(e.purity);
  j["fragmentation"] = opt(e.fragmentation);
  j["id_switches"] = opt(e.id_switches);
  j["duplicates"] = opt(e.duplicates);
  j["dynamic_reid_rate"] = opt(e.dynamic_reid_rate);
  j["false_dynamic"] = opt(e.false_dynamic);
  j["relation_precision"] = opt(e.relation_precision);
  j["relation_recall"] = opt(e.relation_recall);
  j["state_accuracy"] = opt(e.state_accuracy);
  j["centre_error_m"] = opt(e.centre_error_m);
  j["mean_iou"] = opt(e.mean_iou);
  j["category_accuracy"] = opt(e.category_accuracy);
  j["where_is_l2_m"] = opt(e.where_is_l2_m);
  j["where_is_l2_median_m"] = opt(e.where_is_l2_median_m);
  j["where_is_success"] = opt(e.where_is_success);
  j["where_is_success_answered"] = opt(e.where_is_success_answered);
  j["where_is_success_vq3d"] = opt(e.where_is_success_vq3d);
  j["where_is_radius_m"] = e.config.where_is_radius_m;
  j["counts"] = {
      {"gt_objects", e.gt_objects},
      {"gt_detected", e.gt_detected},
      {"memory_objects", e.memory_objects},
      {"memory_frames", e.memory_frames},
      {"matched", e.matched},
      {"category_pairs", e.category_pairs},
      {"observations", e.observations},
      {"spurious_observations", e.spurious_observations},
      {"gt_observed", e.gt_observed},
      {"gt_moved", e.gt_moved},
      {"moved_evaluated", e.moved_evaluated},
      {"dynamic_flagged", e.dynamic_flagged},
      {"gt_relations", e.gt_relations},
      {"memory_relations", e.memory_relations},
      {"correct_relations", e.correct_relations},
      {"state_changed_objects", e.state_changed_objects},
      {"state_evaluated", e.state_evaluated},
      {"state_correct", e.state_correct},
      {"where_is_queries", e.where_is_queries},
      {"where_is_answered", e.where_is_answered},
  };
  j["eval_frame"] = e.eval_frame;
  j["has_observations"] = e.has_observations;
  j["config"] = {{"match_iou", e.config.match_iou},
                 {"match_same_category", e.config.match_same_category},
                 {"move_threshold_m", e.config.move_threshold_m},
                 {"where_is_radius_m", e.config.where_is_radius_m},
                 {"at_frame", e.config.at_frame}};
  j["notes"] = e.notes;
  ojson objects = ojson::array();
  for (const GtObjectEvaluation& o : e.objects) {
    objects.push_back({
        {"gt_id", o.gt_id},
        {"name", o.name},
        {"category", o.category},
        {"detected", o.detected},
        {"final_frame", o.final_frame},
        {"matched_id", opt_id(o.matched_id)},
        {"match_iou", o.matched_id >= 0 ? ojson(o.match_iou) : ojson(nullptr)},
        {"centre_error_m", opt(o.centre_error_m)},
        {"observations", o.observations},
        {"memory_ids", o.memory_ids},
        {"majority_id", opt_id(o.majority_id)},
        {"purity", opt(o.purity)},
        {"id_switches", o.id_switches},
        {"moved", o.moved},
        {"move_frame", o.moved ? ojson(o.move_frame) : ojson(nullptr)},
        {"majority_before", opt_id(o.majority_before)},
        {"majority_after", opt_id(o.majority_after)},
        {"state_changed", o.state_changed},
        {"gt_state", opt_state(o.gt_state)},
        {"memory_state", opt_state(o.memory_state)},
        {"where_is_l2_m", opt(o.where_is_l2_m)},
        {"where_is_success", o.where_is_l2_m ? ojson(o.where_is_success) : ojson(nullptr)},
    });
  }
  j["objects"] = objects;
  return j.dump(indent);
}

std::string evaluation_table(const Evaluation& e, bool per_object) {
  std::ostringstream out;
  char line[256];
  auto row = [&](const char* key, const std::string& value, const std::string& detail) {
    std::snprintf(line, sizeof line, "  %-26s %8s   %s\n", key, value.c_str(), detail.c_str());
    out << line;
  };
  auto of = [](int a, int b, const char* what) {
    return std::to_string(a) + " of " + std::to_string(b) + " " + what;
  };
  out << "detection (3D IoU >= " << fmt(e.config.match_iou, 2)
      << (e.config.match_same_category ? ", same category" : "") << ", evaluated at frame "
      << e.eval_frame << ")\n";
  row("precision", fmt(e.precision), of(e.matched, e.memory_objects, "memory objects matched"));
  row("recall", fmt(e.recall), of(e.matched, e.gt_detected, "GT objects ever detected matched"));
  row("centre_error_m", fmt(e.centre_error_m), "mean over matched pairs");
  row("mean_iou", fmt(e.mean_iou), "mean over matched pairs");
  row("category_accuracy", fmt(e.category_accuracy),
      std::to_string(e.category_pairs) + " pairs matched on the box alone");
  out << "identity (" << e.observations << " observations, " << e.spurious_observations
      << " from spurious detections)\n";
  row("purity", fmt(e.purity), std::to_string(e.gt_observed) + " GT objects observed");
  row("fragmentation", fmt(e.fragmentation), "memory ids per GT object");
  row("id_switches", fmt(e.id_switches), "changes of id between consecutive observations");
  row("duplicates", fmt(e.duplicates), "extra memory objects per GT object");
  out << "dynamic (move > " << fmt(e.config.move_threshold_m, 2) << " m)\n";
  row("dynamic_reid_rate", fmt(e.dynamic_reid_rate),
      of(e.moved_evaluated, e.gt_moved, "moved GT objects seen before and after"));
  row("false_dynamic", fmt(e.false_dynamic),
      std::to_string(e.dynamic_flagged) + " memory objects flagged dynamic");
  out << "relations (on / in and inverses, at the end)\n";
  row("relation_precision", fmt(e.relation_precision),
      of(e.correct_relations, e.memory_relations, "memory relations right"));
  row("relation_recall", fmt(e.relation_recall),
      of(e.correct_relations, e.gt_relations, "GT relations found"));
  out << "state (at the end)\n";
  row("state_accuracy", fmt(e.state_accuracy),
      of(e.state_correct, e.state_evaluated, "right") + " (" +
          std::to_string(e.state_changed_objects) + " GT objects change state)");
  out << "where is X (centre of the majority memory object)\n";
  row("where_is_l2_m", fmt(e.where_is_l2_m),
      "mean, median " + fmt(e.where_is_l2_median_m) + ", " +
          of(e.where_is_answered, e.where_is_queries, "answered"));
  row("where_is_success", fmt(e.where_is_success),
      "L2 < " + fmt(e.config.where_is_radius_m, 2) + " m over all queries (Succ); " +
          fmt(e.where_is_success_answered) + " over answered (Succ*)");
  row("where_is_success_vq3d", fmt(e.where_is_success_vq3d), "L2 < 6 exp(-box diagonal)");
  for (const std::string& n : e.notes) out << "note: " << n << "\n";
  if (!per_object) return out.str();

  out << "\nper GT object\n";
  std::snprintf(line, sizeof line,
                "  %5s %-16s %-12s %4s %6s %5s %6s %5s %4s %6s %4s %6s %6s %7s\n", "gt", "name",
                "category", "det", "match", "IoU", "c.err", "obs", "ids", "purity", "sw", "moved",
                "re-ID", "where");
  out << line;
  for (const GtObjectEvaluation& o : e.objects) {
    const std::string reid = !o.moved                                ? ""
                             : o.majority_before < 0                 ? "n/a"
                             : o.majority_before == o.majority_after ? "yes"
                                                                     : "no";
    std::snprintf(
        line, sizeof line, "  %5d %-16.16s %-12.12s %4s %6s %5s %6s %5d %4d %6s %4d %6s %6s %7s\n",
        o.gt_id, o.name.c_str(), o.category.c_str(), o.detected ? "yes" : "no",
        o.matched_id >= 0 ? std::to_string(o.matched_id).c_str() : "-",
        o.matched_id >= 0 ? fmt(o.match_iou, 2).c_str() : "-", fmt(o.centre_error_m, 3).c_str(),
        o.observations, o.memory_ids, fmt(o.purity, 2).c_str(), o.id_switches, o.moved ? "yes" : "",
        reid.c_str(), fmt(o.where_is_l2_m, 2).c_str());
    out << line;
  }
  return out.str();
}

// ---------------------------------------------------------------------------------------------
// Input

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
    out.snapshot = ObjectStore(path).load();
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
    const FrameId ff = final_frame_of(*o, last);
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
    for (const RelatedObject& r : o->relations_at(final_frame_of(*o, last))) {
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
