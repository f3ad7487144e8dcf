#include "pom/memory/memory_updater.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <string>

#include "pom/memory/config.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/matching.hpp"
#include "pom/memory/object_store.hpp"
#include "pom/memory/spatial.hpp"
#include "pom/memory/visual.hpp"

namespace pom {

void KeyframeConfig::validate() const {
  if (!(min_interval_s >= 0 && std::isfinite(min_interval_s))) {
    throw InputError("keyframes.min_interval_s must be >= 0");
  }
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    throw InputError("keyframes.jpeg_quality must be in [1, 100]");
  }
  if (max_width < 0) throw InputError("keyframes.max_width must be >= 0 (0 = never downscale)");
}

void UpdaterConfig::validate() const {
  check_numeric_ranges(*this);  // one range per key, config.cpp
  if (lifting.border_policy != "drop" && lifting.border_policy != "partial") {
    throw InputError("lifting.border_policy must be 'drop' or 'partial', got '" +
                     lifting.border_policy + "'");
  }
  if (!(lifting.max_depth > lifting.min_depth)) {
    throw InputError("lifting.min_depth/max_depth must satisfy 0 <= min_depth < max_depth");
  }
  split.validate();
  keyframes.validate();
  merge.validate();
  tracks.validate();
  initial_state.validate();
  drift.validate();
  relations.validate();
  detector.validate();
}

MemoryUpdater::MemoryUpdater(UpdaterConfig config)
    : config_((config.validate(), std::move(config))),
      drift_(config_.drift, UpAxis::parse(config_.relations.up_axis)) {
  if (config_.drift.enabled && config_.drift.method == "surface") {
    surface_ = std::make_unique<SurfaceTracker>(config_.drift.surface);
  }
  if (config_.compute_features) {
    obj_encoder_ = make_encoder(config_.obj_encoder);
    dino_encoder_ = make_encoder(config_.dino_encoder);
    ctx_encoder_ = make_encoder(config_.ctx_encoder);
  }
}

MemoryUpdater::~MemoryUpdater() = default;

Feature MemoryUpdater::frame_feature(const cv::Mat& rgb) const {
  if (!config_.compute_features || rgb.empty()) return {};
  return ctx_encoder_->encode(rgb);
}

std::vector<Observation> MemoryUpdater::observe(const FrameInput& f, FrameReport& report) {
  validate_frame(f);
  std::vector<Observation> out;
  const bool features = config_.compute_features && !f.rgb.empty();
  const Feature ctx = frame_feature(f.rgb);
  const cv::Rect image(0, 0, f.intrinsics.width, f.intrinsics.height);
  for (int i = 0; i < int(f.detections.size()); ++i) {
    const Detection& d = f.detections[i];
    cv::Mat mask = d.mask;
    const bool dropped_at_border =
        border_policy_drops(config_.lifting) &&
        touches_border(d.box, image.width, image.height, config_.lifting.border_fraction);
    if (mask.empty() && config_.segment_boxes && !dropped_at_border) {
      mask = segment_box_from_depth(f.depth, d.box, f.intrinsics, config_.segmentation);
      if (mask.empty()) {
        ++report.rejected["no object segmented in the box"];
        continue;
      }
    }
    const LiftResult lr =
        lift_detection(f.depth, mask, d.box, f.intrinsics, f.pose, config_.lifting, scratch_);
    if (!lr.ok()) {
      ++report.rejected[to_string(lr.status)];
      continue;
    }
    Observation o;
    o.detection = i;
    o.category = d.category;
    o.score = d.score;
    o.box2d = d.box & image;
    o.box = lr.box;
    o.points = lr.kept_points;
    o.unseen_faces = lr.unseen_faces;
    if (lr.border_cut) ++report.partial;
    // Only for kept detections (the authors' implementation encodes dropped ones too).
    if (features) {
      const cv::Mat crop = f.rgb(o.box2d);
      o.obj_feat = obj_encoder_->encode(crop);
      o.dino_feat = dino_encoder_->encode(crop);
      o.ctx_feat = ctx;
    }
    out.push_back(std::move(o));
  }
  report.lifted = int(out.size());
  return out;
}

MemoryUpdate MemoryUpdater::compute_reid_update(const FrameInput& f, const Memory& memory,
                                                FrameReport* report_out) {
  FrameReport local;
  FrameReport& report = report_out ? *report_out : local;
  report = FrameReport{};
  report.frame_id = f.frame_id;
  report.detections = int(f.detections.size());
  std::vector<Observation> obs = observe(f, report);
  return compute_reid_update(f, std::move(obs), memory, &report);
}

namespace {

// The per-frame state of compute_reid_update, handed from one step of Algorithm 4 to the next.
struct ReidFrame {
  ReidFrame(const FrameInput& frame, const Memory& mem, const std::vector<Observation>& o,
            FrameReport& r, const UpdaterConfig& c, ImageEncoder* obj, ImageEncoder* dino)
      : f(frame), memory(mem), obs(o), report(r), config(c), obj_encoder(obj), dino_encoder(dino) {}

