#include "pom/memory/merge.hpp"

#include <algorithm>

#include "pom/memory/errors.hpp"

namespace pom {

void MergeConfig::validate() const {
  if (averaging != "window" && averaging != "fixed") {
    throw InputError("merge.averaging must be 'window' or 'fixed', got '" + averaging + "'");
  }
  if (static_window < 1) throw InputError("merge.static_window must be >= 1");
  if (dynamic_window < 1) throw InputError("merge.dynamic_window must be >= 1");
  if (!(static_rate > 0 && static_rate <= 1))
    throw InputError("merge.static_rate must be in (0, 1]");
  if (!(dynamic_rate > 0 && dynamic_rate <= 1)) {
    throw InputError("merge.dynamic_rate must be in (0, 1]");
  }
}

ObjectEntry entry_from_observation(const Observation& obs, FrameId frame, StampNs stamp) {
  ObjectEntry e;
  e.category = obs.category;
  e.category_votes[obs.category] = 1;
  e.box = obs.box;
  e.obj_feat = obs.obj_feat;
  e.dino_feat = obs.dino_feat;
  e.ctx_feat = obs.ctx_feat;
  e.observation_count = 1;
  e.box_observation_count = 1;
  e.first_seen_frame = e.last_seen_frame = frame;
  e.first_seen_stamp = e.last_seen_stamp = stamp;
  return e;
}

namespace {

double rate(const MergeConfig& c, MergeKind kind, std::uint32_t count) {
  if (c.averaging == "fixed") return kind == MergeKind::kStatic ? c.static_rate : c.dynamic_rate;
  const int window = kind == MergeKind::kStatic ? c.static_window : c.dynamic_window;
  return 1.0 / double(std::min<std::uint32_t>(count + 1, std::uint32_t(window)));
}

void blend_box(Aabb& box, const Aabb& obs, double r) {
  box.min = (1 - r) * box.min + r * obs.min;
  box.max = (1 - r) * box.max + r * obs.max;
}

//! blend_box, except on the faces the observation did not bound: there the object reaches at
//! least as far as the observation says, and nothing says where it ends, so the box is widened
//! to the observation's face and never pulled in.
void blend_box(Aabb& box, const Aabb& obs, double r, BoxFaces unseen) {
  const Aabb before = box;
  blend_box(box, obs, r);
  for (int a = 0; a < 3; ++a) {
    if (unseen & face_bit(a, false)) box.min[a] = std::min(before.min[a], obs.min[a]);
    if (unseen & face_bit(a, true)) box.max[a] = std::max(before.max[a], obs.max[a]);
  }
}

}  // namespace

void merge_observation(ObjectEntry& e, const Observation& obs, MergeKind kind, const MergeConfig& c,
                       FrameId frame, StampNs stamp) {
  const double r_feat = rate(c, kind, e.observation_count);
  if (kind == MergeKind::kDynamic && c.reset_box_on_move) {
    e.box = obs.box;
    e.box_observation_count = 1;
  } else {
    blend_box(e.box, obs.box, rate(c, kind, e.box_observation_count), obs.unseen_faces);
    ++e.box_observation_count;
  }
  blend_into(e.obj_feat, obs.obj_feat, r_feat);
  blend_into(e.dino_feat, obs.dino_feat, r_feat);
  blend_into(e.ctx_feat, obs.ctx_feat, r_feat);
  ++e.category_votes[obs.category];
  // Majority, not the last observation (the authors' implementation overwrites).
  e.update_category();
  ++e.observation_count;
  if (kind == MergeKind::kDynamic) e.dynamic = false;
  e.last_seen_frame = std::max(e.last_seen_frame, frame);
  e.last_seen_stamp = std::max(e.last_seen_stamp, stamp);
}

void merge_duplicate(ObjectEntry& s, const ObjectEntry& d, const MergeConfig& c) {
  const auto cap = [&](std::uint32_t n) {
    return double(std::clamp<std::uint32_t>(n, 1, std::uint32_t(std::max(1, c.static_window))));
  };
  const double wb =
      cap(d.box_observation_count) / (cap(s.box_observation_count) + cap(d.box_observation_count));
  const double wf =
      cap(d.observation_count) / (cap(s.observation_count) + cap(d.observation_count));
  blend_box(s.box, d.box, wb);
  blend_into(s.obj_feat, d.obj_feat, wf);
  blend_into(s.dino_feat, d.dino_feat, wf);
  blend_into(s.ctx_feat, d.ctx_feat, wf);
  for (const auto& [name, votes] : d.category_votes) s.category_votes[name] += votes;
  s.update_category();
  s.observation_count += d.observation_count;
  s.box_observation_count += d.box_observation_count;
  if (d.first_seen_frame >= 0 &&
      (s.first_seen_frame < 0 || d.first_seen_frame < s.first_seen_frame)) {
    s.first_seen_frame = d.first_seen_frame;
    s.first_seen_stamp = d.first_seen_stamp;
  }
  if (d.last_seen_frame > s.last_seen_frame) {
    s.last_seen_frame = d.last_seen_frame;
    s.last_seen_stamp = d.last_seen_stamp;
  }
}

void absorb_moved_copy(ObjectEntry& moved, const ObjectEntry& copy, const MergeConfig& c) {
  const double r = rate(c, MergeKind::kDynamic, moved.observation_count);
  if (c.reset_box_on_move) {
    moved.box = copy.box;
    moved.box_observation_count = copy.box_observation_count;
  } else {
    blend_box(moved.box, copy.box, r);
    moved.box_observation_count += copy.box_observation_count;
  }
  blend_into(moved.obj_feat, copy.obj_feat, r);
  blend_into(moved.dino_feat, copy.dino_feat, r);
  blend_into(moved.ctx_feat, copy.ctx_feat, r);
  for (const auto& [name, votes] : copy.category_votes) moved.category_votes[name] += votes;
  moved.update_category();
  moved.observation_count += copy.observation_count;
  if (copy.last_seen_frame > moved.last_seen_frame) {
    moved.last_seen_frame = copy.last_seen_frame;
    moved.last_seen_stamp = copy.last_seen_stamp;
  }
  moved.dynamic = false;
}

}  // namespace pom
