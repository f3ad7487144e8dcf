#pragma once
// Scores a memory against the ground truth of a simulated sequence (issue 3):
// pure functions of a GroundTruth and a MemorySnapshot. pom_eval is a thin wrapper.
//
// Notation. T is the evaluation frame (EvaluationConfig::at_frame, by default the last GT frame).
// Every GT quantity is taken at frames <= T. For a GT object g, its final frame T_g is the last
// frame <= T covered by one of its box segments, and its final box is its box at T_g (an object
// that vanished before T is judged where it was last). G_det is the set of GT objects that are
// "ever detected": named by some GtFrame::detections entry at a frame <= T (objects that were only
// visible could not have entered a memory). M is the set of memory entries, each judged by its
// final box, category, state, related list and dynamic flag (STATE is also scored over time from
// the memory's history; the others only at the end).
//
// M holds the confirmed entries only: tentative ones (seen too few times; unless
// include_tentative) and absent ones (their place was seen empty) are not claimed to be there.
//
// DETECTION (needs only the final memory). Edges (g, m) for g in G_det, m in M with
// IoU(final box of g, box of m) >= match_iou (0.25; IoU = V∩ / (V₁ + V₂ − V∩), without the
// 1e-10 of spatial.hpp's Spatial_IoU, so that equal boxes give exactly 1) and, when
// match_same_category, the same category; the matching is max_cardinality_matching with weight
// IoU (the most pairs, then the largest total IoU).
//   precision      = matched pairs / |M|                      (null when M is empty)
//   recall         = matched pairs / |G_det|                  (null when G_det is empty)
//   receptacle_recall = the same over the G_det objects of kind "receptacle" (tables, counters,
//                    shelves, beds, ...): what "on" relations need (null when there are none)
//   centre_error_m = mean ‖centre(g) − centre(m)‖ over matched pairs (null without pairs)
//   mean_iou       = mean IoU over matched pairs
//   category_accuracy = share of the pairs of the same matching built WITHOUT the category rule
//                    whose categories agree (so a right box with a wrong label is visible here)
//
// IDENTITY (needs the per-frame observations: SQLite only). Each observation (frame f,
// detection d -> memory id m) with f <= T gives g = gt.frames[f].detections[d]; g = 0 is a
// spurious detection (counted, not used below). Memory ids are used as loaded: the store has
// re-pointed the observations of merged objects to their survivor. Per GT object g with at least
// one observation (the "observed" objects), observations ordered by (frame, detection):
//   majority memory id of g = the id holding most of its observations (ties: smaller id);
//   purity        = mean over observed g of (observations under the majority id / observations);
//   fragmentation = mean over observed g of the number of distinct memory ids;
//   id_switches   = sum over g of the number of consecutive observations whose ids differ;
//   majority GT object of a memory id m = the g != 0 holding most of m's observations (ties:
//                   smaller g); ids with only spurious observations have none;
//   duplicates    = sum over g of max(0, (memory ids whose majority GT object is g) − 1).
//
// DYNAMIC. With c_1..c_n the centres of g's box segments up to T, g moved when some c_k is more
// than move_threshold_m (0.3 m) from c_n; its last move ends at the start frame t of the
// earliest segment of the final run of segments all within move_threshold_m of c_n (so a carry
// drawn as many small segments is one move; whatever the kind: a hinged object whose box centre
// shifts that far counts as moved too).
//   dynamic_reid_rate = over moved g with observations both before t and at/after t, the share
//                     whose majority memory id after equals the majority id before (null if none)
//   false_dynamic     = memory objects flagged dynamic at the end whose majority GT object never
//                     moved (the memory keeps no history of the flag: a flag raised and cleared
//                     again is not seen). Needs observations.
//
// RELATIONS at the final frames (needs only the final memory). A relation is canonicalised to
// on(a, b) or in(a, b): "a uphold b" is on(b, a), "a contain b" is in(b, a). GT set G: the
// canonical relations_at(T_a) of every a in G_det whose other end is also in G_det. Memory set
// P: every memory relation with both ends mapped through the detection matching (an end that is
// unmatched stays a distinct unknown, so that relation cannot be right). Both are sets, so a
// relation stored in both directions counts once.
//   relation_precision = |P ∩ G| / |P|,  relation_recall = |P ∩ G| / |G|   (null when empty)
//
// STATE (needs only the final memory). Over g in G_det whose GT state takes two or more values
// at frames <= T and that the detection matching matched: state_accuracy = share whose memory
// state equals the GT state at T_g (null when there are none). state_accuracy_over_time scores
// it frame by frame from the memory's history (see the field).
//
// WHERE IS X (VQ3D-style, needs observations). For every g in G_det, the answer is the centre
// of the memory entry of its majority memory id (unanswered when g has no observation or that
// id is not an entry); L2 = ‖answer − centre of g's final box‖.
//   where_is_l2_m          = mean L2 over answered queries (also the median)
//   where_is_success       = queries with L2 < where_is_radius_m (0.5 m) / all queries (Succ)
//   where_is_success_answered = the same over the answered queries (Succ*)
//   where_is_success_vq3d  = queries with L2 < 6·exp(−d), d = diagonal of g's final box / all:
//                            the VQ3D radius 6·(‖c₁ − c₂‖ + exp(−m̄)) with one annotation.

