#include "store_codec.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <string_view>

#include "pom/memory/errors.hpp"
#include "pom/memory/memory_update.hpp"
#include "statement_cache.hpp"
#include "store_row.hpp"

namespace pom {
namespace store {

void encode_floats(const std::vector<float>& v, std::vector<unsigned char>& out) {
  out.resize(v.size() * 4);
  for (std::size_t i = 0; i < v.size(); ++i) {
    std::uint32_t u;
    std::memcpy(&u, &v[i], 4);
    out[4 * i + 0] = static_cast<unsigned char>(u);
    out[4 * i + 1] = static_cast<unsigned char>(u >> 8);
    out[4 * i + 2] = static_cast<unsigned char>(u >> 16);
    out[4 * i + 3] = static_cast<unsigned char>(u >> 24);
  }
}

std::vector<float> decode_floats(const void* data, int bytes, std::int64_t dim,
                                 const std::string& where) {
  if (bytes < 0 || dim < 0 || static_cast<std::int64_t>(bytes) != 4 * dim) {
    throw StoreError(where + ": blob of " + std::to_string(bytes) + " bytes does not hold " +
                     std::to_string(dim) + " float32 values");
  }
  std::vector<float> v(static_cast<std::size_t>(dim));
  const auto* b = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::uint32_t u = std::uint32_t(b[4 * i]) | (std::uint32_t(b[4 * i + 1]) << 8) |
                            (std::uint32_t(b[4 * i + 2]) << 16) |
                            (std::uint32_t(b[4 * i + 3]) << 24);
    std::memcpy(&v[i], &u, 4);
  }
  return v;
}

std::string column_string(sqlite3_stmt* s, int i) {
  const auto* t = reinterpret_cast<const char*>(sqlite3_column_text(s, i));
  return t ? std::string(t, static_cast<std::size_t>(sqlite3_column_bytes(s, i))) : std::string();
}

// The shortest of %.15g / %.17g that reads back as the same double (SQLite's own text has 15
// digits and loses the last bits).
std::string real_text(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  if (std::strtod(buf, nullptr) != v) std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

const char* const kObjectSelectSql =
    "SELECT object_id, category, volume FROM Objects ORDER BY object_id";

ObjectEntry read_object_row(Row& r) {
  ObjectEntry e;
  e.id = r.integer(0);
  r.name("object " + std::to_string(e.id));
  e.category = r.name_text(1, kMaxCategoryBytes);
  if (r.real(2) < 0) r.fail(2, "a volume is not negative");
  return e;
}

const char* const kDetailsSelectSql =
    "SELECT object_id, state, dynamic, revision, observation_count, box_observation_count, "
    "first_seen_frame, last_seen_frame, first_seen_stamp_ns, last_seen_stamp_ns, "
    "min_x, min_y, min_z, max_x, max_y, max_z, reid_revision, status, carried, "
    "camera_x, camera_y, camera_z, absent_evidence, camera_vx, camera_vy, camera_vz "
    "FROM object_details ORDER BY object_id";

void read_details_row(Row& r, ObjectEntry& e, std::uint64_t memory_version) {
  constexpr std::int64_t kCountMax = std::numeric_limits<std::uint32_t>::max();
  constexpr std::int64_t kInt64Max = std::numeric_limits<std::int64_t>::max();
  e.state = r.parsed(1, [](const std::string& t) { return object_state_from_string(t); });
  e.dynamic = r.flag(2);
  e.revision = static_cast<std::uint64_t>(r.integer(3, 0, kInt64Max));
  if (e.revision > memory_version) {
    r.fail(3, std::to_string(e.revision) + " is above meta.memory_version " +
                  std::to_string(memory_version) +
                  " (every change of an object is a new memory version)");
  }
  e.observation_count = static_cast<std::uint32_t>(r.integer(4, 0, kCountMax));
  e.box_observation_count = static_cast<std::uint32_t>(r.integer(5, 0, kCountMax));
  e.first_seen_frame = r.integer(6);
  e.last_seen_frame = r.integer(7);
  e.first_seen_stamp = r.integer(8);
  e.last_seen_stamp = r.integer(9);
  for (int k = 0; k < 3; ++k) {
    e.box.min[k] = r.real(10 + k);
    e.box.max[k] = r.real(13 + k);
    if (e.box.max[k] < e.box.min[k]) {
      r.fail(13 + k, real_text(e.box.max[k]) + " is below " +
                         sqlite3_column_name(r.stmt(), 10 + k) + " " + real_text(e.box.min[k]));
    }
  }
  e.reid_revision = static_cast<std::uint64_t>(r.integer(16, 0, kInt64Max));
  if (e.reid_revision > e.revision) {
    r.fail(16, std::to_string(e.reid_revision) + " is above the object's revision " +
                   std::to_string(e.revision));
  }
  e.status = r.parsed(17, [](const std::string& t) { return track_status_from_string(t); });
  e.carried = r.flag(18);
  for (int k = 0; k < 3; ++k) e.seen_from_camera[k] = r.real(19 + k);
  e.absent_evidence = static_cast<std::uint32_t>(r.integer(22, 0, kCountMax));
  for (int k = 0; k < 3; ++k) e.camera_velocity[k] = r.real(23 + k);
}

Feature* feature_slot(ObjectEntry& e, const std::string& slot) {
  return slot == "obj"    ? &e.obj_feat
         : slot == "dino" ? &e.dino_feat
         : slot == "ctx"  ? &e.ctx_feat
                          : nullptr;
}

const char* const kFrameSelectSql =
    "SELECT frame_id, stamp_ns, tx, ty, tz, qx, qy, qz, qw, ctx_model, "
    "ctx_dim, ctx FROM frames ORDER BY frame_id";

FrameRecord read_frame_row(Row& r) {
  FrameRecord f;
  f.frame_id = r.integer(0);
  r.name("frame " + std::to_string(f.frame_id));
  f.stamp = r.integer(1);
  f.pose.t = {r.real(2), r.real(3), r.real(4)};
  const Eigen::Quaterniond q(r.real(8), r.real(5), r.real(6), r.real(7));
  // The writer stores the quaternion of a rotation; one far from unit length is not one.
  constexpr double kUnitTolerance = 1e-3;
  if (std::abs(q.norm() - 1.0) > kUnitTolerance) {
    r.fail(8, "the quaternion (qx, qy, qz, qw) has norm " + real_text(q.norm()) +
                  ", not 1: not a rotation");
  }
  f.pose.R = q.normalized().toRotationMatrix();
  if (!r.is_null(9) || !r.is_null(10) || !r.is_null(11)) {
    f.ctx_feat.model = r.name_text(9, std::string::npos);
    f.ctx_feat.values = r.floats(11, 10);
  }
  return f;
}

const char* const kActionSelectSql =
    "SELECT stamp_ns, frame_id, verb, state, object_ids, narration, decided_by, state_by, "
    "success, rowid FROM actions ORDER BY rowid";

std::string ids_json(const std::vector<ObjectId>& ids) {
  std::string out = "[";
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (i) out += ",";
    out += std::to_string(ids[i]);
  }
  return out + "]";
}

ActionRecord read_action_row(Row& r) {
  ActionRecord a;
  r.name("rowid " + std::to_string(r.integer(9)));
  a.stamp = r.integer(0);
  a.frame = r.integer(1);
  a.verb = r.name_text(2, kMaxActionVerb);
  a.state = r.parsed(3, [](const std::string& t) { return object_state_from_string(t); });
  const std::string ids = r.text(4);
  const nlohmann::json j = nlohmann::json::parse(ids, nullptr, false);
  if (!j.is_array() || j.empty() || j.size() > kMaxActionObjects) {
    r.fail(4, "'" + ids + "' is not a JSON array of 1 to " + std::to_string(kMaxActionObjects) +
                  " object ids");
  }
  for (const nlohmann::json& v : j) {
    if (!v.is_number_integer()) r.fail(4, "'" + ids + "' holds a non-integer");
    a.object_ids.push_back(v.get<ObjectId>());
  }
  a.narration = r.text(5);
  if (a.narration.size() > kMaxActionText) {
    r.fail(5, "has " + std::to_string(a.narration.size()) + " bytes (at most " +
                  std::to_string(kMaxActionText) + ")");
  }
  a.decided_by = r.parsed(6, [](const std::string& t) { return action_source_from_string(t); });
  a.state_by = r.parsed(7, [](const std::string& t) { return action_source_from_string(t); });
  a.success = r.parsed(8, [](const std::string& t) { return action_success_from_string(t); });
  return a;
}

}  // namespace store