  const FrameInput& f;
  const Memory& memory;
  const std::vector<Observation>& obs;
  FrameReport& report;
  const UpdaterConfig& config;
  ImageEncoder* obj_encoder;
  ImageEncoder* dino_encoder;
  bool have_features = false;
  // Working copies of every entry this frame changes; created objects get provisional ids
  // after the memory's counter (they are older-than nothing, so dedup keeps existing ones).
  std::map<ObjectId, ObjectEntry> work;
  ObjectId first_new = 0;
  std::vector<ObjectId> newly_dynamic;
  std::vector<int> pending;             // observations not matched yet
  std::vector<ObjectId> updated;        // U of the authors' implementation
  std::map<int, ObjectId> observed_as;  // observation -> memory id
  std::set<ObjectId> observed;          // memory ids observed in this frame
  std::map<ObjectId, ObjectId> merged_into;
  std::vector<ObjectId> expired;          // tentative entries dropped unconfirmed
  std::set<ObjectId> swap_candidates;     // static objects that a vetoed observation looks like
  std::vector<ReidMatch> static_matches;  // of step 5, for the drift anchors

  double seconds_since_seen(const ObjectEntry& e) const {
    return double(f.stamp - e.last_seen_stamp) * 1e-9;
  }
  // Moving with the camera and seen a moment ago: its old place says nothing about it.
  bool followed(const ObjectEntry& e) const {
    return (e.carried || e.state == ObjectState::kInHand) &&
           seconds_since_seen(e) <= config.tracks.carry_max_gap_s;
  }
  // Merges the observation of `m` into its object (`carried`: whether it moves with the camera)
  // and records it, for the re-ID steps.
  void merge(const ReidMatch& m, MergeKind kind, bool carried) {
    ObjectEntry& e = edit(m.object);
    merge_observation(e, obs[m.observation], kind, config.merge, f.frame_id, f.stamp);
    e.carried = carried;
    updated.push_back(m.object);
    observe_as(m.observation, m.object);
  }
  // Records that observation `o` became entry `id` (merged or created).
  void observe_as(int o, ObjectId id) {
    observed_as[o] = id;
    observed.insert(id);
    const ObjectEntry* before = memory.find(id);
    note_observation(edit(id), obs[o], f.pose, f.stamp, before ? before->last_seen_stamp : 0,
                     config.tracks);
  }