#include <optional>
#include <string>
#include <vector>

#include "pom/eval/ground_truth.hpp"
#include "pom/memory/memory.hpp"

namespace pom {

struct EvaluationConfig {
  double match_iou = 0.25;          //!< detection: minimum 3D IoU of a match (issue 3)
  bool match_same_category = true;  //!< detection: a match also needs the same category
  double move_threshold_m = 0.3;    //!< dynamic: centre displacement that makes a move, metres
  double where_is_radius_m = 0.5;   //!< "where is X": success radius, metres
  FrameId at_frame = -1;            //!< evaluation frame T; -1 = the last GT frame
  bool include_tentative = false;   //!< M also holds tentative entries (not yet confirmed)
};

//! What the evaluation found for one GT object (every GT object is listed).
struct GtObjectEvaluation {
  int gt_id = 0;
  std::string name, category;
  bool detected = false;     //!< in G_det
  FrameId final_frame = -1;  //!< T_g; -1 when the object has no box at frames <= T
  // detection
  ObjectId matched_id = -1;  //!< memory entry matched to it, -1 when none
  double match_iou = 0.0;
  std::optional<double> centre_error_m;
  // identity
  int observations = 0;
  int memory_ids = 0;  //!< distinct memory ids among its observations
  ObjectId majority_id = -1;
  std::optional<double> purity;
  int id_switches = 0;
  // dynamic
  bool moved = false;
  FrameId move_frame = -1;  //!< t: first frame of the final place
  ObjectId majority_before = -1, majority_after = -1;
  // state
  bool state_changed = false;
  std::optional<ObjectState> gt_state, memory_state;
  // where is X
  std::optional<double> where_is_l2_m;
  bool where_is_success = false;
};

struct Evaluation {
  EvaluationConfig config;
  FrameId eval_frame = -1;        //!< T actually used (-1 when the GT has no frames)
  bool has_observations = false;  //!< the memory had per-frame observations (SQLite input)
  int gt_objects = 0, gt_detected = 0, memory_objects = 0, memory_frames = 0;
  int tentative_objects = 0, absent_objects = 0;  //!< in the memory, left out of M (see above)