void ObjectStore::Statements::write_entry(const ObjectEntry& e) {
  const ObjectId id = e.id;
  sqlite3_stmt* s = upsert_object.get();
  bind(s, 1, std::int64_t{id}, "Objects", id);
  bind(s, 2, std::string_view(e.category), "Objects", id);
  bind(s, 3, e.box.volume(), "Objects", id);
  run(s, "writing Objects", id);

  s = upsert_details.get();
  const char* w = "writing object_details";
  bind(s, 1, std::int64_t{id}, w, id);
  bind(s, 2, to_string(e.state), w, id);
  bind(s, 3, std::int64_t{e.dynamic ? 1 : 0}, w, id);
  bind(s, 4, static_cast<std::int64_t>(e.revision), w, id);
  bind(s, 5, std::int64_t{e.observation_count}, w, id);
  bind(s, 6, std::int64_t{e.box_observation_count}, w, id);
  bind(s, 7, std::int64_t{e.first_seen_frame}, w, id);
  bind(s, 8, std::int64_t{e.last_seen_frame}, w, id);
  bind(s, 9, std::int64_t{e.first_seen_stamp}, w, id);
  bind(s, 10, std::int64_t{e.last_seen_stamp}, w, id);
  for (int k = 0; k < 3; ++k) {
    bind(s, 11 + k, e.box.min[k], w, id);
    bind(s, 14 + k, e.box.max[k], w, id);
  }
  bind(s, 17, static_cast<std::int64_t>(e.reid_revision), w, id);
  bind(s, 18, to_string(e.status), w, id);
  bind(s, 19, std::int64_t{e.carried ? 1 : 0}, w, id);
  for (int k = 0; k < 3; ++k) bind(s, 20 + k, e.seen_from_camera[k], w, id);
  bind(s, 23, std::int64_t{e.absent_evidence}, w, id);
  for (int k = 0; k < 3; ++k) bind(s, 24 + k, e.camera_velocity[k], w, id);
  run(s, w, id);

  bind(delete_votes.get(), 1, std::int64_t{id}, "object_category_votes", id);
  run(delete_votes.get(), "clearing object_category_votes", id);
  for (const auto& [category, votes] : e.category_votes) {
    s = insert_vote.get();
    bind(s, 1, std::int64_t{id}, "object_category_votes", id);
    bind(s, 2, std::string_view(category), "object_category_votes", id);
    bind(s, 3, std::int64_t{votes}, "object_category_votes", id);
    run(s, "writing object_category_votes", id);
  }

  bind(delete_features.get(), 1, std::int64_t{id}, "object_features", id);
  run(delete_features.get(), "clearing object_features", id);
  const Feature* feats[3] = {&e.obj_feat, &e.dino_feat, &e.ctx_feat};
  for (int k = 0; k < 3; ++k) {
    const Feature& f = *feats[k];
    if (f.model.empty() && f.values.empty()) continue;  // an unset slot has no row
    s = insert_feature.get();
    bind(s, 1, std::int64_t{id}, "object_features", id);
    bind(s, 2, std::string_view(store::kSlotNames[k]), "object_features", id);
    bind(s, 3, std::string_view(f.model), "object_features", id);
    bind(s, 4, static_cast<std::int64_t>(f.values.size()), "object_features", id);
    bind_floats(s, 5, f.values, "object_features", id);
    run(s, "writing object_features", id);
  }

  bind(delete_relations.get(), 1, std::int64_t{id}, "object_relations", id);
  run(delete_relations.get(), "clearing object_relations", id);
  for (const RelatedObject& r : e.related) {
    s = insert_relation.get();
    bind(s, 1, std::int64_t{id}, "object_relations", id);
    bind(s, 2, to_string(r.relation), "object_relations", id);
    bind(s, 3, std::int64_t{r.other_id}, "object_relations", id);
    run(s, "writing object_relations", id);
  }
}