  const ObjectEntry* get(ObjectId id) const {
    const auto w = work.find(id);
    return w != work.end() ? &w->second : memory.find(id);
  }
  ObjectEntry& edit(ObjectId id) {
    const auto w = work.find(id);
    if (w != work.end()) return w->second;
    return work[id] = *memory.find(id);
  }
  // Boxes near `box`: the index holds the boxes before this frame, `work` the new ones.
  std::vector<ObjectId> neighbours(const Aabb& box) const {
    std::vector<ObjectId> ids = memory.index().query_box(box);
    for (const auto& [id, e] : work) {
      if (e.box.intersects(box)) ids.push_back(id);
    }
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    return ids;
  }
  double visual_of_crop(const ObjectEntry& e, const cv::Rect& crop) const {
    const cv::Mat img = f.rgb(crop);
    return visual_similarity(obj_encoder->encode(img), dino_encoder->encode(img), e.obj_feat,
                             e.dino_feat, config.dynamic_reid.visual);
  }
  // Drops the observations of `matches` from `pending`.
  void take(const std::vector<ReidMatch>& matches) {
    std::set<int> done;
    for (const ReidMatch& m : matches) done.insert(m.observation);
    pending.erase(
        std::remove_if(pending.begin(), pending.end(), [&](int o) { return done.count(o) != 0; }),
        pending.end());
  }
};

// Whether a and b differ in nothing reid owns except the dynamic flag.
bool same_reid_fields_but_dynamic(const ObjectEntry& a, const ObjectEntry& b) {
  return a.observation_count == b.observation_count && a.box == b.box &&
         a.category_votes == b.category_votes && a.status == b.status && a.carried == b.carried &&
         a.absent_evidence == b.absent_evidence && a.seen_from_camera == b.seen_from_camera;
}

// Step 4 (C.3): split the memory in view into static and dynamic objects.
void split_memory(ReidFrame& s) {
  const FrameInput& f = s.f;
  const SplitConfig& sc = s.config.split;
  if (!(s.config.dynamic_mode && sc.method != "off")) return;
  const bool visual_ok = s.have_features;
  // Whether the place of `e` is seen empty: by depth, or, where depth sees only the support
  // (a thin object or its absence), by the paper's visual test.
  auto place_empty = [&](const ObjectEntry& e) {
    const SplitVerdict v = depth_test(e.box, f.depth, f.intrinsics, f.pose, sc);
    if (v == SplitVerdict::kDynamic) return true;
    if (v != SplitVerdict::kUndecided || !sc.visual_when_undecided || !visual_ok ||
        e.obj_feat.empty()) {
      return false;
    }
    const auto crop = visible_crop(e.box, f.depth, f.intrinsics, f.pose, sc);
    return crop && s.visual_of_crop(e, *crop) < sc.visual_threshold;
  };
  for (ObjectId id :
       s.memory.index().query_frustum(f.intrinsics, f.pose, sc.min_depth, sc.max_depth)) {
    const ObjectEntry& e = *s.memory.find(id);
    if (e.status == TrackStatus::kTentative || s.followed(e)) continue;
    if (e.dynamic) {
      const auto centre = project(f.intrinsics, f.pose, e.box.center(), sc.min_depth);
      if (!centre || !in_image(f.intrinsics, centre->u, centre->v)) continue;
      const DepthEvidence ev = depth_evidence(e.box, f.depth, f.intrinsics, f.pose, sc);
      // Absence: the place is seen empty again.
      if (e.status == TrackStatus::kConfirmed && s.config.tracks.absent_after_frames > 0 &&
          place_empty(e)) {
        ObjectEntry& x = s.edit(id);
        if (++x.absent_evidence >= std::uint32_t(s.config.tracks.absent_after_frames)) {
          x.status = TrackStatus::kAbsent;
          ++s.report.became_absent;
        }
        continue;
      }
      // Re-validation of D: the old place is in view and shows the object again.
      if (!sc.revalidate) continue;
      if (ev.valid == 0 || 2 * ev.on_surface <= ev.valid) continue;
      if (visual_ok && !e.obj_feat.empty()) {
        const auto crop = visible_crop(e.box, f.depth, f.intrinsics, f.pose, sc);
        if (!crop || s.visual_of_crop(e, *crop) < sc.visual_threshold) continue;
      }
      ObjectEntry& x = s.edit(id);
      x.dynamic = false;
      x.absent_evidence = 0;
      if (x.status == TrackStatus::kAbsent) x.status = TrackStatus::kConfirmed;
      ++s.report.revalidated;
      continue;
    }
    bool dynamic = false;
    if (sc.method == "depth" || sc.method == "depth_and_visual") {
      dynamic = place_empty(e);
    }
    if ((sc.method == "visual" || (sc.method == "depth_and_visual" && dynamic)) && visual_ok &&
        !e.obj_feat.empty()) {
      // The paper's test: the crop where the object should be no longer looks like it.
      // With depth_and_visual, a testable crop that still looks like the object vetoes depth.
      if (const auto crop = visible_crop(e.box, f.depth, f.intrinsics, f.pose, sc)) {
        dynamic = s.visual_of_crop(e, *crop) < sc.visual_threshold;
      }
    }
    if (dynamic) {
      ObjectEntry& x = s.edit(id);
      x.dynamic = true;
      x.absent_evidence = 1;
      if (s.config.tracks.absent_after_frames == 1) {
        x.status = TrackStatus::kAbsent;
        ++s.report.became_absent;
      }
      s.newly_dynamic.push_back(id);
      ++s.report.newly_dynamic;
    }
  }
}

// Step 4b / 5b (ours): follow objects that move with the camera. With `followed_only`, before
// static re-ID, the entries carried or in hand a moment ago (so that the static average does not
// drag them back to where they were); otherwise, after it, every entry seen a moment ago near the
// camera that no observation matched yet (an object being picked up). Candidates are looked up
// in the index around the camera, where a carried object is.
void follow_carried(ReidFrame& s, bool followed_only) {
  const TrackConfig& tc = s.config.tracks;
  if (!tc.follow_carried || s.pending.empty()) return;
  const Eigen::Vector3d reach = Eigen::Vector3d::Constant(2.5);
  const Aabb around{s.f.pose.t - reach, s.f.pose.t + reach};
  std::vector<const ObjectEntry*> candidates;
  for (ObjectId id : s.neighbours(around)) {
    const ObjectEntry* e = s.get(id);
    if (!e || s.observed.count(id) || s.merged_into.count(id)) continue;
    if (e->status == TrackStatus::kAbsent) continue;
    if (s.seconds_since_seen(*e) > tc.carry_max_gap_s || s.seconds_since_seen(*e) <= 0) continue;
    if (followed_only && !s.followed(*e)) continue;
    candidates.push_back(e);
  }
  if (candidates.empty()) return;
  std::vector<MatchEdge> edges;
  for (int l = 0; l < int(s.pending.size()); ++l) {
    for (int r = 0; r < int(candidates.size()); ++r) {
      const auto w = carry_edge_weight(s.obs[s.pending[l]], *candidates[r], s.f.pose, s.f.stamp, tc,
                                       s.config.dynamic_reid);
      if (w) edges.push_back({l, r, *w});
    }
  }
  std::vector<ReidMatch> matches;
  for (const auto& [l, r] :
       max_cardinality_matching(int(s.pending.size()), int(candidates.size()), edges)) {
    matches.push_back({s.pending[l], candidates[r]->id, 0.0});
  }
  // Carried: the box is where the object is now (the dynamic merge restarts it).
  for (const ReidMatch& m : matches) s.merge(m, MergeKind::kDynamic, true);
  s.report.carried_matches += int(matches.size());
  s.take(matches);
}

double visual_of(const Observation& o, const ObjectEntry& e, const VisualConfig& c) {
  if (o.obj_feat.empty() || e.obj_feat.empty() || o.obj_feat.model != e.obj_feat.model ||
      o.dino_feat.model != e.dino_feat.model) {
    return -1;
  }
  return visual_similarity(o.obj_feat, o.dino_feat, e.obj_feat, e.dino_feat, c);
}

// Step 5b (ours): the swap veto of StaticReidConfig. Returns the matches that stand; the objects
// of vetoed ones are marked moved and the objects the observations look like are remembered as
// dynamic re-ID candidates.
std::vector<ReidMatch> veto_swaps(ReidFrame& s, std::vector<ReidMatch> matches) {
  const StaticReidConfig& sc = s.config.static_reid;
  const DynamicReidConfig& dc = s.config.dynamic_reid;
  if (!sc.swap_veto || !s.config.dynamic_mode || !s.have_features) return matches;
  std::map<ObjectId, double> suspect;  // object -> visual score of its match
  for (const ReidMatch& m : matches) {
    const ObjectEntry& e = *s.get(m.object);
    if (e.observation_count < std::uint32_t(sc.swap_min_observations)) continue;
    const double v = visual_of(s.obs[m.observation], e, dc.visual);
    if (v >= 0 && v < dc.visual_gate) suspect[m.object] = v;
  }
  if (suspect.empty()) return matches;
  std::set<ObjectId> matched;
  for (const ReidMatch& m : matches) matched.insert(m.object);
  std::vector<ReidMatch> kept;
  for (const ReidMatch& m : matches) {
    if (!suspect.count(m.object)) {
      kept.push_back(m);
      continue;
    }
    const Observation& o = s.obs[m.observation];
    ObjectId best = -1;
    double best_v = std::max(dc.visual_gate, suspect.at(m.object) + sc.swap_margin);
    auto consider = [&](const ObjectEntry& y) {
      if (y.id == m.object || y.status != TrackStatus::kConfirmed || s.merged_into.count(y.id)) {
        return;
      }
      if (s.observed.count(y.id) || (matched.count(y.id) && !suspect.count(y.id))) return;
      if (y.observation_count < std::uint32_t(sc.swap_min_observations)) return;
      if (!y.category_votes.count(o.category) || vol_sim(o.box, y.box) < dc.volsim_gate) return;
      const double v = visual_of(o, y, dc.visual);
      if (v >= best_v) {
        best = y.id;
        best_v = v;
      }
    };
    for (const auto& [id, e] : s.memory.entries()) consider(*s.get(id));
    if (best < 0) {
      kept.push_back(m);
      continue;
    }
    ObjectEntry& x = s.edit(m.object);
    x.dynamic = true;
    s.newly_dynamic.push_back(m.object);
    ++s.report.newly_dynamic;
    ++s.report.swaps;
    s.swap_candidates.insert(best);
  }
  return kept;
}

// Step 5 (Alg. 2): static re-ID against the static objects near each observation.
void reid_static(ReidFrame& s) {
  std::vector<ObjectId> ids;
  for (int o : s.pending) {
    for (ObjectId id : s.neighbours(s.obs[o].box)) ids.push_back(id);
  }
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  std::vector<const ObjectEntry*> candidates;
  for (ObjectId id : ids) {
    const ObjectEntry* e = s.get(id);
    if (e && !e->dynamic && !s.observed.count(id)) candidates.push_back(e);
  }
  const auto matches =
      veto_swaps(s, static_reid(s.obs, s.pending, candidates, s.config.static_reid));
  for (const ReidMatch& m : matches) s.merge(m, MergeKind::kStatic, false);  // at rest
  s.report.static_matches = int(matches.size());
  s.take(matches);
  s.static_matches = matches;
}

// Step 6 (Alg. 3): dynamic re-ID of the rest against the whole dynamic list D.
void reid_dynamic(ReidFrame& s) {
  if (!(s.config.dynamic_mode && !s.pending.empty())) return;
  std::set<ObjectId> dyn(s.memory.dynamic_ids().begin(), s.memory.dynamic_ids().end());
  for (const auto& [id, e] : s.work) {
    if (e.dynamic) {
      dyn.insert(id);
    } else {
      dyn.erase(id);
    }
  }
  dyn.insert(s.swap_candidates.begin(), s.swap_candidates.end());
  // Ours: an object in hand or carried is not at rest where its box is, wherever the split
  // would find it; after the camera lost it for longer than carry_max_gap_s it comes back here
  // instead of as a copy.
  for (ObjectId id : s.memory.held_ids()) {
    const ObjectEntry* e = s.get(id);
    if (e && e->status != TrackStatus::kTentative) dyn.insert(id);
  }
  std::vector<const ObjectEntry*> candidates;
  for (ObjectId id : dyn) {
    if (!s.observed.count(id)) candidates.push_back(s.get(id));
  }
  const auto matches = dynamic_reid(s.obs, s.pending, candidates, s.config.dynamic_reid);
  // Unlike the authors' implementation, moved objects are deduplicated too (merge adds to U).
  for (const ReidMatch& m : matches) s.merge(m, MergeKind::kDynamic, false);
  s.report.dynamic_matches = int(matches.size());
  s.take(matches);
}

// Step 7: every remaining observation is a new object.
void create_new_objects(ReidFrame& s) {
  ObjectId next = s.first_new;
  for (int o : s.pending) {
    ObjectEntry e = entry_from_observation(s.obs[o], s.f.frame_id, s.f.stamp);
    e.id = next;
    // A new object is believed once it has been seen often enough (k = 1: at once, the paper).
    e.status = TrackStatus::kTentative;
    s.work[next] = std::move(e);
    s.updated.push_back(next);
    s.observe_as(o, next);
    ++next;
  }
  s.report.created = int(s.pending.size());
}

// Step 8: duplicate removal over U; the oldest (smallest id) survives and absorbs the rest.
void remove_duplicates(ReidFrame& s) {
  auto get = [&](ObjectId id) { return s.get(id); };
  auto neighbours = [&](const Aabb& box) { return s.neighbours(box); };
  for (const auto& group : find_duplicate_groups(s.updated, get, neighbours, s.config.dedup)) {
    const ObjectId survivor = group.front();
    for (std::size_t k = 1; k < group.size(); ++k) {
      const ObjectEntry& dup = *s.get(group[k]);
      ObjectEntry& into = s.edit(survivor);
      const bool confirmed =
          into.status != TrackStatus::kTentative || dup.status != TrackStatus::kTentative;
      const bool carried = into.carried || dup.carried;
      merge_duplicate(into, dup, s.config.merge);
      into.carried = carried;
      const bool enough =
          into.observation_count >= std::uint32_t(s.config.tracks.confirm_observations);
      if (into.status == TrackStatus::kTentative && (confirmed || enough)) {
        into.status = TrackStatus::kConfirmed;
      }
      s.merged_into[group[k]] = survivor;
      ++s.report.duplicates_merged;
    }
  }
}

// Step 8b (ours, not in the paper or the authors' implementation): late dynamic re-ID. An object
// found dynamic in this frame may already have been seen at its new place before its old place
// came into view (moved while the camera looked away, or carried off as it was picked up): it
// then exists twice, the new copy first seen after the old one was last seen. A copy that passes
// Algorithm 3's gate is folded into the old object, which keeps its id and takes the new place.
// Rare (only objects marked dynamic this frame), so the candidates are a plain scan.
// Folds `copy_id` (an entry first seen after `x` was last seen) into the moved object `x`, which
// keeps its id and takes the copy's place.
void fold_moved_copy(ReidFrame& s, ObjectId x, ObjectId copy_id) {
  ObjectEntry copy = *s.get(copy_id);
  ObjectEntry& moved = s.edit(x);
  absorb_moved_copy(moved, copy, s.config.merge);
  moved.status = TrackStatus::kConfirmed;
  moved.absent_evidence = 0;
  moved.carried = copy.carried;
  moved.seen_from_camera = copy.seen_from_camera;
  // Duplicates this frame merged into the copy now go to the moved object (no chain).
  for (auto& [from, into] : s.merged_into) {
    if (into == copy_id) into = x;
  }
  s.merged_into[copy_id] = x;
  ++s.report.dynamic_matches;
  ++s.report.late_dynamic_matches;
}

// Algorithm 3's gate between a moved object and an entry that may be its copy.
std::optional<double> copy_weight(const ObjectEntry& copy, const ObjectEntry& moved,
                                  const DynamicReidConfig& config) {
  if (copy.first_seen_frame <= moved.last_seen_frame) return std::nullopt;
  Observation probe;
  probe.category = copy.category;
  probe.box = copy.box;
  probe.obj_feat = copy.obj_feat;
  probe.dino_feat = copy.dino_feat;
  return dynamic_edge_weight(probe, moved, config);
}

void late_dynamic_reid(ReidFrame& s) {
  if (!(s.config.dynamic_mode && s.config.late_dynamic_reid)) return;
  std::set<ObjectId> taken;  // copies folded this frame
  auto usable_copy = [&](const ObjectEntry& y) {
    return !y.dynamic && !s.merged_into.count(y.id) && !taken.count(y.id);
  };
  // (a) Objects found dynamic in this frame, against every newer entry.
  for (ObjectId x : s.newly_dynamic) {
    const ObjectEntry* old = s.get(x);
    if (!old || !old->dynamic || s.merged_into.count(x)) continue;
    ObjectId best = -1;
    double best_w = 0;
    auto consider = [&](const ObjectEntry& y) {
      if (y.id == x || !usable_copy(y)) return;
      const auto w = copy_weight(y, *old, s.config.dynamic_reid);
      if (w && *w > best_w) {
        best = y.id;
        best_w = *w;
      }
    };
    for (const auto& [id, e] : s.work) consider(e);
    for (const auto& [id, e] : s.memory.entries()) {
      if (!s.work.count(id) && e.first_seen_frame > old->last_seen_frame) consider(e);
    }
    if (best < 0) continue;
    fold_moved_copy(s, x, best);
    taken.insert(best);
  }
  // (b) Objects already in D (dynamic or absent), against the newer entries observed in this
  // frame: the copy was made when the object was first seen at its new place, but its box,
  // seen from one side, was then too small for VolSim; it passes once more views widened it.
  // Looked up by category, so the cost is the frame's observations times the look-alikes in D.
  std::map<std::string, std::vector<ObjectId>> moved_by_category;
  for (ObjectId x : s.memory.dynamic_ids()) {
    const ObjectEntry* e = s.get(x);
    if (!e || !e->dynamic || s.merged_into.count(x) || s.observed.count(x) ||
        e->status == TrackStatus::kTentative ||
        std::count(s.newly_dynamic.begin(), s.newly_dynamic.end(), x)) {
      continue;
    }
    for (const auto& [category, votes] : e->category_votes)
      moved_by_category[category].push_back(x);
  }
  if (moved_by_category.empty()) return;
  std::set<ObjectId> folded;  // moved objects that took a copy this frame
  for (ObjectId y_id : s.observed) {
    const ObjectEntry* y = s.get(y_id);
    if (!y || !usable_copy(*y)) continue;
    const auto it = moved_by_category.find(y->category);
    if (it == moved_by_category.end()) continue;
    ObjectId best = -1;
    double best_w = 0;
    for (ObjectId x : it->second) {
      if (x == y_id || folded.count(x)) continue;
      const auto w = copy_weight(*y, *s.get(x), s.config.dynamic_reid);
      if (w && *w > best_w) {
        best = x;
        best_w = *w;
      }
    }
    if (best < 0) continue;
    fold_moved_copy(s, best, y_id);
    taken.insert(y_id);
    folded.insert(best);
  }
}

// Step 8c (ours): tentative entries not confirmed within their window are dropped; entries
// confirmed this frame are counted.
void settle_tentative(ReidFrame& s) {
  for (const auto& [id, e] : s.work) {
    if (id >= s.first_new || s.merged_into.count(id)) continue;
    const ObjectEntry* before = s.memory.find(id);
    if (before && before->status == TrackStatus::kTentative &&
        e.status == TrackStatus::kConfirmed) {
      ++s.report.confirmed;
    }
  }
  for (ObjectId id : s.memory.tentative_ids()) {
    if (s.observed.count(id) || s.merged_into.count(id)) continue;
    const ObjectEntry* e = s.get(id);
    if (!e || e->status != TrackStatus::kTentative) continue;
    if (!tentative_expired(*e, s.f.stamp, s.config.tracks)) continue;
    s.expired.push_back(id);
    s.work.erase(id);
    ++s.report.dropped_tentative;
  }
}

// Step 9: the batch.
MemoryUpdate build_batch(ReidFrame& s) {
  const FrameInput& f = s.f;
  const Memory& memory = s.memory;
  const ObjectId first_new = s.first_new;
  std::map<ObjectId, ObjectId>& merged_into = s.merged_into;
  MemoryUpdate u;
  u.update_id = make_update_id(Role::kReid, f.frame_id, f.stamp);
  u.role = Role::kReid;
  u.base_version = memory.version();
  auto placeholder = [&](ObjectId id) { return id >= first_new ? -(id - first_new + 1) : id; };
  // Merges first, for every merged existing object (touched this frame or not).
  for (const auto& [id, into] : merged_into) {
    if (id >= first_new) continue;  // a new object folded into another is simply not created
    MemoryOp op;
    op.kind = OpKind::kMergeInto;
    op.object_id = id;
    op.base_revision = memory.find(id)->reid_revision;
    op.into_id = into;
    u.ops.push_back(std::move(op));
  }
  for (ObjectId id : s.expired) {
    MemoryOp op;
    op.kind = OpKind::kRemove;
    op.object_id = id;
    op.base_revision = memory.find(id)->reid_revision;
    u.ops.push_back(std::move(op));
  }
  for (const auto& [id, e] : s.work) {
    if (merged_into.count(id)) continue;
    MemoryOp op;
    op.object_id = placeholder(id);
    if (id >= first_new) {
      op.kind = OpKind::kCreate;
      op.entry = e;
      op.entry.id = -1;
    } else {
      const ObjectEntry& before = *memory.find(id);
      op.base_revision = before.reid_revision;
      if (same_reid_fields_but_dynamic(before, e)) {
        if (before.dynamic == e.dynamic) continue;
        op.kind = OpKind::kSetDynamic;
        op.dynamic = e.dynamic;
      } else {
        op.kind = OpKind::kUpdate;
        op.entry = e;
      }
    }
    u.ops.push_back(std::move(op));
  }
  return u;
}

// The frame record of the batch: pose, frame feature and what each observation became.
FrameRecord frame_record(ReidFrame& s, const Feature& ctx_feat) {
  const ObjectId first_new = s.first_new;
  std::map<ObjectId, ObjectId>& merged_into = s.merged_into;
  auto placeholder = [&](ObjectId id) { return id >= first_new ? -(id - first_new + 1) : id; };
  FrameRecord rec;
  rec.frame_id = s.f.frame_id;
  rec.stamp = s.f.stamp;
  rec.pose = s.f.pose;
  rec.ctx_feat = ctx_feat;
  for (const auto& [o, id] : s.observed_as) {
    ObjectId seen = id;
    while (merged_into.count(seen)) seen = merged_into[seen];
    rec.visible_ids.push_back(placeholder(seen));
    rec.observations.push_back({s.obs[o].detection, placeholder(seen)});
  }
  std::sort(rec.visible_ids.begin(), rec.visible_ids.end());
  rec.visible_ids.erase(std::unique(rec.visible_ids.begin(), rec.visible_ids.end()),
                        rec.visible_ids.end());
  return rec;
}

// The drift anchors of the frame (DriftConfig): static matches of whole views (no unseen face)
// to confirmed objects at rest whose box averages enough observations, with their box as it
// was before this frame.
std::vector<DriftAnchor> drift_anchors(const ReidFrame& s) {
  std::vector<DriftAnchor> anchors;
  for (const ReidMatch& m : s.static_matches) {
    const Observation& o = s.obs[m.observation];
    const ObjectEntry* e = s.memory.find(m.object);
    if (!e || o.unseen_faces != kNoFaces || e->status != TrackStatus::kConfirmed || e->dynamic ||
        e->carried || e->state == ObjectState::kInHand ||
        int(e->box_observation_count) < s.config.drift.anchor_min_observations) {
      continue;
    }
    anchors.push_back({o.box.center(), e->box.center()});
  }
  return anchors;
}

}  // namespace

