#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>

#include "pom/eval/evaluation.hpp"

// The readable table and the JSON of pom_eval.

namespace pom {

namespace {

using ojson = nlohmann::ordered_json;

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
  j["receptacle_recall"] = opt(e.receptacle_recall);
  j["purity"] = opt(e.purity);
  j["fragmentation"] = opt(e.fragmentation);
  j["id_switches"] = opt(e.id_switches);
  j["duplicates"] = opt(e.duplicates);
  j["dynamic_reid_rate"] = opt(e.dynamic_reid_rate);
  j["false_dynamic"] = opt(e.false_dynamic);
  j["relation_precision"] = opt(e.relation_precision);
  j["relation_recall"] = opt(e.relation_recall);
  j["state_accuracy_over_time"] = opt(e.state_accuracy_over_time);
  j["relation_precision_over_time"] = opt(e.relation_precision_over_time);
  j["relation_recall_over_time"] = opt(e.relation_recall_over_time);
  j["dynamic_accuracy_over_time"] = opt(e.dynamic_accuracy_over_time);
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
      {"tentative_objects", e.tentative_objects},
      {"absent_objects", e.absent_objects},
      {"matched", e.matched},
      {"gt_receptacles", e.gt_receptacles},
      {"matched_receptacles", e.matched_receptacles},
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
  row("receptacle_recall", fmt(e.receptacle_recall),
      of(e.matched_receptacles, e.gt_receptacles, "receptacles ever detected matched"));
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
  row("state_accuracy_over_time", fmt(e.state_accuracy_over_time),
      "share of frames right, from the memory's history");
  out << "over time (frame by frame, from the memory's history)\n";
  row("relation_precision_over_time", fmt(e.relation_precision_over_time),
      "memory relations right, summed over frames");
  row("relation_recall_over_time", fmt(e.relation_recall_over_time),
      "GT relations found, summed over frames");
  row("dynamic_accuracy_over_time", fmt(e.dynamic_accuracy_over_time),
      "dynamic / absent flag equals \"the memory's place is stale\"");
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

}  // namespace pom
