#include "view_model.hpp"

#include <set>
#include <sstream>

#include "pom/io/memory_json.hpp"
#include "pom/memory/errors.hpp"

namespace pom::view {
namespace {

using nlohmann::json;

json camera_json(const Intrinsics& k) {
  return {{"fx", k.fx}, {"fy", k.fy},       {"cx", k.cx},
          {"cy", k.cy}, {"width", k.width}, {"height", k.height}};
}

//! "on 3, in 5" (history_value of kRelations) as [{"relation": "on", "id": 3}, ...].
json relations_json(const std::string& value) {
  json out = json::array();
  std::istringstream in(value);
  std::string relation;
  ObjectId other = -1;
  while (in >> relation >> other) {
    out.push_back({{"relation", relation}, {"id", other}});
    if (in.peek() == ',') in.get();
  }
  return out;
}

//! A presence that means the object is gone for good ("removed", "merged into N").
bool gone(const std::string& presence) {
  return presence == "removed" || presence.rfind("merged into", 0) == 0;
}

//! `e` without its feature vectors (the view shows their model names only): an entry of 10,000
//! then costs the view a few hundred bytes, not kilobytes.
ObjectEntry lean(const ObjectEntry& e) {
  ObjectEntry out = e;
  for (Feature* f : {&out.obj_feat, &out.dino_feat, &out.ctx_feat}) {
    f->values.clear();
    f->values.shrink_to_fit();
  }
  return out;
}

}  // namespace

ViewModel::ViewModel(ViewModelConfig config) : config_(config) {}

void ViewModel::push_locked(const std::string& name, const json& data) {
  events_.push_back({++seq_, name, data.dump()});
  while (events_.size() > config_.max_events) events_.pop_front();
  changed_.notify_all();
}

void ViewModel::record_history_locked(const ObjectEntry* before, const ObjectEntry* after) {
  for (const HistoryEvent& e : history_.changes(before, after, clock_frame_, clock_stamp_)) {
    history_.add(e);
  }
}

void ViewModel::upsert(const ObjectEntry& entry, std::uint64_t version, std::int64_t published_ns) {
  std::lock_guard<std::mutex> lock(mu_);
  // The latest the memory knows of: a reid change carries the frame it was seen in.
  if (entry.last_seen_stamp > clock_stamp_) {
    clock_stamp_ = entry.last_seen_stamp;
    clock_frame_ = entry.last_seen_frame;
  }
  const auto it = last_known_.find(entry.id);
  record_history_locked(it == last_known_.end() ? nullptr : &it->second, &entry);
  const ObjectEntry kept = lean(entry);
  last_known_[entry.id] = kept;
  entries_[entry.id] = kept;
  published_ns_[entry.id] = published_ns;
  categories_[entry.id] = entry.category;
  version_ = std::max(version_, version);
  json j = entry_to_json(entry);
  j["published_ns"] = published_ns;
  pending_upserts_.push_back(std::move(j));
}

void ViewModel::remove(ObjectId id, std::uint64_t version, std::int64_t published_ns) {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = last_known_.find(id);
  if (it != last_known_.end()) {
    record_history_locked(&it->second, nullptr);
    last_known_.erase(it);
  }
  entries_.erase(id);
  published_ns_.erase(id);
  version_ = std::max(version_, version);
  pending_removals_.push_back({{"id", id}, {"published_ns", published_ns}});
}

json ViewModel::pose_json(const FrameRecord& r) const {
  const Eigen::Matrix3d& R = r.pose.R;
  return {{"frame", r.frame_id},
          {"stamp", r.stamp},
          {"t", {r.pose.t.x(), r.pose.t.y(), r.pose.t.z()}},
          {"R", {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)}}};
}

void ViewModel::add_frame(const FrameRecord& record) {
  std::lock_guard<std::mutex> lock(mu_);
  if (record.stamp > clock_stamp_) {
    clock_stamp_ = record.stamp;
    clock_frame_ = record.frame_id;
  }
  FrameRecord pose;
  pose.frame_id = record.frame_id;
  pose.stamp = record.stamp;
  pose.pose = record.pose;
  trajectory_.push_back(pose);
  while (trajectory_.size() > config_.max_trajectory) trajectory_.pop_front();
  push_locked("frame", pose_json(pose));
  if (record.keyframe) set_keyframe_locked(record);
}

