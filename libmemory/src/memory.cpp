#include "pom/memory/memory.hpp"

#include <algorithm>
#include <string>
#include <utility>

#include "pom/memory/errors.hpp"

namespace pom {

std::string_view to_string(Role r) {
  switch (r) {
    case Role::kReid:
      return "reid";
    case Role::kRelations:
      return "relations";
    case Role::kState:
      return "state";
  }
  return "?";
}

Role role_from_string(std::string_view s) {
  if (s == "reid") return Role::kReid;
  if (s == "relations") return Role::kRelations;
  if (s == "state") return Role::kState;
  throw InputError("unknown role '" + std::string(s) + "' (expected reid, relations or state)");
}

std::string_view to_string(OpKind k) {
  switch (k) {
    case OpKind::kCreate:
      return "create";
    case OpKind::kUpdate:
      return "update";
    case OpKind::kSetDynamic:
      return "set_dynamic";
    case OpKind::kMergeInto:
      return "merge_into";
    case OpKind::kRemove:
      return "remove";
    case OpKind::kSetRelations:
      return "set_relations";
    case OpKind::kSetState:
      return "set_state";
    case OpKind::kRecordAction:
      return "record_action";
  }
  return "?";
}

std::string_view to_string(ActionSource s) {
  switch (s) {
    case ActionSource::kRules:
      return "rules";
    case ActionSource::kVlm:
      return "vlm";
    case ActionSource::kAgent:
      return "agent";
  }
  return "?";
}

ActionSource action_source_from_string(std::string_view s) {
  if (s == "rules") return ActionSource::kRules;
  if (s == "vlm") return ActionSource::kVlm;
  if (s == "agent") return ActionSource::kAgent;
  throw InputError("unknown action source '" + std::string(s) + "' (expected rules, vlm or agent)");
}

std::string_view to_string(ActionSuccess s) {
  switch (s) {
    case ActionSuccess::kUnchecked:
      return "unchecked";
    case ActionSuccess::kYes:
      return "yes";
    case ActionSuccess::kNo:
      return "no";
    case ActionSuccess::kAssumed:
      return "assumed";
  }
  return "?";
}

ActionSuccess action_success_from_string(std::string_view s) {
  if (s == "unchecked") return ActionSuccess::kUnchecked;
  if (s == "yes") return ActionSuccess::kYes;
  if (s == "no") return ActionSuccess::kNo;
  if (s == "assumed") return ActionSuccess::kAssumed;
  throw InputError("unknown action success '" + std::string(s) +
                   "' (expected unchecked, yes, no or assumed)");
}

Role owner_of(OpKind k) {
  switch (k) {
    case OpKind::kSetRelations:
      return Role::kRelations;
    case OpKind::kSetState:
    case OpKind::kRecordAction:
      return Role::kState;
    default:
      return Role::kReid;
  }
}

namespace {

// Finite values, and the name of the model that made them (features of two models are never
// compared, so one without a name cannot be stored).
void check_feature(const Feature& f, const std::string& what) {
  check_finite(f, what.c_str());
  if (!f.values.empty() && f.model.empty()) throw InputError(what + " names no model");
}

void check_reid_fields(const ObjectEntry& e, const std::string& where) {
  if (!e.box.valid()) throw InputError(where + ": box is not finite or has min > max");
  // Category names as the store keeps them (it refuses to load others: docs/protocol.md).
  check_category(e.category, where);
  if (e.category_votes.size() > kMaxCategoryVotes) {
    throw InputError(where + ": votes for " + std::to_string(e.category_votes.size()) +
                     " categories (at most " + std::to_string(kMaxCategoryVotes) + ")");
  }
  for (const auto& [name, votes] : e.category_votes) {
    check_category(name, where + ": vote");
    if (votes < 1) {
      throw InputError(where + ": category '" + name + "' has " + std::to_string(votes) +
                       " votes (at least 1)");
    }
  }
  check_feature(e.obj_feat, where + ": obj_feat");
  check_feature(e.dino_feat, where + ": dino_feat");
  check_feature(e.ctx_feat, where + ": ctx_feat");
}

void check_same_model(const Feature& now, const Feature& next, const char* slot,
                      const std::string& where) {
  if (!now.empty() && !next.empty() && now.model != next.model) {
    throw FeatureModelMismatch(where + ": " + slot + " of model '" + next.model +
                               "' cannot replace one of model '" + now.model + "'");
  }
}

// Copies the fields the reid role owns.
void assign_reid_fields(ObjectEntry& dst, const ObjectEntry& src) {
  dst.category = src.category;
  dst.category_votes = src.category_votes;
  dst.box = src.box;
  dst.obj_feat = src.obj_feat;
  dst.dino_feat = src.dino_feat;
  dst.ctx_feat = src.ctx_feat;
  dst.dynamic = src.dynamic;
  dst.status = src.status;
  dst.carried = src.carried;
  dst.seen_from_camera = src.seen_from_camera;
  dst.camera_velocity = src.camera_velocity;
  dst.absent_evidence = src.absent_evidence;
  dst.observation_count = src.observation_count;
  dst.box_observation_count = src.box_observation_count;
  dst.first_seen_frame = src.first_seen_frame;
  dst.last_seen_frame = src.last_seen_frame;
  dst.first_seen_stamp = src.first_seen_stamp;
  dst.last_seen_stamp = src.last_seen_stamp;
}

}  // namespace

Memory::Memory(SpatialIndexConfig index_config) : index_(index_config) {}

const ObjectEntry* Memory::find(ObjectId id) const {
  const auto it = entries_.find(id);
  return it == entries_.end() ? nullptr : &it->second;
}

bool Memory::was_applied(const std::string& update_id) const {
  return applied_.count(update_id) != 0;
}

void Memory::remember_rejection(const std::string& update_id, const std::string& reason) {
  if (update_id.empty() || applied_.count(update_id)) return;
  rejected_.add(update_id, reason.substr(0, kMaxRefusalReason));
}

namespace {

// The working state of Memory::prepare while it walks a batch: the touched entries with their
// final values and what the batch removes, merges and creates.
struct Batch {
  Batch(const std::map<ObjectId, ObjectEntry>& entries_in, std::string who_in, ObjectId next_in)
      : entries(entries_in), who(std::move(who_in)), next(next_in) {}