void ObjectStore::Statements::write_frame(const FrameRecord& f) {
  sqlite3_stmt* s = insert_frame.get();
  const char* w = "writing frames";
  const Eigen::Quaterniond q(f.pose.R);
  bind(s, 1, std::int64_t{f.frame_id}, w, kNoId);
  bind(s, 2, std::int64_t{f.stamp}, w, kNoId);
  bind(s, 3, f.pose.t.x(), w, kNoId);
  bind(s, 4, f.pose.t.y(), w, kNoId);
  bind(s, 5, f.pose.t.z(), w, kNoId);
  bind(s, 6, q.x(), w, kNoId);
  bind(s, 7, q.y(), w, kNoId);
  bind(s, 8, q.z(), w, kNoId);
  bind(s, 9, q.w(), w, kNoId);
  if (f.ctx_feat.model.empty() && f.ctx_feat.values.empty()) {
    for (int i = 10; i <= 12; ++i) check_bind(sqlite3_bind_null(s, i), w, kNoId);
  } else {
    bind(s, 10, std::string_view(f.ctx_feat.model), w, kNoId);
    bind(s, 11, static_cast<std::int64_t>(f.ctx_feat.values.size()), w, kNoId);
    bind_floats(s, 12, f.ctx_feat.values, w, kNoId);
  }
  if (sqlite3_step(s) != SQLITE_DONE) {
    const std::string msg = sqlite3_errmsg(db);
    sqlite3_reset(s);
    fail(("writing frame " + std::to_string(f.frame_id)).c_str(), kNoId, msg);
  }
  sqlite3_reset(s);
  for (ObjectId v : f.visible_ids) {
    s = insert_object_frame.get();
    bind(s, 1, std::int64_t{v}, "Objects_Frames", v);
    bind(s, 2, std::int64_t{f.frame_id}, "Objects_Frames", v);
    run(s, "writing Objects_Frames", v);
  }
  for (const FrameObservation& o : f.observations) {
    s = insert_observation.get();
    bind(s, 1, std::int64_t{f.frame_id}, "frame_observations", o.object_id);
    bind(s, 2, std::int64_t{o.detection}, "frame_observations", o.object_id);
    bind(s, 3, std::int64_t{o.object_id}, "frame_observations", o.object_id);
    run(s, "writing frame_observations", o.object_id);
  }
  if (f.keyframe && !f.keyframe->jpeg.empty() && keyframe_budget > 0) {
    const Keyframe& k = *f.keyframe;
    const char* w = "writing keyframes";
    s = insert_keyframe.get();
    bind(s, 1, std::int64_t{f.frame_id}, w, kNoId);
    bind(s, 2, std::int64_t{f.stamp}, w, kNoId);
    bind(s, 3, std::int64_t{k.intrinsics.width}, w, kNoId);
    bind(s, 4, std::int64_t{k.intrinsics.height}, w, kNoId);
    bind(s, 5, k.intrinsics.fx, w, kNoId);
    bind(s, 6, k.intrinsics.fy, w, kNoId);
    bind(s, 7, k.intrinsics.cx, w, kNoId);
    bind(s, 8, k.intrinsics.cy, w, kNoId);
    bind(s, 9, static_cast<std::int64_t>(k.jpeg.size()), w, kNoId);
    check_bind(sqlite3_bind_blob64(s, 10, k.jpeg.data(), k.jpeg.size(), SQLITE_STATIC), w, kNoId);
    run(s, w);
    keyframe_bytes += k.jpeg.size();
  }
}

void ObjectStore::Statements::write_action(const ActionRecord& a, const std::string& update_id) {
  sqlite3_stmt* s = insert_action.get();
  const char* w = "writing actions";
  const ObjectId id = a.object_ids.empty() ? kNoId : a.object_ids.front();
  const std::string ids = store::ids_json(a.object_ids);
  bind(s, 1, std::string_view(update_id), w, id);
  bind(s, 2, std::int64_t{a.stamp}, w, id);
  bind(s, 3, std::int64_t{a.frame}, w, id);
  bind(s, 4, std::string_view(a.verb), w, id);
  bind(s, 5, to_string(a.state), w, id);
  bind(s, 6, std::string_view(ids), w, id);
  bind(s, 7, std::string_view(a.narration), w, id);
  bind(s, 8, to_string(a.decided_by), w, id);
  bind(s, 9, to_string(a.state_by), w, id);
  bind(s, 10, to_string(a.success), w, id);
  bind(s, 11, std::int64_t{a.object_ids.empty() ? -1 : a.object_ids.front()}, w, id);
  run(s, w, id);
}

}  // namespace pom