void ViewModel::set_keyframe(const FrameRecord& record) {
  std::lock_guard<std::mutex> lock(mu_);
  if (record.keyframe) set_keyframe_locked(record);
}

void ViewModel::set_keyframe_locked(const FrameRecord& record) {
  keyframe_jpeg_ = record.keyframe->jpeg;
  FrameRecord pose;
  pose.frame_id = record.frame_id;
  pose.stamp = record.stamp;
  pose.pose = record.pose;
  pose.keyframe = std::make_shared<Keyframe>(Keyframe{"", record.keyframe->intrinsics});
  last_keyframe_ = pose;
  json k = pose_json(pose);
  k["camera"] = camera_json(record.keyframe->intrinsics);
  push_locked("keyframe", k);
}

void ViewModel::load_history(const MemorySnapshot& snapshot) {
  std::lock_guard<std::mutex> lock(mu_);
  for (const HistoryEvent& e : snapshot.history) {
    history_.add(e);
    if (e.stamp > clock_stamp_) {
      clock_stamp_ = e.stamp;
      clock_frame_ = e.frame;
    }
  }
  for (const ObjectEntry& e : snapshot.entries) categories_[e.id] = e.category;
  for (const FrameRecord& f : snapshot.frames) {
    FrameRecord pose;
    pose.frame_id = f.frame_id;
    pose.stamp = f.stamp;
    pose.pose = f.pose;
    trajectory_.push_back(pose);
    if (f.stamp > clock_stamp_) {
      clock_stamp_ = f.stamp;
      clock_frame_ = f.frame_id;
    }
  }
  while (trajectory_.size() > config_.max_trajectory) trajectory_.pop_front();
  // The entries as the store has them are what the bus's first samples are compared with, so
  // that an unchanged object records no change point twice.
  for (const ObjectEntry& e : snapshot.entries) last_known_.emplace(e.id, lean(e));
}

void ViewModel::set_owner(bool alive, const std::string& who, bool changed) {
  std::lock_guard<std::mutex> lock(mu_);
  if (changed) {
    // Another owner: its own entries follow (transient-local); nothing of the previous one is
    // kept on the page, so nothing is drawn twice.
    entries_.clear();
    published_ns_.clear();
    pending_upserts_ = json::array();
    pending_removals_ = json::array();
    push_locked("reset", {{"reason", "owner changed"}});
  }
  if (alive == owner_alive_ && who == owner_ && !changed) return;
  owner_alive_ = alive;
  owner_ = who;
  push_locked("owner", owner_json_locked());
}

json ViewModel::owner_json_locked() const { return {{"alive", owner_alive_}, {"who", owner_}}; }

void ViewModel::flush() {
  std::lock_guard<std::mutex> lock(mu_);
  if (pending_upserts_.empty() && pending_removals_.empty()) return;
  push_locked("objects", {{"version", version_},
                          {"count", entries_.size()},
                          {"upserts", std::move(pending_upserts_)},
                          {"removed", std::move(pending_removals_)}});
  pending_upserts_ = json::array();
  pending_removals_ = json::array();
}

void ViewModel::close() {
  std::lock_guard<std::mutex> lock(mu_);
  closed_ = true;
  changed_.notify_all();
}

bool ViewModel::closed() const {
  std::lock_guard<std::mutex> lock(mu_);
  return closed_;
}