MemoryUpdate MemoryUpdater::compute_reid_update(const FrameInput& raw, std::vector<Observation> obs,
                                                const Memory& memory, FrameReport* report_out) {
  validate_frame(raw);
  // Into the memory's world (DriftConfig): the same for frames lifted here or by the lifting node.
  // The frame is copied only when its pose changes.
  FrameReport local;
  FrameReport& report = report_out ? *report_out : local;
  FrameInput corrected;
  if (surface_) {
    // The frame's own depth corrects its pose (SurfaceTracker).
    std::vector<cv::Rect> movable;
    for (const Observation& o : obs) {
      if ((o.box.max - o.box.min).norm() < config_.drift.surface.max_movable_m) {
        movable.push_back(o.box2d);
      }
    }
    report.surface = surface_->track(raw.pose, raw.depth, raw.intrinsics, movable);
    corrected = raw;
    corrected.pose = surface_->correct(raw.pose);
    for (Observation& o : obs) o.box = correct_box(surface_->correction(), o.box);
  } else if (config_.drift.enabled) {
    drift_.predict(raw.stamp, raw.pose, memory.size() == 0);
    corrected = raw;
    corrected.pose = drift_.correct(raw.pose);
    for (Observation& o : obs) o.box = correct_box(drift_.correction(), o.box);
  }
  const FrameInput& f = config_.drift.enabled ? corrected : raw;
  report.frame_id = f.frame_id;
  ReidFrame s(f, memory, obs, report, config_, obj_encoder_.get(), dino_encoder_.get());
  s.have_features = config_.compute_features && !f.rgb.empty();
  s.first_new = memory.next_id();
  s.pending.resize(obs.size());
  for (int i = 0; i < int(obs.size()); ++i) s.pending[i] = i;

  split_memory(s);
  follow_carried(s, true);
  reid_static(s);
  follow_carried(s, false);
  reid_dynamic(s);
  create_new_objects(s);
  remove_duplicates(s);
  late_dynamic_reid(s);
  settle_tentative(s);
  // New objects folded into another one are not created after all.
  report.created -= int(std::count_if(s.merged_into.begin(), s.merged_into.end(),
                                      [&](const auto& kv) { return kv.first >= s.first_new; }));
  MemoryUpdate u = build_batch(s);
  u.frame = frame_record(s, !obs.empty() ? obs.front().ctx_feat : frame_feature(f.rgb));
  u.frame->keyframe = make_keyframe(f);
  if (surface_) {
    report.correction = surface_->correction();
  } else {
    if (config_.drift.enabled) report.drift_anchors = drift_.update(drift_anchors(s));
    report.correction = drift_.correction();
  }
  return u;
}

