#include "convert.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "pom/memory/errors.hpp"

namespace pom::node {
namespace {

void to_msg(const Feature& f, pom_msgs_Feature& m) {
  m.model = dup(f.model);
  float* v = alloc_seq(m.values, f.values.size());
  if (!f.values.empty()) std::memcpy(v, f.values.data(), f.values.size() * sizeof(float));
}

Feature from_msg(const pom_msgs_Feature& m) {
  Feature f;
  f.model = str(m.model);
  f.values.assign(m.values._buffer, m.values._buffer + m.values._length);
  check_finite(f, ("feature '" + f.model + "'").c_str());
  return f;
}

void to_msg(const Aabb& b, pom_msgs_Box& m) {
  m.min_x = b.min.x();
  m.min_y = b.min.y();
  m.min_z = b.min.z();
  m.max_x = b.max.x();
  m.max_y = b.max.y();
  m.max_z = b.max.z();
}

Aabb from_msg(const pom_msgs_Box& m) {
  return {Eigen::Vector3d(m.min_x, m.min_y, m.min_z), Eigen::Vector3d(m.max_x, m.max_y, m.max_z)};
}

void to_msg(const Intrinsics& K, pom_msgs_Intrinsics& m) {
  m.fx = K.fx;
  m.fy = K.fy;
  m.cx = K.cx;
  m.cy = K.cy;
  m.width = std::uint32_t(K.width);
  m.height = std::uint32_t(K.height);
}

void to_msg(const std::vector<RelatedObject>& r, dds_sequence_pom_msgs_RelatedObject& m) {
  auto* b = alloc_seq(m, r.size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    b[i].relation = std::uint8_t(r[i].relation);
    b[i].other_id = r[i].other_id;
  }
}

std::vector<RelatedObject> from_msg(const dds_sequence_pom_msgs_RelatedObject& m) {
  std::vector<RelatedObject> r;
  for (std::uint32_t i = 0; i < m._length; ++i) {
    if (m._buffer[i].relation > 3) {
      throw InputError("related object " + std::to_string(i) + ": relation " +
                       std::to_string(m._buffer[i].relation) + " is not one of 0..3");
    }
    r.push_back({Relation(m._buffer[i].relation), m._buffer[i].other_id});
  }
  return r;
}

void to_msg(const ObjectEntry& e, pom_msgs_EntryFields& m) {
  m.category = dup(e.category);
  auto* v = alloc_seq(m.votes, e.category_votes.size());
  std::size_t i = 0;
  for (const auto& [c, n] : e.category_votes) {
    v[i].category = dup(c);
    v[i].votes = n;
    ++i;
  }
  to_msg(e.box, m.box);
  to_msg(e.obj_feat, m.obj_feat);
  to_msg(e.dino_feat, m.dino_feat);
  to_msg(e.ctx_feat, m.ctx_feat);
  m.dynamic = e.dynamic;
  m.status = static_cast<std::uint8_t>(e.status);
  m.carried = e.carried;
  for (int k = 0; k < 3; ++k) m.seen_from_camera[k] = e.seen_from_camera[k];
  for (int k = 0; k < 3; ++k) m.camera_velocity[k] = e.camera_velocity[k];
  m.absent_evidence = e.absent_evidence;
  m.observation_count = e.observation_count;
  m.box_observation_count = e.box_observation_count;
  m.first_seen_frame = e.first_seen_frame;
  m.last_seen_frame = e.last_seen_frame;
  m.first_seen_stamp_ns = e.first_seen_stamp;
  m.last_seen_stamp_ns = e.last_seen_stamp;
}

//! A category of a message, refused past kMaxCategoryBytes before it is copied.
std::string category_str(const char* s, const std::string& what) {
  const std::string_view v = s ? std::string_view(s) : std::string_view();
  check_category_length(v, what);
  return std::string(v);
}

void from_msg(const pom_msgs_EntryFields& m, ObjectEntry& e) {
  e.category = category_str(m.category, "entry fields");
  e.category_votes.clear();
  if (m.votes._length > kMaxCategoryVotes) {
    throw InputError("entry fields: votes for " + std::to_string(m.votes._length) +
                     " categories (at most " + std::to_string(kMaxCategoryVotes) + ")");
  }
  for (std::uint32_t i = 0; i < m.votes._length; ++i) {
    e.category_votes[category_str(m.votes._buffer[i].category, "entry fields: vote")] =
        m.votes._buffer[i].votes;
  }
  e.box = from_msg(m.box);
  e.obj_feat = from_msg(m.obj_feat);
  e.dino_feat = from_msg(m.dino_feat);
  e.ctx_feat = from_msg(m.ctx_feat);
  e.dynamic = m.dynamic;
  if (m.status > static_cast<std::uint8_t>(TrackStatus::kAbsent)) {
    throw InputError("entry fields: unknown track status " + std::to_string(int(m.status)));
  }
  e.status = static_cast<TrackStatus>(m.status);
  e.carried = m.carried;
  for (int k = 0; k < 3; ++k) e.seen_from_camera[k] = m.seen_from_camera[k];
  for (int k = 0; k < 3; ++k) e.camera_velocity[k] = m.camera_velocity[k];
  e.absent_evidence = m.absent_evidence;
  e.observation_count = m.observation_count;
  e.box_observation_count = m.box_observation_count;
  e.first_seen_frame = m.first_seen_frame;
  e.last_seen_frame = m.last_seen_frame;
  e.first_seen_stamp = m.first_seen_stamp_ns;
  e.last_seen_stamp = m.last_seen_stamp_ns;
}

//! A masked detection travels with its box clipped to the image and a mask of that size.
void to_msg(const Detection& d, cv::Size image, pom_msgs_Detection& m) {
  m.category = dup(d.category);
  m.score = d.score;
  m.x = d.box.x;
  m.y = d.box.y;
  m.w = d.box.width;
  m.h = d.box.height;
  m.instance = -1;
  m.has_mask = !d.mask.empty();
  m.mask.width = m.mask.height = 0;
  if (m.has_mask) {
    const cv::Rect roi = d.box & cv::Rect(cv::Point(0, 0), image);
    const cv::Mat mask = mask_over_box(d.mask, d.box, image);
    m.mask.width = std::uint32_t(roi.width);
    m.mask.height = std::uint32_t(roi.height);
    m.x = roi.x;
    m.y = roi.y;
    m.w = roi.width;
    m.h = roi.height;
    auto* b = alloc_seq(m.mask.data, std::size_t(roi.area()));
    for (int r = 0; r < roi.height; ++r) {
      const std::uint8_t* row = mask.ptr<std::uint8_t>(r);
      for (int c = 0; c < roi.width; ++c) b[std::size_t(r) * roi.width + c] = row[c] ? 1 : 0;
    }
  }
}

void check_image(const pom_msgs_Image& im, const char* which) {
  check_image_size(im.width, im.height, std::string(which) + " image");
}

}  // namespace

char* dup(const std::string& s) { return dds_string_dup(s.c_str()); }
std::string str(const char* s) { return s ? std::string(s) : std::string(); }

void to_msg(const Pose& p, pom_msgs_Pose& m) {
  m.tx = p.t.x();
  m.ty = p.t.y();
  m.tz = p.t.z();
  for (int i = 0; i < 9; ++i) m.r[i] = p.R(i / 3, i % 3);
}

Pose from_msg(const pom_msgs_Pose& m) {
  Pose p;
  p.t = Eigen::Vector3d(m.tx, m.ty, m.tz);
  for (int i = 0; i < 9; ++i) p.R(i / 3, i % 3) = m.r[i];
  p.validate();
  return p;
}

cv::Mat depth_to_raw(const cv::Mat& metres, double scale) {
  if (!(scale > 0) || !std::isfinite(scale)) {
    throw InputError("depth scale must be positive, got " + std::to_string(scale));
  }
  if (metres.type() != CV_32FC1) throw InputError("depth in metres must be CV_32FC1");
  cv::Mat clean = metres.clone();
  cv::patchNaNs(clean, 0.0);  // a hole stays a hole
  cv::Mat raw;
  clean.convertTo(raw, CV_16UC1, scale);  // rounds, saturates at 0 and 65535
  return raw;
}

void to_msg(const FrameInput& f, pom_msgs_Frame& m, double depth_scale) {
  m.frame_id = f.frame_id;
  m.stamp_ns = f.stamp;
  to_msg(f.intrinsics, m.intrinsics);
  to_msg(f.pose, m.pose);
  auto image = [](const cv::Mat& mat, const char* enc, pom_msgs_Image& im) {
    im.width = std::uint32_t(mat.cols);
    im.height = std::uint32_t(mat.rows);
    im.encoding = dup(enc);
    im.step = std::uint32_t(mat.cols * mat.elemSize());
    im.depth_scale = 0;
    const std::size_t bytes = std::size_t(im.step) * std::size_t(mat.rows);
    std::uint8_t* b = alloc_seq(im.data, mat.empty() ? 0 : bytes);
    for (int r = 0; r < mat.rows; ++r)
      std::memcpy(b + std::size_t(r) * im.step, mat.ptr(r), im.step);
  };
  image(f.rgb, f.rgb.empty() ? "" : "bgr8", m.rgb);
  if (depth_scale > 0) {
    image(f.depth.type() == CV_16UC1 ? f.depth : depth_to_raw(f.depth, depth_scale), "16UC1",
          m.depth);
    m.depth.depth_scale = depth_scale;
  } else {
    if (f.depth.type() == CV_16UC1) throw InputError("16-bit depth without its scale");
    image(f.depth, "32FC1", m.depth);
  }
  auto* d = alloc_seq(m.detections, f.detections.size());
  const cv::Size size(f.intrinsics.width, f.intrinsics.height);
  for (std::size_t i = 0; i < f.detections.size(); ++i) to_msg(f.detections[i], size, d[i]);
}

std::vector<Detection> from_msg(const dds_sequence_pom_msgs_Detection& m, int width, int height) {
  check_detection_count(m._length);
  std::vector<Detection> out;
  for (std::uint32_t i = 0; i < m._length; ++i) {
    const pom_msgs_Detection& s = m._buffer[i];
    Detection d;
    d.category = category_str(s.category, "detection " + std::to_string(i));
    d.score = s.score;
    d.box = cv::Rect(s.x, s.y, s.w, s.h);
    if (s.has_mask) {
      const std::string w = "detection " + std::to_string(i) + " ('" + d.category + "'): ";
      if (s.w <= 0 || s.h <= 0 || s.w > kMaxImageSide || s.h > kMaxImageSide ||
          s.mask.width != std::uint32_t(s.w) || s.mask.height != std::uint32_t(s.h) ||
          std::size_t(s.mask.data._length) != std::size_t(s.mask.width) * s.mask.height) {
        throw InputError(w + "mask is " + std::to_string(s.mask.width) + "x" +
                         std::to_string(s.mask.height) + " with " +
                         std::to_string(s.mask.data._length) + " bytes, box is " +
                         std::to_string(s.w) + "x" + std::to_string(s.h));
      }
      d.mask = cv::Mat(s.h, s.w, CV_8UC1);
      for (int r = 0; r < s.h; ++r) {
        std::uint8_t* row = d.mask.ptr<std::uint8_t>(r);
        const std::uint8_t* src = s.mask.data._buffer + std::size_t(r) * s.w;
        for (int c = 0; c < s.w; ++c) row[c] = src[c] ? 255 : 0;
      }
    }
    out.push_back(std::move(d));
  }
  if (width > 0 && height > 0) check_mask_boxes(out, width, height);
  return out;
}

void check_mask_boxes(const std::vector<Detection>& dets, int width, int height) {
  for (std::size_t i = 0; i < dets.size(); ++i) {
    const Detection& d = dets[i];
    if (d.mask.empty() || (d.mask.cols == width && d.mask.rows == height)) continue;
    // In 64 bits: a box from the bus may sit at INT_MAX.
    if (d.box.x < 0 || d.box.y < 0 || std::int64_t(d.box.x) + d.box.width > width ||
        std::int64_t(d.box.y) + d.box.height > height) {
      throw InputError("detection " + std::to_string(i) + " ('" + d.category + "'): mask box (" +
                       std::to_string(d.box.x) + ", " + std::to_string(d.box.y) + ", " +
                       std::to_string(d.box.width) + "x" + std::to_string(d.box.height) +
                       ") is out of the " + std::to_string(width) + "x" + std::to_string(height) +
                       " image");
    }
  }
}

FrameInput from_msg(const pom_msgs_Frame& m) {
  FrameInput f;
  f.frame_id = m.frame_id;
  f.stamp = m.stamp_ns;
  f.intrinsics = {m.intrinsics.fx,
                  m.intrinsics.fy,
                  m.intrinsics.cx,
                  m.intrinsics.cy,
                  int(std::min<std::uint32_t>(m.intrinsics.width, 1u << 20)),
                  int(std::min<std::uint32_t>(m.intrinsics.height, 1u << 20))};
  const std::string where = "frame " + std::to_string(m.frame_id) + ": ";
  try {
    f.intrinsics.validate();
    f.pose = from_msg(m.pose);
    check_image(m.depth, "depth");
    const std::string denc = str(m.depth.encoding);
    const std::size_t npx = std::size_t(m.depth.width) * m.depth.height;
    if (denc == "32FC1" && m.depth.data._length == npx * 4 && m.depth.step == m.depth.width * 4) {
      f.depth = cv::Mat(int(m.depth.height), int(m.depth.width), CV_32FC1);
      std::memcpy(f.depth.data, m.depth.data._buffer, npx * 4);
    } else if (denc == "16UC1" && m.depth.data._length == npx * 2 &&
               m.depth.step == m.depth.width * 2) {
      const cv::Mat raw(int(m.depth.height), int(m.depth.width), CV_16UC1,
                        const_cast<std::uint8_t*>(m.depth.data._buffer));
      f.depth = depth_to_metres(raw, m.depth.depth_scale);
    } else {
      throw InputError("depth encoding '" + denc + "' with " + std::to_string(m.depth.width) + "x" +
                       std::to_string(m.depth.height) + ", step " + std::to_string(m.depth.step) +
                       " and " + std::to_string(m.depth.data._length) + " bytes is not valid");
    }
    if (m.rgb.data._length > 0) {
      check_image(m.rgb, "rgb");
      const std::string enc = str(m.rgb.encoding);
      if ((enc != "bgr8" && enc != "rgb8") || m.rgb.step != m.rgb.width * 3 ||
          m.rgb.data._length != std::size_t(m.rgb.width) * m.rgb.height * 3) {
        throw InputError("rgb encoding '" + enc + "' with " + std::to_string(m.rgb.width) + "x" +
                         std::to_string(m.rgb.height) + " and " +
                         std::to_string(m.rgb.data._length) + " bytes is not valid");
      }
      const cv::Mat raw(int(m.rgb.height), int(m.rgb.width), CV_8UC3,
                        const_cast<std::uint8_t*>(m.rgb.data._buffer));
      if (enc == "rgb8") {
        cv::cvtColor(raw, f.rgb, cv::COLOR_RGB2BGR);
      } else {
        f.rgb = raw.clone();
      }
    }
    f.detections = from_msg(m.detections, f.intrinsics.width, f.intrinsics.height);
  } catch (const InputError& e) {
    throw InputError(where + e.what());
  }
  validate_frame(f);
  return f;
}

void to_msg(FrameId frame, StampNs stamp, const std::vector<Detection>& d, cv::Size image,
            pom_msgs_Detections& m) {
  m.frame_id = frame;
  m.stamp_ns = stamp;
  auto* b = alloc_seq(m.items, d.size());
  for (std::size_t i = 0; i < d.size(); ++i) to_msg(d[i], image, b[i]);
}

void to_msg(const ObservationSet& o, pom_msgs_Observations& m) {
  m.frame_id = o.frame_id;
  m.stamp_ns = o.stamp;
  to_msg(o.ctx_feat, m.ctx_feat);
  auto* b = alloc_seq(m.items, o.items.size());
  for (std::size_t i = 0; i < o.items.size(); ++i) {
    const Observation& s = o.items[i];
    b[i].detection = s.detection;
    b[i].category = dup(s.category);
    b[i].score = s.score;
    b[i].x = s.box2d.x;
    b[i].y = s.box2d.y;
    b[i].w = s.box2d.width;
    b[i].h = s.box2d.height;
    to_msg(s.box, b[i].box);
    to_msg(s.obj_feat, b[i].obj_feat);
    to_msg(s.dino_feat, b[i].dino_feat);
    b[i].points = s.points;
    b[i].unseen_faces = s.unseen_faces;
  }
  char** r = alloc_seq(m.rejected, o.rejected.size());
  for (std::size_t i = 0; i < o.rejected.size(); ++i) r[i] = dup(o.rejected[i]);
}

ObservationSet from_msg(const pom_msgs_Observations& m) {
  ObservationSet o;
  o.frame_id = m.frame_id;
  o.stamp = m.stamp_ns;
  o.ctx_feat = from_msg(m.ctx_feat);
  if (m.items._length > kMaxDetectionsPerFrame) {
    throw InputError(std::to_string(m.items._length) + " observations in one frame (at most " +
                     std::to_string(kMaxDetectionsPerFrame) + ")");
  }
  for (std::uint32_t i = 0; i < m.items._length; ++i) {
    const pom_msgs_Observation& s = m.items._buffer[i];
    Observation x;
    x.detection = s.detection;
    x.category = category_str(s.category, "observation " + std::to_string(i));
    x.score = s.score;
    x.box2d = cv::Rect(s.x, s.y, s.w, s.h);
    x.box = from_msg(s.box);
    if (!x.box.valid()) throw InputError("observation " + std::to_string(i) + ": box is not valid");
    x.obj_feat = from_msg(s.obj_feat);
    x.dino_feat = from_msg(s.dino_feat);
    x.ctx_feat = o.ctx_feat;
    x.points = s.points;
    if (s.unseen_faces & ~kAllFaces) {
      throw InputError("observation " + std::to_string(i) +
                       ": unseen_faces has bits beyond the 6 faces");
    }
    x.unseen_faces = s.unseen_faces;
    o.items.push_back(std::move(x));
  }
  for (std::uint32_t i = 0; i < m.rejected._length; ++i)
    o.rejected.push_back(str(m.rejected._buffer[i]));
  return o;
}

void to_msg(const FrameRecord& r, pom_msgs_FrameRecord& m) {
  m.frame_id = r.frame_id;
  m.stamp_ns = r.stamp;
  to_msg(r.pose, m.pose);
  to_msg(r.ctx_feat, m.ctx_feat);
  std::int64_t* v = alloc_seq(m.visible_ids, r.visible_ids.size());
  for (std::size_t i = 0; i < r.visible_ids.size(); ++i) v[i] = r.visible_ids[i];
  auto* o = alloc_seq(m.observations, r.observations.size());
  for (std::size_t i = 0; i < r.observations.size(); ++i) {
    o[i].detection = r.observations[i].detection;
    o[i].object_id = r.observations[i].object_id;
  }
  m.has_keyframe = r.keyframe != nullptr;
  if (r.keyframe) {
    to_msg(r.keyframe->intrinsics, m.keyframe_camera);
    auto* jpeg = alloc_seq(m.keyframe_jpeg, r.keyframe->jpeg.size());
    std::copy(r.keyframe->jpeg.begin(), r.keyframe->jpeg.end(), jpeg);
  }
}

void to_msg(const ApplyResult& r, pom_msgs_UpdateAck& m) {
  auto* a = alloc_seq(m.assigned, r.assigned.size());
  for (std::size_t i = 0; i < r.assigned.size(); ++i)
    a[i] = {r.assigned[i].first, r.assigned[i].second};
  std::int64_t* c = alloc_seq(m.changed, r.changed.size());
  for (std::size_t i = 0; i < r.changed.size(); ++i) c[i] = r.changed[i];
  std::int64_t* d = alloc_seq(m.removed, r.removed.size());
  for (std::size_t i = 0; i < r.removed.size(); ++i) d[i] = r.removed[i];
}

FrameRecord from_msg(const pom_msgs_FrameRecord& m) {
  FrameRecord r;
  r.frame_id = m.frame_id;
  r.stamp = m.stamp_ns;
  r.pose = from_msg(m.pose);
  r.ctx_feat = from_msg(m.ctx_feat);
  r.visible_ids.assign(m.visible_ids._buffer, m.visible_ids._buffer + m.visible_ids._length);
  for (std::uint32_t i = 0; i < m.observations._length; ++i) {
    r.observations.push_back(
        {m.observations._buffer[i].detection, m.observations._buffer[i].object_id});
  }
  if (m.has_keyframe && m.keyframe_jpeg._length > 0) {
    auto key = std::make_shared<Keyframe>();
    const auto& c = m.keyframe_camera;
    // Sizes bounded as a frame's are; a bad camera is refused by the store's CHECKs.
    key->intrinsics = {c.fx,
                       c.fy,
                       c.cx,
                       c.cy,
                       int(std::min<std::uint32_t>(c.width, 1u << 20)),
                       int(std::min<std::uint32_t>(c.height, 1u << 20))};
    key->jpeg.assign(reinterpret_cast<const char*>(m.keyframe_jpeg._buffer),
                     m.keyframe_jpeg._length);
    r.keyframe = std::move(key);
  }
  return r;
}

void to_msg(const ActionRecord& a, pom_msgs_ActionRecord& m) {
  m.stamp_ns = a.stamp;
  m.frame_id = a.frame;
  m.verb = dup(a.verb);
  m.state = std::uint8_t(a.state);
  auto* ids = alloc_seq(m.object_ids, a.object_ids.size());
  std::copy(a.object_ids.begin(), a.object_ids.end(), ids);
  m.narration = dup(a.narration);
  m.decided_by = std::uint8_t(a.decided_by);
  m.state_by = std::uint8_t(a.state_by);
  m.success = std::uint8_t(a.success);
}

ActionRecord from_msg(const pom_msgs_ActionRecord& m) {
  // The owner bounds the contents (Memory::prepare); here only what a cast could not hold.
  if (m.state > 3) throw InputError("action.state " + std::to_string(m.state) + " is not 0..3");
  if (m.decided_by > 2) {
    throw InputError("action.decided_by " + std::to_string(m.decided_by) + " is not 0..2");
  }
  if (m.state_by > 1) {
    throw InputError("action.state_by " + std::to_string(m.state_by) + " is not 0..1");
  }
  if (m.success > 3)
    throw InputError("action.success " + std::to_string(m.success) + " is not 0..3");
  if (m.object_ids._length > kMaxActionObjects) {
    throw InputError("action.object_ids has " + std::to_string(m.object_ids._length) +
                     " ids (at most " + std::to_string(kMaxActionObjects) + ")");
  }
  ActionRecord a;
  a.stamp = m.stamp_ns;
  a.frame = m.frame_id;
  a.verb = str(m.verb);
  a.state = ObjectState(m.state);
  a.object_ids.assign(m.object_ids._buffer, m.object_ids._buffer + m.object_ids._length);
  a.narration = str(m.narration);
  a.decided_by = ActionSource(m.decided_by);
  a.state_by = ActionSource(m.state_by);
  a.success = ActionSuccess(m.success);
  return a;
}

void to_msg(const MemoryUpdate& u, FrameId frame, StampNs stamp, pom_msgs_MemoryUpdate& m) {
  m.update_id = dup(u.update_id);
  m.role = std::uint8_t(u.role);
  m.base_version = u.base_version;
  m.frame_id = frame;
  m.stamp_ns = stamp;
  auto* ops = alloc_seq(m.ops, u.ops.size());
  for (std::size_t i = 0; i < u.ops.size(); ++i) {
    const MemoryOp& op = u.ops[i];
    ops[i].kind = std::uint8_t(op.kind);
    ops[i].object_id = op.object_id;
    ops[i].base_revision = op.base_revision;
    to_msg(op.entry, ops[i].entry);
    ops[i].into_id = op.into_id;
    ops[i].dynamic = op.dynamic;
    to_msg(op.relations, ops[i].relations);
    ops[i].state = std::uint8_t(op.state);
    to_msg(op.action, ops[i].action);
  }
  m.has_frame = u.frame.has_value();
  to_msg(u.frame ? *u.frame : FrameRecord{}, m.frame);
  m.skip_reason = dup(u.skip_reason);
}

MemoryUpdate from_msg(const pom_msgs_MemoryUpdate& m) {
  MemoryUpdate u;
  u.update_id = str(m.update_id);
  if (m.role > 2)
    throw InputError("update '" + u.update_id + "': role " + std::to_string(m.role) +
                     " is not one of 0..2");
  u.role = Role(m.role);
  u.base_version = m.base_version;
  if (m.ops._length > 100000) throw InputError("update '" + u.update_id + "': too many ops");
  for (std::uint32_t i = 0; i < m.ops._length; ++i) {
    const pom_msgs_MemoryOp& s = m.ops._buffer[i];
    const std::string w = "update '" + u.update_id + "' op " + std::to_string(i) + ": ";
    if (s.kind > 7) throw InputError(w + "kind " + std::to_string(s.kind) + " is not one of 0..7");
    if (s.state > 3)
      throw InputError(w + "state " + std::to_string(s.state) + " is not one of 0..3");
    MemoryOp op;
    op.kind = OpKind(s.kind);
    op.object_id = s.object_id;
    op.base_revision = s.base_revision;
    try {
      from_msg(s.entry, op.entry);
      op.relations = from_msg(s.relations);
    } catch (const InputError& e) {
      throw InputError(w + e.what());
    }
    op.into_id = s.into_id;
    op.dynamic = s.dynamic;
    op.state = ObjectState(s.state);
    if (op.kind == OpKind::kRecordAction) {
      try {
        op.action = from_msg(s.action);
      } catch (const InputError& e) {
        throw InputError(w + e.what());
      }
    }
    u.ops.push_back(std::move(op));
  }
  if (m.has_frame) u.frame = from_msg(m.frame);
  u.skip_reason = str(m.skip_reason);
  if (!u.skip_reason.empty() && (!u.ops.empty() || u.frame)) {
    throw InputError("update '" + u.update_id + "': a skip carries no ops and no frame");
  }
  return u;
}

void to_msg(const ObjectEntry& e, std::uint64_t memory_version, pom_msgs_ObjectEntry& m) {
  m.id = e.id;
  m.revision = e.revision;
  m.memory_version = memory_version;
  m.state = std::uint8_t(e.state);
  to_msg(e.related, m.related);
  to_msg(e, m.fields);
  m.reid_revision = e.reid_revision;
}

ObjectEntry from_msg(const pom_msgs_ObjectEntry& m) {
  ObjectEntry e;
  e.id = m.id;
  e.revision = m.revision;
  e.reid_revision = m.reid_revision;
  if (m.state > 3) throw InputError("object " + std::to_string(m.id) + ": bad state");
  e.state = ObjectState(m.state);
  e.related = from_msg(m.related);
  from_msg(m.fields, e);
  return e;
}

}  // namespace pom::node
