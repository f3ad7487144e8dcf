#include "store_codec.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string_view>

#include "pom/memory/errors.hpp"
#include "statement_cache.hpp"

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

const char* const kEntrySelectSql =
    "SELECT o.object_id, o.category, d.state, d.dynamic, d.revision, "
    "d.observation_count, d.box_observation_count, d.first_seen_frame, "
    "d.last_seen_frame, d.first_seen_stamp_ns, d.last_seen_stamp_ns, "
    "d.min_x, d.min_y, d.min_z, d.max_x, d.max_y, d.max_z, "
    "d.object_id IS NULL, d.reid_revision, d.status, d.carried, d.camera_x, d.camera_y, "
    "d.camera_z, d.absent_evidence, d.camera_vx, d.camera_vy, d.camera_vz FROM Objects o LEFT JOIN "
    "object_details d "
    "ON d.object_id = o.object_id ORDER BY o.object_id";

ObjectEntry read_entry_row(sqlite3_stmt* s, const std::string& where) {
  ObjectEntry e;
  e.id = sqlite3_column_int64(s, 0);
  if (sqlite3_column_int(s, 17) != 0) {
    throw StoreError(where + ": object " + std::to_string(e.id) + " has no object_details row");
  }
  e.category = column_string(s, 1);
  e.state = object_state_from_string(column_string(s, 2));
  e.dynamic = sqlite3_column_int64(s, 3) != 0;
  e.revision = static_cast<std::uint64_t>(sqlite3_column_int64(s, 4));
  e.observation_count = static_cast<std::uint32_t>(sqlite3_column_int64(s, 5));
  e.box_observation_count = static_cast<std::uint32_t>(sqlite3_column_int64(s, 6));
  e.first_seen_frame = sqlite3_column_int64(s, 7);
  e.last_seen_frame = sqlite3_column_int64(s, 8);
  e.first_seen_stamp = sqlite3_column_int64(s, 9);
  e.last_seen_stamp = sqlite3_column_int64(s, 10);
  for (int k = 0; k < 3; ++k) {
    e.box.min[k] = sqlite3_column_double(s, 11 + k);
    e.box.max[k] = sqlite3_column_double(s, 14 + k);
  }
  e.reid_revision = static_cast<std::uint64_t>(sqlite3_column_int64(s, 18));
  e.status = track_status_from_string(column_string(s, 19));
  e.carried = sqlite3_column_int64(s, 20) != 0;
  for (int k = 0; k < 3; ++k) e.seen_from_camera[k] = sqlite3_column_double(s, 21 + k);
  e.absent_evidence = static_cast<std::uint32_t>(sqlite3_column_int64(s, 24));
  for (int k = 0; k < 3; ++k) e.camera_velocity[k] = sqlite3_column_double(s, 25 + k);
  return e;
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

FrameRecord read_frame_row(sqlite3_stmt* s, const std::string& where) {
  FrameRecord f;
  f.frame_id = sqlite3_column_int64(s, 0);
  f.stamp = sqlite3_column_int64(s, 1);
  f.pose.t = {sqlite3_column_double(s, 2), sqlite3_column_double(s, 3),
              sqlite3_column_double(s, 4)};
  const Eigen::Quaterniond q(sqlite3_column_double(s, 8), sqlite3_column_double(s, 5),
                             sqlite3_column_double(s, 6), sqlite3_column_double(s, 7));
  f.pose.R = q.normalized().toRotationMatrix();
  if (sqlite3_column_type(s, 9) != SQLITE_NULL || sqlite3_column_type(s, 11) != SQLITE_NULL) {
    f.ctx_feat.model = column_string(s, 9);
    f.ctx_feat.values = decode_floats(sqlite3_column_blob(s, 11), sqlite3_column_bytes(s, 11),
                                      sqlite3_column_int64(s, 10),
                                      where + ": frame " + std::to_string(f.frame_id) + " ctx");
  }
  return f;
}

const char* const kActionSelectSql =
    "SELECT stamp_ns, frame_id, verb, state, object_ids, narration, decided_by, state_by, success "
    "FROM actions ORDER BY rowid";

std::string ids_json(const std::vector<ObjectId>& ids) {
  std::string out = "[";
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (i) out += ",";
    out += std::to_string(ids[i]);
  }
  return out + "]";
}

std::vector<ObjectId> ids_from_json(const std::string& text, const std::string& where) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_array()) throw StoreError(where + ": object_ids '" + text + "' is not a JSON array");
  std::vector<ObjectId> ids;
  for (const nlohmann::json& v : j) {
    if (!v.is_number_integer()) {
      throw StoreError(where + ": object_ids '" + text + "' holds a non-integer");
    }
    ids.push_back(v.get<ObjectId>());
  }
  return ids;
}

ActionRecord read_action_row(sqlite3_stmt* s, const std::string& where) {
  ActionRecord a;
  a.stamp = sqlite3_column_int64(s, 0);
  a.frame = sqlite3_column_int64(s, 1);
  a.verb = column_string(s, 2);
  const std::string w = where + ": action of frame " + std::to_string(a.frame);
  try {
    a.state = object_state_from_string(column_string(s, 3));
    a.decided_by = action_source_from_string(column_string(s, 6));
    a.state_by = action_source_from_string(column_string(s, 7));
    a.success = action_success_from_string(column_string(s, 8));
  } catch (const InputError& e) {
    throw StoreError(w + ": " + e.what());
  }
  a.object_ids = ids_from_json(column_string(s, 4), w);
  a.narration = column_string(s, 5);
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