MemoryUpdate MemoryUpdater::compute_relation_update(const Memory& memory,
                                                    const std::vector<ObjectId>& changed,
                                                    const std::string& update_id) const {
  MemoryUpdate u;
  u.update_id = update_id;
  u.role = Role::kRelations;
  u.base_version = memory.version();
  auto get = [&](ObjectId id) { return memory.find(id); };
  auto neighbours = [&](const Aabb& box) { return memory.index().query_box(box); };
  std::map<ObjectId, std::vector<RelatedObject>> fresh;
  std::set<ObjectId> affected;
  for (ObjectId id : changed) {
    const ObjectEntry* e = memory.find(id);
    if (!e) continue;
    affected.insert(id);
    for (const RelatedObject& r : e->related) affected.insert(r.other_id);  // old partners
    auto rel = relations_of(id, get, neighbours, config_.relations);
    for (const RelatedObject& r : rel) affected.insert(r.other_id);  // new partners
    fresh[id] = std::move(rel);
  }
  for (ObjectId id : affected) {
    const ObjectEntry* e = memory.find(id);
    if (!e) continue;
    auto it = fresh.find(id);
    std::vector<RelatedObject> rel =
        it != fresh.end() ? it->second : relations_of(id, get, neighbours, config_.relations);
    if (rel == e->related) continue;
    MemoryOp op;
    op.kind = OpKind::kSetRelations;
    op.object_id = id;
    op.base_revision = e->revision;
    op.relations = std::move(rel);
    u.ops.push_back(std::move(op));
  }
  return u;
}