  const std::map<ObjectId, ObjectEntry>& entries;  // the memory before the batch
  const std::string who;                           // "update 'id' (role)", for messages
  std::map<ObjectId, ObjectEntry> work;            // touched entries, final values
  std::set<ObjectId> removed;
  std::map<ObjectId, ObjectId> placeholder;  // placeholder -> new id
  std::map<ObjectId, ObjectId> survivor_of;  // removed -> survivor
  std::set<ObjectId> reid_touched;           // objects whose reid-owned fields this batch sets
  std::vector<ActionRecord> actions;         // kRecordAction ops, in op order
  ObjectId next;

  ObjectId resolve(ObjectId id) const {
    if (id >= 0) return id;
    const auto it = placeholder.find(id);
    return it == placeholder.end() ? ObjectId(-1) : it->second;
  }
  ObjectEntry* live(ObjectId id) {
    if (id < 0 || removed.count(id)) return nullptr;
    auto w = work.find(id);
    if (w != work.end()) return &w->second;
    const auto e = entries.find(id);
    if (e == entries.end()) return nullptr;
    return &(work[id] = e->second);
  }
  // Existence without taking a working copy (a copy would bump the revision).
  bool exists(ObjectId id) const {
    return id >= 0 && !removed.count(id) && (work.count(id) || entries.count(id));
  }
};

// Only reid records frames, and each frame once.
void check_frame_header(const MemoryUpdate& update, const std::string& who,
                        const std::set<FrameId>& frame_ids) {
  if (update.frame && update.role != Role::kReid) {
    throw UpdateRejected(who + ": only reid may record frames");
  }
  if (update.frame && frame_ids.count(update.frame->frame_id)) {
    throw UpdateRejected(who + ": frame " + std::to_string(update.frame->frame_id) +
                         " is already recorded");
  }
  if (update.frame && update.frame->keyframe) {
    const Keyframe& k = *update.frame->keyframe;
    const std::string where = who + ": keyframe of frame " + std::to_string(update.frame->frame_id);
    if (k.jpeg.empty()) throw UpdateRejected(where + " has no image");
    try {
      k.intrinsics.validate();
    } catch (const InputError& e) {
      throw UpdateRejected(where + ": " + e.what());
    }
  }
}

void apply_create(Batch& b, const MemoryOp& op, const std::string& where) {
  if (op.object_id >= 0) throw UpdateRejected(where + ": a create needs a placeholder id < 0");
  if (b.placeholder.count(op.object_id)) throw UpdateRejected(where + ": placeholder reused");
  check_reid_fields(op.entry, where);
  const ObjectId id = b.next++;
  b.placeholder[op.object_id] = id;
  ObjectEntry e;
  assign_reid_fields(e, op.entry);
  e.id = id;
  e.revision = 0;
  b.work[id] = std::move(e);
  b.reid_touched.insert(id);
}

// A reid op on an existing object must have been computed against its current reid revision.
void check_revision(const Batch& b, const MemoryOp& op, ObjectId id, const std::string& where) {
  const auto existing = b.entries.find(id);
  if (existing != b.entries.end() && op.object_id >= 0 &&
      op.base_revision != existing->second.reid_revision) {
    throw UpdateRejected(where + ": stale, computed against reid revision " +
                         std::to_string(op.base_revision) + " but the object is at " +
                         std::to_string(existing->second.reid_revision));
  }
}

void apply_update(ObjectEntry& target, const MemoryOp& op, const std::string& where) {
  check_reid_fields(op.entry, where);
  check_same_model(target.obj_feat, op.entry.obj_feat, "obj_feat", where);
  check_same_model(target.dino_feat, op.entry.dino_feat, "dino_feat", where);
  check_same_model(target.ctx_feat, op.entry.ctx_feat, "ctx_feat", where);
  assign_reid_fields(target, op.entry);
}

void apply_merge_into(Batch& b, const MemoryOp& op, ObjectId id, const std::string& where) {
  const ObjectId into = b.resolve(op.into_id);
  if (into == id) throw UpdateRejected(where + ": cannot merge an object into itself");
  if (!b.exists(into)) {
    throw UpdateRejected(where + ": merge target " + std::to_string(op.into_id) +
                         " does not exist");
  }
  b.removed.insert(id);
  b.survivor_of[id] = into;
}

void apply_set_relations(const Batch& b, ObjectEntry& target, const MemoryOp& op, ObjectId id,
                         const std::string& where) {
  std::vector<RelatedObject> rel;
  for (const RelatedObject& r : op.relations) {
    const ObjectId other = b.resolve(r.other_id);
    if (other == id) throw UpdateRejected(where + ": an object cannot relate to itself");
    if (!b.exists(other)) {
      throw UpdateRejected(where + ": related object " + std::to_string(r.other_id) +
                           " does not exist");
    }
    rel.push_back({r.relation, other});
  }
  std::sort(rel.begin(), rel.end());
  rel.erase(std::unique(rel.begin(), rel.end()), rel.end());
  target.related = std::move(rel);
}

// An entry of the action buffer: it names existing objects only (no placeholder: only reid
// creates), once each, and its text is bounded. It changes no entry, so no revision moves.
void apply_record_action(Batch& b, const MemoryOp& op, const std::string& where) {
  const ActionRecord& a = op.action;
  if (a.object_ids.empty()) throw UpdateRejected(where + ": action.object_ids is empty");
  if (a.object_ids.size() > kMaxActionObjects) {
    throw UpdateRejected(where + ": action.object_ids has " + std::to_string(a.object_ids.size()) +
                         " ids (at most " + std::to_string(kMaxActionObjects) + ")");
  }
  std::set<ObjectId> seen;
  for (ObjectId id : a.object_ids) {
    if (!b.exists(id)) {
      throw UpdateRejected(where + ": action.object_ids names object " + std::to_string(id) +
                           ", which does not exist");
    }
    if (!seen.insert(id).second) {
      throw UpdateRejected(where + ": action.object_ids names object " + std::to_string(id) +
                           " twice");
    }
  }
  if (a.verb.empty() || a.verb.size() > kMaxActionVerb) {
    throw UpdateRejected(where + ": action.verb must have 1 to " + std::to_string(kMaxActionVerb) +
                         " bytes");
  }
  if (a.narration.size() > kMaxActionText) {
    throw UpdateRejected(where + ": action.narration has " + std::to_string(a.narration.size()) +
                         " bytes (at most " + std::to_string(kMaxActionText) + ")");
  }
  if (a.stamp < 0) throw UpdateRejected(where + ": action.stamp is negative");
  if (a.frame < -1) throw UpdateRejected(where + ": action.frame is below -1");
  if (a.state_by == ActionSource::kAgent) {
    throw UpdateRejected(where + ": action.state_by must be rules or vlm");
  }
  b.actions.push_back(a);
}

// Op `i` of the batch: the role check, then the op on the working copies.
void apply_op(Batch& b, Role role, const MemoryOp& op, std::size_t i) {
  const std::string where = b.who + " op " + std::to_string(i) + " (" +
                            std::string(to_string(op.kind)) + " " + std::to_string(op.object_id) +
                            ")";
  if (owner_of(op.kind) != role) {
    throw UpdateRejected(where + ": the field belongs to role " +
                         std::string(to_string(owner_of(op.kind))));
  }
  if (op.kind == OpKind::kCreate) {
    apply_create(b, op, where);
    return;
  }
  if (op.kind == OpKind::kRecordAction) {
    apply_record_action(b, op, where);
    return;
  }
  const ObjectId id = b.resolve(op.object_id);
  ObjectEntry* target = b.live(id);
  if (target == nullptr) {
    throw UpdateRejected(where + ": no such object (removed or never created)");
  }
  const bool reid_op = owner_of(op.kind) == Role::kReid;
  if (reid_op) check_revision(b, op, id, where);
  if (reid_op) b.reid_touched.insert(id);
  switch (op.kind) {
    case OpKind::kUpdate:
      apply_update(*target, op, where);
      break;
    case OpKind::kSetDynamic:
      target->dynamic = op.dynamic;
      break;
    case OpKind::kMergeInto:
      apply_merge_into(b, op, id, where);
      break;
    case OpKind::kRemove:
      b.removed.insert(id);
      break;
    case OpKind::kSetRelations:
      apply_set_relations(b, *target, op, id, where);
      break;
    case OpKind::kSetState:
      target->state = op.state;
      break;
    case OpKind::kCreate:
    case OpKind::kRecordAction:
      break;
  }
}

// Chains of merges (a -> b, b -> c) end at a live survivor.
void resolve_merge_chains(Batch& b) {
  for (auto& [from, to] : b.survivor_of) {
    for (int hops = 0; b.removed.count(to) && b.survivor_of.count(to) && hops < 1000; ++hops) {
      to = b.survivor_of[to];
    }
    if (b.removed.count(to)) to = -1;
  }
}

// Nothing may keep pointing at a removed object.
void drop_relations_to_removed(Batch& b,
                               const std::map<ObjectId, std::set<ObjectId>>& referenced_by) {
  if (b.removed.empty()) return;
  std::set<ObjectId> holders;
  for (ObjectId r : b.removed) {
    const auto by = referenced_by.find(r);
    if (by != referenced_by.end()) holders.insert(by->second.begin(), by->second.end());
  }
  for (auto& [id, e] : b.work) holders.insert(id);
  auto gone = [&](const RelatedObject& ro) { return b.removed.count(ro.other_id) != 0; };
  for (ObjectId h : holders) {
    if (!b.exists(h)) continue;
    const auto w = b.work.find(h);
    const ObjectEntry& current = w != b.work.end() ? w->second : b.entries.at(h);
    if (!std::any_of(current.related.begin(), current.related.end(), gone)) continue;
    ObjectEntry* e = b.live(h);
    e->related.erase(std::remove_if(e->related.begin(), e->related.end(), gone), e->related.end());
  }
}

// The final entries (revisions bumped), removals, merges and assigned ids of the batch.
void collect_results(Batch& b, PreparedUpdate& out) {
  for (auto& [id, e] : b.work) {
    if (b.removed.count(id)) continue;
    const auto existing = b.entries.find(id);
    e.revision = (existing == b.entries.end() ? 0 : existing->second.revision) + 1;
    if (b.reid_touched.count(id)) e.reid_revision = e.revision;
    out.upserts.push_back(std::move(e));
  }
  for (ObjectId r : b.removed) {
    if (b.entries.count(r)) out.removals.push_back(r);  // created and removed in one batch: gone
    const auto s = b.survivor_of.find(r);
    if (s != b.survivor_of.end() && s->second >= 0 && b.entries.count(r)) {
      out.merged_into.emplace_back(r, s->second);
    }
  }
  for (const auto& [ph, id] : b.placeholder) out.assigned.emplace_back(ph, id);
  std::sort(out.assigned.begin(), out.assigned.end(),
            [](const auto& x, const auto& y) { return x.second < y.second; });
}

// The batch's frame record with placeholders resolved and removed ids re-pointed at their
// survivors.
FrameRecord frame_record(const Batch& b, const FrameRecord& record) {
  const std::string& who = b.who;
  FrameRecord f = record;
  if (!f.pose.t.allFinite() || !f.pose.R.allFinite()) {
    throw InputError(who + ": frame record pose is not finite");
  }
  check_feature(f.ctx_feat, who + ": frame ctx_feat");
  std::vector<ObjectId> visible;
  for (ObjectId v : f.visible_ids) {
    ObjectId id = b.resolve(v);
    if (id < 0) {
      throw UpdateRejected(who + ": frame lists unknown placeholder " + std::to_string(v));
    }
    if (b.removed.count(id)) {
      const auto s = b.survivor_of.find(id);
      if (s == b.survivor_of.end() || s->second < 0) continue;
      id = s->second;
    }
    if (!b.work.count(id) && !b.entries.count(id)) {
      throw UpdateRejected(who + ": frame lists unknown object " + std::to_string(id));
    }
    visible.push_back(id);
  }
  std::sort(visible.begin(), visible.end());
  visible.erase(std::unique(visible.begin(), visible.end()), visible.end());
  f.visible_ids = std::move(visible);
  std::vector<FrameObservation> seen;
  for (FrameObservation o : f.observations) {
    ObjectId id = b.resolve(o.object_id);
    if (id < 0) {
      throw UpdateRejected(who + ": frame observation names unknown placeholder " +
                           std::to_string(o.object_id));
    }
    if (b.removed.count(id)) {
      const auto s = b.survivor_of.find(id);
      if (s == b.survivor_of.end() || s->second < 0) continue;
      id = s->second;
    }
    if (!b.work.count(id) && !b.entries.count(id)) {
      throw UpdateRejected(who + ": frame observation names unknown object " + std::to_string(id));
    }
    seen.push_back({o.detection, id});
  }
  std::sort(seen.begin(), seen.end(),
            [](const auto& x, const auto& y) { return x.detection < y.detection; });
  for (std::size_t k = 1; k < seen.size(); ++k) {
    if (seen[k].detection == seen[k - 1].detection) {
      throw UpdateRejected(who + ": detection " + std::to_string(seen[k].detection) +
                           " is observed twice");
    }
  }
  f.observations = std::move(seen);
  return f;
}

}  // namespace

PreparedUpdate Memory::prepare(const MemoryUpdate& update) const {
  PreparedUpdate out;
  out.update_id = update.update_id;
  out.role = update.role;
  if (update.update_id.empty()) throw UpdateRejected("update has an empty update_id");
  if (applied_.count(update.update_id)) {
    out.duplicate = true;
    out.new_version = version_;
    out.next_id = next_id_;
    return out;
  }
  if (const std::string* r = rejected_.find(update.update_id)) {
    throw UpdateRejected("update '" + update.update_id + "' was refused before: " + *r);
  }
  Batch b(entries_,
          "update '" + update.update_id + "' (" + std::string(to_string(update.role)) + ")",
          next_id_);
  check_frame_header(update, b.who, frame_ids_);
  for (std::size_t i = 0; i < update.ops.size(); ++i) apply_op(b, update.role, update.ops[i], i);
  resolve_merge_chains(b);
  drop_relations_to_removed(b, referenced_by_);
  collect_results(b, out);
  out.actions = std::move(b.actions);
  if (update.frame) out.frame = frame_record(b, *update.frame);
  // Nothing to change: the batch only records its id (a resend is then a duplicate).
  const bool record_only = update.ops.empty() && !update.frame;
  out.new_version = record_only ? version_ : version_ + 1;
  out.next_id = b.next;
  const FrameId at_frame = out.frame ? std::max(out.frame->frame_id, clock_frame_) : clock_frame_;
  const StampNs at_stamp = out.frame ? std::max(out.frame->stamp, clock_stamp_) : clock_stamp_;
  for (ObjectId r : out.removals) {
    std::string as = "removed";
    for (const auto& [gone, into] : out.merged_into) {
      if (gone == r) as = "merged into " + std::to_string(into);
    }
    for (HistoryEvent& e : history_.changes(find(r), nullptr, at_frame, at_stamp, as)) {
      out.history.push_back(std::move(e));
    }
  }
  for (const ObjectEntry& e : out.upserts) {
    for (HistoryEvent& h : history_.changes(find(e.id), &e, at_frame, at_stamp)) {
      out.history.push_back(std::move(h));
    }
  }
  return out;
}

ApplyResult Memory::commit(const PreparedUpdate& p) {
  ApplyResult r;
  r.duplicate = p.duplicate;
  r.version = p.duplicate ? version_ : p.new_version;
  if (p.duplicate) return r;
  for (ObjectId id : p.removals) {
    erase_entry(id);
    r.removed.push_back(id);
  }
  for (const ObjectEntry& e : p.upserts) {
    set_entry(e);
    r.changed.push_back(e.id);
  }
  if (!p.removals.empty()) {
    std::map<ObjectId, ObjectId> survivor(p.merged_into.begin(), p.merged_into.end());
    std::set<ObjectId> gone(p.removals.begin(), p.removals.end());
    for (FrameRecord& f : frames_) {
      bool touched = false;
      for (ObjectId& v : f.visible_ids) {
        if (!gone.count(v)) continue;
        const auto s = survivor.find(v);
        v = s == survivor.end() ? -1 : s->second;
        touched = true;
      }
      for (FrameObservation& o : f.observations) {
        if (!gone.count(o.object_id)) continue;
        const auto s = survivor.find(o.object_id);
        o.object_id = s == survivor.end() ? -1 : s->second;
        touched = true;
      }
      if (!touched) continue;
      f.observations.erase(
          std::remove_if(f.observations.begin(), f.observations.end(),
                         [](const FrameObservation& o) { return o.object_id < 0; }),
          f.observations.end());
      auto& ids = f.visible_ids;
      ids.erase(std::remove(ids.begin(), ids.end(), ObjectId(-1)), ids.end());
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    }
  }
  if (p.frame) {
    frames_.push_back(*p.frame);
    frames_.back().keyframe.reset();  // on disk only (the store's keyframes table)
    frame_ids_.insert(p.frame->frame_id);
    clock_frame_ = std::max(clock_frame_, p.frame->frame_id);
    clock_stamp_ = std::max(clock_stamp_, p.frame->stamp);
  }
  for (const HistoryEvent& h : p.history) history_.add(h);
  actions_.insert(actions_.end(), p.actions.begin(), p.actions.end());
  applied_.insert(p.update_id);
  version_ = p.new_version;
  next_id_ = p.next_id;
  r.assigned = p.assigned;
  return r;
}

void Memory::erase_entry(ObjectId id) {
  const auto it = entries_.find(id);
  if (it == entries_.end()) return;
  for (const RelatedObject& ro : it->second.related) {
    auto by = referenced_by_.find(ro.other_id);
    if (by == referenced_by_.end()) continue;
    by->second.erase(id);
    if (by->second.empty()) referenced_by_.erase(by);
  }
  entries_.erase(it);
  dynamic_.erase(id);
  tentative_.erase(id);
  held_.erase(id);
  index_.erase(id);
}

void Memory::set_entry(ObjectEntry e) {
  const auto old = entries_.find(e.id);
  const bool moved = old == entries_.end() || !(old->second.box == e.box);
  if (old != entries_.end() && old->second.related != e.related) {
    for (const RelatedObject& ro : old->second.related) {
      auto by = referenced_by_.find(ro.other_id);
      if (by != referenced_by_.end()) {
        by->second.erase(e.id);
        if (by->second.empty()) referenced_by_.erase(by);
      }
    }
    for (const RelatedObject& ro : e.related) referenced_by_[ro.other_id].insert(e.id);
  } else if (old == entries_.end()) {
    for (const RelatedObject& ro : e.related) referenced_by_[ro.other_id].insert(e.id);
  }
  if (moved) index_.update(e.id, e.box);
  if (e.dynamic) {
    dynamic_.insert(e.id);
  } else {
    dynamic_.erase(e.id);
  }
  if (e.status == TrackStatus::kTentative) {
    tentative_.insert(e.id);
  } else {
    tentative_.erase(e.id);
  }
  if (e.state == ObjectState::kInHand || e.carried) {
    held_.insert(e.id);
  } else {
    held_.erase(e.id);
  }
  const ObjectId id = e.id;
  entries_[id] = std::move(e);
}

void Memory::replicate(const ObjectEntry& entry, std::uint64_t version) {
  next_id_ = std::max(next_id_, entry.id + 1);
  version_ = std::max(version_, version);
  set_entry(entry);
}

void Memory::replicate_removal(ObjectId id, std::uint64_t version) {
  version_ = std::max(version_, version);
  erase_entry(id);
}

void Memory::load(MemorySnapshot s) {
  entries_.clear();
  dynamic_.clear();
  tentative_.clear();
  held_.clear();
  history_.clear();
  for (const HistoryEvent& h : s.history) history_.add(h);
  actions_ = std::move(s.actions);
  clock_frame_ = -1;
  clock_stamp_ = 0;
  for (const FrameRecord& f : s.frames) {
    clock_frame_ = std::max(clock_frame_, f.frame_id);
    clock_stamp_ = std::max(clock_stamp_, f.stamp);
  }
  index_.clear();
  referenced_by_.clear();
  next_id_ = 0;
  for (ObjectEntry& e : s.entries) {
    next_id_ = std::max(next_id_, e.id + 1);
    set_entry(std::move(e));
  }
  frames_ = std::move(s.frames);
  frame_ids_.clear();
  for (const FrameRecord& f : frames_) frame_ids_.insert(f.frame_id);
  applied_ = std::set<std::string>(s.applied_update_ids.begin(), s.applied_update_ids.end());
  rejected_.clear();
  for (const auto& [id, reason] : s.refused_updates) remember_rejection(id, reason);
  version_ = s.version;
  next_id_ = std::max(next_id_, s.next_id);
}

MemorySnapshot Memory::snapshot() const {
  MemorySnapshot s;
  for (const auto& [id, e] : entries_) s.entries.push_back(e);
  s.frames = frames_;
  s.version = version_;
  s.next_id = next_id_;
  s.applied_update_ids.assign(applied_.begin(), applied_.end());
  s.history = history_.events();
  s.actions = actions_;
  rejected_.for_each([&](const std::string& id, const std::string& reason) {
    s.refused_updates.emplace_back(id, reason);
  });
  return s;
}

}  // namespace pom