json ViewModel::snapshot(std::uint64_t* seq) const {
  std::lock_guard<std::mutex> lock(mu_);
  json objects = json::array();
  for (const auto& [id, e] : entries_) {
    json j = entry_to_json(e);
    j["published_ns"] = published_ns_.at(id);
    objects.push_back(std::move(j));
  }
  // Changes not flushed yet are in the snapshot already (entries_); the page applies the next
  // "objects" event again, which changes nothing.
  json trajectory = json::array();
  for (const FrameRecord& r : trajectory_) trajectory.push_back(pose_json(r));
  json keyframe = nullptr;
  if (last_keyframe_) {
    keyframe = pose_json(*last_keyframe_);
    keyframe["camera"] = camera_json(last_keyframe_->keyframe->intrinsics);
  }
  StampNs first = 0, last = clock_stamp_;
  for (const HistoryEvent& e : history_.events()) {
    if (e.stamp > 0 && (first == 0 || e.stamp < first)) first = e.stamp;
  }
  if (!trajectory_.empty() && (first == 0 || trajectory_.front().stamp < first)) {
    first = trajectory_.front().stamp;
  }
  if (seq) *seq = seq_;
  return {{"version", version_},
          {"count", entries_.size()},
          {"owner", owner_json_locked()},
          {"objects", std::move(objects)},
          {"trajectory", std::move(trajectory)},
          {"keyframe", std::move(keyframe)},
          {"timeline", {{"first", first}, {"last", last}, {"events", history_.events().size()}}}};
}

bool ViewModel::events_after(std::uint64_t after, std::vector<ViewEvent>& out,
                             std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mu_);
  changed_.wait_for(lock, timeout, [&] { return closed_ || seq_ > after; });
  if (closed_) return false;
  if (seq_ > after && (events_.empty() || events_.front().seq > after + 1)) return false;
  for (const ViewEvent& e : events_) {
    if (e.seq > after) out.push_back(e);
  }
  return true;
}

std::optional<std::pair<FrameId, std::string>> ViewModel::keyframe() const {
  std::lock_guard<std::mutex> lock(mu_);
  if (!last_keyframe_) return std::nullopt;
  return std::make_pair(last_keyframe_->frame_id, keyframe_jpeg_);
}

json ViewModel::at(StampNs stamp) const {
  std::lock_guard<std::mutex> lock(mu_);
  std::set<ObjectId> ids;
  for (const HistoryEvent& e : history_.events()) ids.insert(e.object_id);
  json objects = json::array();
  for (ObjectId id : ids) {
    const auto presence = history_.value_at(id, HistoryField::kPresence, stamp);
    const auto box = history_.value_at(id, HistoryField::kBox, stamp);
    if (!presence || !box || gone(*presence)) continue;
    Aabb b;
    try {
      b = box_from_history_value(*box);
    } catch (const InputError&) {
      continue;  // a store's row the store's own checks let through: not drawn
    }
    const auto category = categories_.find(id);
    const auto state = history_.value_at(id, HistoryField::kState, stamp);
    const auto relations = history_.value_at(id, HistoryField::kRelations, stamp);
    const auto dynamic = history_.value_at(id, HistoryField::kDynamic, stamp);
    objects.push_back({{"id", id},
                       {"category", category == categories_.end() ? "?" : category->second},
                       {"state", state.value_or("normal")},
                       {"min", {b.min.x(), b.min.y(), b.min.z()}},
                       {"max", {b.max.x(), b.max.y(), b.max.z()}},
                       {"relations", relations_json(relations.value_or(""))},
                       {"dynamic", dynamic.value_or("false") == "true"},
                       {"status", *presence}});
  }
  json trajectory = json::array();
  for (const FrameRecord& r : trajectory_) {
    if (r.stamp <= stamp) trajectory.push_back(pose_json(r));
  }
  return {{"stamp", stamp},
          {"count", objects.size()},
          {"objects", std::move(objects)},
          {"trajectory", std::move(trajectory)}};
}

std::size_t ViewModel::object_count() const {
  std::lock_guard<std::mutex> lock(mu_);
  return entries_.size();
}

json ViewModel::owner() const {
  std::lock_guard<std::mutex> lock(mu_);
  return owner_json_locked();
}

std::uint64_t ViewModel::memory_version() const {
  std::lock_guard<std::mutex> lock(mu_);
  return version_;
}

}  // namespace pom::view