std::shared_ptr<const Keyframe> MemoryUpdater::make_keyframe(const FrameInput& f) {
  const KeyframeConfig& k = config_.keyframes;
  if (!k.enabled || f.rgb.empty()) return nullptr;
  const auto interval = StampNs(k.min_interval_s * 1e9);
  // A stamp before the last keyframe (a replay started again) restarts the cadence.
  if (last_keyframe_ && f.stamp >= *last_keyframe_ && f.stamp - *last_keyframe_ < interval) {
    return nullptr;
  }
  auto key = std::make_shared<Keyframe>();
  key->intrinsics = f.intrinsics;
  cv::Mat image = f.rgb;
  if (k.max_width > 0 && image.cols > k.max_width) {
    const double scale = double(k.max_width) / image.cols;
    cv::resize(f.rgb, image,
               cv::Size(k.max_width, std::max(1, int(std::lround(image.rows * scale)))), 0, 0,
               cv::INTER_AREA);
    Intrinsics& in = key->intrinsics;
    in.fx *= scale;
    in.fy *= scale;
    in.cx *= scale;
    in.cy *= scale;
    in.width = image.cols;
    in.height = image.rows;
  }
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".jpg", image, bytes, {cv::IMWRITE_JPEG_QUALITY, k.jpeg_quality})) {
    return nullptr;  // OpenCV without a JPEG codec: the frame keeps its record, without image
  }
  key->jpeg.assign(bytes.begin(), bytes.end());
  last_keyframe_ = f.stamp;
  return key;
}