  // detection
  int matched = 0;
  std::optional<double> precision, recall, centre_error_m, mean_iou, category_accuracy;
  int gt_receptacles = 0, matched_receptacles = 0;
  std::optional<double> receptacle_recall;
  int category_pairs = 0;  //!< pairs of the category-blind matching
  // identity
  int observations = 0, spurious_observations = 0, gt_observed = 0;
  std::optional<double> purity, fragmentation;
  std::optional<int> id_switches, duplicates;
  // dynamic
  int gt_moved = 0;
  int moved_evaluated = 0;
  std::optional<double> dynamic_reid_rate;
  int dynamic_flagged = 0;  //!< memory entries flagged dynamic at the end
  std::optional<int> false_dynamic;
  // relations
  int gt_relations = 0, memory_relations = 0, correct_relations = 0;
  std::optional<double> relation_precision, relation_recall;
  // state
  int state_changed_objects = 0, state_evaluated = 0, state_correct = 0;
  std::optional<double> state_accuracy;
  //! Mean over the GT objects whose state changes, with a majority memory id, of the share of GT
  //! frames (from the one where that id first exists to T) at which the id's STATE in the
  //! memory's history equals the GT state. Needs the history (SQLite or an in-process memory).
  std::optional<double> state_accuracy_over_time;
  // over time (from the memory's history; null without one)
  //! Relations frame by frame: at each GT frame <= T, the GT set is the canonical relations of
  //! the G_det objects already detected by then (both ends), the memory set the relations that
  //! the history gives each confirmed entry at that frame, mapped as at the end. Summed over the
  //! frames: correct / claimed and correct / GT.
  std::optional<double> relation_precision_over_time, relation_recall_over_time;
  //! Dynamic flags frame by frame: for each G_det object's majority id at each GT frame where
  //! that id is confirmed or absent, the flag (dynamic, or absent) is right when it equals
  //! "the memory's box centre is more than move_threshold_m from the GT box centre". The share
  //! right over all such (object, frame) pairs.
  std::optional<double> dynamic_accuracy_over_time;
  // where is X
  int where_is_queries = 0, where_is_answered = 0;
  std::optional<double> where_is_l2_m, where_is_l2_median_m, where_is_success,
      where_is_success_answered, where_is_success_vq3d;

  std::vector<std::string> notes;  //!< what could not be computed and why, caveats
  std::vector<GtObjectEvaluation> objects;
};

//! Scores `memory` against `gt`. `has_observations` = false (memory.json) reports the identity,
//! dynamic and where-is figures as null with a note. Throws InputError when the memory does not
//! belong to this ground truth: a memory frame that is not a GT frame, an observation of a
//! detection beyond the GT frame's list (both name the frame), or a config out of range.
Evaluation evaluate(const GroundTruth& gt, const MemorySnapshot& memory,
                    bool has_observations = true, const EvaluationConfig& config = {});

//! The JSON of pom_eval --json: the metric keys at the top level (null when not available), the
//! counts, "config", "notes" and "objects" (one per GT object).
std::string evaluation_to_json(const Evaluation& e, int indent = 2);
//! The readable table pom_eval prints; `per_object` adds one line per GT object.
std::string evaluation_table(const Evaluation& e, bool per_object = false);

//! A memory read for evaluation.
struct LoadedMemory {
  MemorySnapshot snapshot;
  bool has_observations = false;
  std::string kind;  //!< "sqlite" | "json"
};
//! Reads a POM SQLite file (StoreReader::load, read-only; recognised by its header) or
//! pom_offline's memory.json. Throws InputError (missing file, bad JSON naming the entry and field)
//! or StoreError (a SQLite file that is not POM's).
LoadedMemory load_memory(const std::string& path);
//! memory.json (memory_to_json) back into entries; no frames. Throws InputError naming the file
//! and the JSON path ("[3].min").
MemorySnapshot read_memory_json(const std::string& path);

//! The memory a perfect system would build: one entry per GT object of G_det (id = GT id) with
//! its final box, category, state and relations among G_det (both directions), and one frame
//! record per GT frame <= T whose observations map each detection to its GT id. Scores 1 on
//! everything; the tests corrupt copies of it.
MemorySnapshot oracle_memory(const GroundTruth& gt, FrameId at_frame = -1);

}  // namespace pom
