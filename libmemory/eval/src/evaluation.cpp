#include "pom/eval/evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "final_frame.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/history.hpp"
#include "pom/memory/matching.hpp"
#include "pom/memory/spatial.hpp"

// The metrics of evaluation.hpp, one step per family; the memory files are read in
// memory_file.cpp and the results written out in report.cpp.

namespace pom {

namespace {

constexpr FrameId kNoFrame = -1;

using eval_detail::final_frame_of;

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

// The inputs of evaluate() and what one metric step hands to the next.
struct Scoring {
  Scoring(const GroundTruth& g, const MemorySnapshot& m, bool obs, const EvaluationConfig& c)
      : gt(g), memory(m), has_observations(obs), config(c) {}

  const GroundTruth& gt;
  const MemorySnapshot& memory;
  const bool has_observations;
  const EvaluationConfig& config;
  FrameId t = kNoFrame;                          // T (the largest FrameId for "every frame")
  std::map<FrameId, const GtFrame*> gt_frame;    // GT frame id -> frame
  std::vector<const FrameRecord*> frames;        // memory frames by frame id
  std::vector<const GtObject*> det;              // G_det, in file order
  std::vector<Aabb> det_box;                     // final box of each of det
  std::map<int, int> det_index;                  // GT id -> index into det
  std::map<int, GtObjectEvaluation*> result_of;  // GT id -> its line in Evaluation::objects
  std::map<ObjectId, const ObjectEntry*> entry_of;
  std::map<ObjectId, int> gt_of_entry;    // memory id -> matched GT id (detection)
  std::map<int, std::vector<Seen>> seen;  // GT id -> its observations (identity)
  std::map<ObjectId, int> majority_gt;    // memory id -> its majority GT id (identity)
};

void check_config(const EvaluationConfig& config) {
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
}

// The memory must belong to this ground truth: its frames are GT frames, its observations
// name detections of those frames.
void check_memory_frames(Scoring& s, Evaluation& ev) {
  const GroundTruth& gt = s.gt;
  for (const GtFrame& f : gt.frames) s.gt_frame[f.frame] = &f;
  const std::string gt_range = gt.frames.empty()
                                   ? "the ground truth has no frames"
                                   : "its frames are " + std::to_string(gt.frames.front().frame) +
                                         ".." + std::to_string(gt.frames.back().frame);
  for (const FrameRecord& f : s.memory.frames) {
    const auto it = s.gt_frame.find(f.frame_id);
    if (it == s.gt_frame.end()) {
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
    s.frames.push_back(&f);
  }
  std::sort(s.frames.begin(), s.frames.end(),
            [](const FrameRecord* a, const FrameRecord* b) { return a->frame_id < b->frame_id; });
  if (!s.frames.empty() && !gt.frames.empty() && s.frames.back()->frame_id < ev.eval_frame) {
    ev.notes.push_back("the memory's last frame (" + std::to_string(s.frames.back()->frame_id) +
                       ") is before the evaluation frame (" + std::to_string(ev.eval_frame) +
                       "): objects detected later count as missed (see --at-frame)");
  }
}

// G_det and final frames; one line of Evaluation::objects per GT object.
void find_detected_objects(Scoring& s, Evaluation& ev) {
  const GroundTruth& gt = s.gt;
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
      if (g != 0 && f.frame <= s.t) detected.insert(g);
    }
  }
  for (const GtObject& o : gt.objects) {
    GtObjectEvaluation r;
    r.gt_id = o.id;
    r.name = o.name;
    r.category = o.category;
    r.final_frame = final_frame_of(o, s.t);
    r.detected = detected.count(o.id) && r.final_frame >= 0;
    if (r.detected) {
      s.det_index[o.id] = int(s.det.size());
      s.det.push_back(&o);
      s.det_box.push_back(*o.box_at(r.final_frame));
    }
    ev.objects.push_back(r);
  }
  ev.gt_detected = int(s.det.size());
  for (GtObjectEvaluation& r : ev.objects) s.result_of[r.gt_id] = &r;
  for (const ObjectEntry& e : s.memory.entries) s.entry_of[e.id] = &e;
}

// DETECTION.
void score_detection(Scoring& s, Evaluation& ev) {
  const EvaluationConfig& config = s.config;
  const std::vector<ObjectEntry>& entries = s.memory.entries;
  const Matching m =
      match_boxes(s.det, s.det_box, entries, config.match_iou, config.match_same_category);
  double centre_sum = 0.0, iou_sum = 0.0;
  for (std::size_t k = 0; k < m.pairs.size(); ++k) {
    const auto [gi, mi] = m.pairs[k];
    const ObjectEntry& e = entries[std::size_t(mi)];
    GtObjectEvaluation& r = *s.result_of.at(s.det[std::size_t(gi)]->id);
    r.matched_id = e.id;
    r.match_iou = m.iou[k];
    r.centre_error_m = (s.det_box[std::size_t(gi)].center() - e.box.center()).norm();
    centre_sum += *r.centre_error_m;
    iou_sum += m.iou[k];
    s.gt_of_entry[e.id] = r.gt_id;
  }
  ev.matched = int(m.pairs.size());
  ev.precision = ratio(ev.matched, ev.memory_objects);
  ev.recall = ratio(ev.matched, ev.gt_detected);
  for (const GtObject* g : s.det) {
    if (g->kind != "receptacle") continue;
    ++ev.gt_receptacles;
    ev.matched_receptacles += s.result_of.at(g->id)->matched_id >= 0;
  }
  ev.receptacle_recall = ratio(ev.matched_receptacles, ev.gt_receptacles);
  ev.centre_error_m = ratio(centre_sum, ev.matched);
  ev.mean_iou = ratio(iou_sum, ev.matched);
  {
    const Matching blind = match_boxes(s.det, s.det_box, entries, config.match_iou, false);
    int same = 0;
    for (const auto& [gi, mi] : blind.pairs) {
      same += entries[std::size_t(mi)].category == s.det[std::size_t(gi)]->category;
    }
    ev.category_pairs = int(blind.pairs.size());
    ev.category_accuracy = ratio(same, ev.category_pairs);
  }
}

// IDENTITY.
void score_identity(Scoring& s, Evaluation& ev) {
  std::map<ObjectId, std::map<int, int>> gts_of;  // memory id -> GT id -> observations
  for (const FrameRecord* f : s.frames) {
    if (f->frame_id > s.t) break;
    std::vector<FrameObservation> obs = f->observations;
    std::sort(obs.begin(), obs.end(),
              [](const auto& a, const auto& b) { return a.detection < b.detection; });
    const GtFrame& g = *s.gt_frame.at(f->frame_id);
    for (const FrameObservation& o : obs) {
      ++ev.observations;
      const int id = g.detections[std::size_t(o.detection)];
      if (id == 0) {
        ++ev.spurious_observations;
        continue;
      }
      s.seen[id].push_back({f->frame_id, o.detection, o.object_id});
      ++gts_of[o.object_id][id];
    }
  }
  std::map<int, std::map<ObjectId, int>> ids_of;  // GT id -> memory id -> observations
  int switches = 0;
  double purity_sum = 0.0, fragments = 0.0;
  for (const auto& [g, list] : s.seen) {
    GtObjectEvaluation& r = *s.result_of.at(g);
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
  std::map<int, int> ids_per_gt;
  for (const auto& [id, counts] : gts_of) {
    const int g = majority<int>(counts, 0);
    s.majority_gt[id] = g;
    ++ids_per_gt[g];
  }
  ev.gt_observed = int(s.seen.size());
  if (s.has_observations) {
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
}

// DYNAMIC.
void score_dynamic(Scoring& s, Evaluation& ev) {
  std::set<int> moved;
  int reid_ok = 0;
  for (const GtObject& o : s.gt.objects) {
    std::vector<Eigen::Vector3d> c;
    std::vector<FrameId> from;
    for (const auto& b : o.boxes) {
      if (b.from > s.t) break;
      c.push_back(b.value.center());
      from.push_back(b.from);
    }
    if (c.empty()) continue;
    std::size_t run = c.size() - 1;  // earliest segment of the final run near the final place
    while (run > 0 && (c[run - 1] - c.back()).norm() <= s.config.move_threshold_m) --run;
    if (run == 0) continue;  // never farther than the threshold from where it ended
    GtObjectEvaluation& r = *s.result_of.at(o.id);
    r.moved = true;
    r.move_frame = from[run];
    moved.insert(o.id);
    ++ev.gt_moved;
    const auto it = s.seen.find(o.id);
    if (it == s.seen.end()) continue;
    std::map<ObjectId, int> before, after;
    for (const Seen& x : it->second) ++(x.frame < r.move_frame ? before : after)[x.id];
    if (before.empty() || after.empty()) continue;
    r.majority_before = majority<ObjectId>(before, -1);
    r.majority_after = majority<ObjectId>(after, -1);
    ++ev.moved_evaluated;
    reid_ok += r.majority_before == r.majority_after;
  }
  for (const ObjectEntry& e : s.memory.entries) ev.dynamic_flagged += e.dynamic;
  if (s.has_observations) {
    ev.dynamic_reid_rate = ratio(reid_ok, ev.moved_evaluated);
    int false_dynamic = 0;
    for (const ObjectEntry& e : s.memory.entries) {
      if (!e.dynamic) continue;
      const auto g = s.majority_gt.find(e.id);
      if (g != s.majority_gt.end() && g->second != 0 && !moved.count(g->second)) ++false_dynamic;
    }
    ev.false_dynamic = false_dynamic;
  }
}

// The memory's history as per-object, per-field change points in frame order.
using FieldChanges = std::map<std::pair<ObjectId, HistoryField>, std::vector<const HistoryEvent*>>;

FieldChanges field_changes(const MemorySnapshot& m) {
  FieldChanges out;
  for (const HistoryEvent& h : m.history) out[{h.object_id, h.field}].push_back(&h);
  for (auto& [k, v] : out) {
    std::stable_sort(v.begin(), v.end(), [](const HistoryEvent* a, const HistoryEvent* b) {
      return a->frame < b->frame;
    });
  }
  return out;
}

// The value of a field at `frame`: the last change at or before it, or nullptr.
const std::string* value_at(const FieldChanges& ch, ObjectId id, HistoryField field,
                            FrameId frame) {
  const auto it = ch.find({id, field});
  if (it == ch.end()) return nullptr;
  const std::string* v = nullptr;
  for (const HistoryEvent* h : it->second) {
    if (h->frame > frame) break;
    v = &h->value;
  }
  return v;
}

// RELATIONS and DYNAMIC FLAGS over time, frame by frame from the memory's history (see the
// fields of Evaluation).
void score_over_time(const Scoring& s, Evaluation& ev) {
  if (s.memory.history.empty()) {
    ev.notes.push_back("the memory has no history: relations and dynamic flags over time are null");
    return;
  }
  const FieldChanges ch = field_changes(s.memory);
  // Where each memory id maps (the final detection matching) and which id stands for each GT
  // object (its majority memory id).
  auto mapped = [&](ObjectId id) -> long long {
    const auto it = s.gt_of_entry.find(id);
    return it != s.gt_of_entry.end() ? it->second : -1 - id;
  };
  std::set<ObjectId> ids;
  for (const HistoryEvent& h : s.memory.history) ids.insert(h.object_id);
  // First frame at which each GT object of G_det is detected.
  std::map<int, FrameId> first_detected;
  for (const GtFrame& f : s.gt.frames) {
    for (int g : f.detections) {
      if (g > 0 && s.det_index.count(g) && !first_detected.count(g)) first_detected[g] = f.frame;
    }
  }
  long long correct = 0, claimed_total = 0, truth_total = 0;
  long long dyn_right = 0, dyn_frames = 0;
  for (const GtFrame& f : s.gt.frames) {
    if (f.frame > s.t) break;
    std::set<CanonicalRelation> truth, claimed;
    for (const GtObject* o : s.det) {
      const auto fd = first_detected.find(o->id);
      if (fd == first_detected.end() || fd->second > f.frame) continue;
      for (const RelatedObject& r : o->relations_at(f.frame)) {
        const auto other = first_detected.find(int(r.other_id));
        if (other != first_detected.end() && other->second <= f.frame) {
          truth.insert(canonical(o->id, r.relation, r.other_id));
        }
      }
    }
    for (ObjectId id : ids) {
      const std::string* presence = value_at(ch, id, HistoryField::kPresence, f.frame);
      if (!presence || *presence != "confirmed") continue;
      const std::string* rel = value_at(ch, id, HistoryField::kRelations, f.frame);
      if (!rel || rel->empty()) continue;
      std::istringstream in(*rel);
      std::string word, other;
      while (in >> word >> other) {
        if (!other.empty() && other.back() == ',') other.pop_back();
        claimed.insert(
            canonical(mapped(id), relation_from_string(word), mapped(std::stoll(other))));
      }
    }
    for (const CanonicalRelation& r : claimed) correct += truth.count(r);
    claimed_total += static_cast<long long>(claimed.size());
    truth_total += static_cast<long long>(truth.size());
    // Dynamic flags: the majority id of each detected GT object, from the frame it exists.
    for (const GtObject* o : s.det) {
      const GtObjectEvaluation& r = *s.result_of.at(o->id);
      if (r.majority_id < 0) continue;
      const std::string* presence = value_at(ch, r.majority_id, HistoryField::kPresence, f.frame);
      const std::string* box = value_at(ch, r.majority_id, HistoryField::kBox, f.frame);
      const auto gt_box = o->box_at(f.frame);
      if (!presence || !box || !gt_box || *presence == "tentative" || *presence == "removed") {
        continue;
      }
      const std::string* dyn = value_at(ch, r.majority_id, HistoryField::kDynamic, f.frame);
      const bool flagged = (dyn && *dyn == "true") || *presence == "absent";
      const Aabb b = box_from_history_value(*box);
      const bool stale = (b.center() - gt_box->center()).norm() > s.config.move_threshold_m;
      ++dyn_frames;
      dyn_right += flagged == stale;
    }
  }
  ev.relation_precision_over_time = ratio(double(correct), double(claimed_total));
  ev.relation_recall_over_time = ratio(double(correct), double(truth_total));
  ev.dynamic_accuracy_over_time = ratio(double(dyn_right), double(dyn_frames));
}

// RELATIONS at the final frames, through the detection matching.
void score_relations(const Scoring& s, Evaluation& ev) {
  std::set<CanonicalRelation> truth, claimed;
  for (const GtObject* o : s.det) {
    for (const RelatedObject& r : o->relations_at(s.result_of.at(o->id)->final_frame)) {
      if (s.det_index.count(int(r.other_id)))
        truth.insert(canonical(o->id, r.relation, r.other_id));
    }
  }
  // An unmatched memory id maps to -1 - id: distinct from every GT id (> 0) and every other.
  auto mapped = [&](ObjectId id) -> long long {
    const auto it = s.gt_of_entry.find(id);
    return it != s.gt_of_entry.end() ? it->second : -1 - id;
  };
  for (const ObjectEntry& e : s.memory.entries) {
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
void score_state(const Scoring& s, Evaluation& ev) {
  for (const GtObject* o : s.det) {
    GtObjectEvaluation& r = *s.result_of.at(o->id);
    std::set<ObjectState> values;
    for (const auto& x : o->states) {
      if (x.from > s.t) break;
      values.insert(x.value);
    }
    r.state_changed = values.size() >= 2;
    r.gt_state = o->state_at(r.final_frame);
    if (r.matched_id >= 0) r.memory_state = s.entry_of.at(r.matched_id)->state;
    if (!r.state_changed) continue;
    ++ev.state_changed_objects;
    if (r.matched_id < 0 || !r.gt_state) continue;
    ++ev.state_evaluated;
    ev.state_correct += *r.memory_state == *r.gt_state;
  }
  ev.state_accuracy = ratio(ev.state_correct, ev.state_evaluated);
  // Over time: the STATE of the majority memory id, from the memory's history, at every GT frame
  // from the first at which that id exists to T.
  if (!s.memory.history.empty()) {
    const FieldChanges changes = field_changes(s.memory);
    std::map<ObjectId, FrameId> born;
    for (const HistoryEvent& h : s.memory.history) {
      if (!born.count(h.object_id)) born[h.object_id] = h.frame;
    }
    double sum = 0;
    int objects = 0;
    for (const GtObject* o : s.det) {
      const GtObjectEvaluation& r = *s.result_of.at(o->id);
      if (!r.state_changed || r.majority_id < 0 || !born.count(r.majority_id)) continue;
      int right = 0, frames = 0;
      for (const GtFrame& f : s.gt.frames) {
        if (f.frame > s.t || f.frame < born[r.majority_id]) continue;
        const auto truth = o->state_at(f.frame);
        if (!truth) continue;
        const std::string* v = value_at(changes, r.majority_id, HistoryField::kState, f.frame);
        const ObjectState m = v ? object_state_from_string(*v) : ObjectState::kNormal;
        ++frames;
        right += m == *truth;
      }
      if (frames == 0) continue;
      sum += double(right) / frames;
      ++objects;
    }
    ev.state_accuracy_over_time = ratio(sum, objects);
  } else if (ev.state_changed_objects > 0) {
    ev.notes.push_back("the memory has no history: state_accuracy_over_time is null");
  }
  if (ev.state_changed_objects == 0) {
    ev.notes.push_back("no detected GT object changes state: state_accuracy is null");
  } else if (ev.state_evaluated < ev.state_changed_objects) {
    ev.notes.push_back(std::to_string(ev.state_changed_objects - ev.state_evaluated) +
                       " GT object(s) whose state changed have no matched memory object and are "
                       "left out of state_accuracy");
  }
}

// WHERE IS X.
void score_where_is(const Scoring& s, Evaluation& ev) {
  const std::vector<const GtObject*>& det = s.det;
  ev.where_is_queries = int(det.size());
  if (!s.has_observations) return;
  std::vector<double> l2;
  int success = 0, success_vq3d = 0;
  for (std::size_t i = 0; i < det.size(); ++i) {
    GtObjectEvaluation& r = *s.result_of.at(det[i]->id);
    if (r.majority_id < 0 || !s.entry_of.count(r.majority_id)) continue;
    const double d = (s.entry_of.at(r.majority_id)->box.center() - s.det_box[i].center()).norm();
    r.where_is_l2_m = d;
    r.where_is_success = d < s.config.where_is_radius_m;
    success += r.where_is_success;
    success_vq3d += d < 6.0 * std::exp(-s.det_box[i].extent().norm());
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

}  // namespace

Evaluation evaluate(const GroundTruth& gt, const MemorySnapshot& all, bool has_observations,
                    const EvaluationConfig& config) {
  check_config(config);
  // Only what the memory claims is there now: tentative entries (unless asked) and absent ones
  // are left out of M; their observations still count for identity.
  MemorySnapshot memory;
  memory.frames = all.frames;
  memory.history = all.history;
  memory.version = all.version;
  memory.next_id = all.next_id;
  int tentative = 0, absent = 0;
  for (const ObjectEntry& e : all.entries) {
    tentative += e.status == TrackStatus::kTentative;
    absent += e.status == TrackStatus::kAbsent;
    if (e.status == TrackStatus::kAbsent) continue;
    if (e.status == TrackStatus::kTentative && !config.include_tentative) continue;
    memory.entries.push_back(e);
  }
  Evaluation ev;
  ev.tentative_objects = tentative;
  ev.absent_objects = absent;
  ev.config = config;
  ev.has_observations = has_observations;
  ev.gt_objects = int(gt.objects.size());
  ev.memory_objects = int(memory.entries.size());
  ev.memory_frames = int(memory.frames.size());
  Scoring s(gt, memory, has_observations, config);
  s.t = config.at_frame >= 0 ? config.at_frame
        : gt.frames.empty()  ? std::numeric_limits<FrameId>::max()
                             : gt.frames.back().frame;
  ev.eval_frame = config.at_frame >= 0 ? config.at_frame
                  : gt.frames.empty()  ? kNoFrame
                                       : gt.frames.back().frame;

  check_memory_frames(s, ev);
  find_detected_objects(s, ev);
  score_detection(s, ev);
  score_identity(s, ev);
  score_dynamic(s, ev);
  score_relations(s, ev);
  score_state(s, ev);
  score_over_time(s, ev);
  score_where_is(s, ev);
  return ev;
}

}  // namespace pom