FrameReport MemoryUpdater::process(const FrameInput& frame, Memory& memory, ObjectStore* store) {
  FrameReport report;
  const MemoryUpdate reid = compute_reid_update(frame, memory, &report);
  const PreparedUpdate prepared = memory.prepare(reid);
  if (store) store->commit(prepared);
  const ApplyResult applied = memory.commit(prepared);
  if (config_.relations_enabled) {
    std::vector<ObjectId> changed = applied.changed;
    const MemoryUpdate rel = compute_relation_update(
        memory, changed, make_update_id(Role::kRelations, frame.frame_id, frame.stamp));
    if (!rel.ops.empty()) {
      const PreparedUpdate rp = memory.prepare(rel);
      if (store) store->commit(rp);
      memory.commit(rp);
      report.relation_changes = int(rel.ops.size());
    }
  }
  // The state writer's part (pom_vlm_state in the graph): newly confirmed objects get their
  // initial STATE.
  for (ObjectId id : applied.changed) {
    const ObjectEntry* e = memory.find(id);
    if (!e) continue;
    const std::optional<MemoryUpdate> s =
        initial_state_update(*e, config_.initial_state, memory.version());
    if (!s || memory.was_applied(s->update_id)) continue;
    const PreparedUpdate sp = memory.prepare(*s);
    if (store) store->commit(sp);
    memory.commit(sp);
    ++report.initial_states;
  }
  report.version = memory.version();
  if (prepared.frame) report.visible = prepared.frame->visible_ids;
  return report;
}

}  // namespace pom
