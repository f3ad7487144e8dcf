#pragma once
// Conversions between the IDL types (pom.h, generated) and libmemory's types, in one place.
// Messages built here own their contents (dds_alloc) and are freed by Msg<T>. Conversions from
// messages validate what they read and throw pom::InputError naming the field.

#include <cstring>
#include <string>
#include <vector>

#include "pom.h"
#include "pom/memory/frame.hpp"
#include "pom/memory/limits.hpp"
#include "pom/memory/memory.hpp"
#include "pom/memory/memory_update.hpp"
#include "pom/memory/observation.hpp"

namespace pom::node {

//! A message whose contents are freed on destruction.
template <typename T>
class Msg {
 public:
  explicit Msg(const dds_topic_descriptor_t* desc) : desc_(desc) { std::memset(&m_, 0, sizeof m_); }
  ~Msg() { dds_sample_free(&m_, desc_, DDS_FREE_CONTENTS); }
  Msg(const Msg&) = delete;
  Msg& operator=(const Msg&) = delete;
  T& operator*() { return m_; }
  T* operator->() { return &m_; }
  const T& operator*() const { return m_; }

 private:
  const dds_topic_descriptor_t* desc_;
  T m_;
};

// A message is held to the bounds of pom/memory/limits.hpp (image size, detections per frame,
// category bytes, pose) before anything it claims is allocated: a sequence length of 2^31 must
// not allocate gigabytes.

// Frame: rgb as "bgr8"; depth as "16UC1" with its depth_scale (raw value per metre, the
// sensor_msgs convention: half the bytes of "32FC1") when `depth_scale` > 0, else "32FC1". Both
// encodings of the sensor_msgs family are read ("rgb8"/"bgr8", "16UC1" with depth_scale,
// "32FC1"), so recordings made before 16UC1 keep replaying. f.depth may be metres (CV_32FC1,
// quantized here: exact for depth read from a 16-bit image at the same scale) or already raw
// 16-bit values at `depth_scale` (CV_16UC1, copied as they are).
void to_msg(const FrameInput& f, pom_msgs_Frame& m, double depth_scale = 0);
FrameInput from_msg(const pom_msgs_Frame& m);
//! Depth in metres (CV_32FC1) as raw 16-bit values at `scale` per metre, rounded; holes (0,
//! NaN) become 0, depth beyond 65535 / scale saturates. depth_to_metres (pom/memory/frame.hpp)
//! gives back exactly the float image a 16-bit source at that scale decodes to.
cv::Mat depth_to_raw(const cv::Mat& metres, double scale);

//! Detections of an image of size `image` (masks travel box-sized: the box clipped to the image).
void to_msg(FrameId frame, StampNs stamp, const std::vector<Detection>& d, cv::Size image,
            pom_msgs_Detections& m);
//! Detections for an image of width x height; masks stay box-sized (Detection::mask). With
//! width = height = 0 the image size is not known yet: check_mask_boxes() does the image check
//! when it is.
std::vector<Detection> from_msg(const dds_sequence_pom_msgs_Detection& m, int width, int height);
//! Throws InputError when the box of a box-sized mask leaves the width x height image.
void check_mask_boxes(const std::vector<Detection>& d, int width, int height);

struct ObservationSet {
  FrameId frame_id = -1;
  StampNs stamp = 0;
  Feature ctx_feat;
  std::vector<Observation> items;
  std::vector<std::string> rejected;
};
void to_msg(const ObservationSet& o, pom_msgs_Observations& m);
ObservationSet from_msg(const pom_msgs_Observations& m);

//! An entry of the action buffer (a record_action op); from_msg refuses out-of-range enums.
void to_msg(const ActionRecord& a, pom_msgs_ActionRecord& m);
ActionRecord from_msg(const pom_msgs_ActionRecord& m);

void to_msg(const MemoryUpdate& u, FrameId frame, StampNs stamp, pom_msgs_MemoryUpdate& m);
MemoryUpdate from_msg(const pom_msgs_MemoryUpdate& m);

void to_msg(const ObjectEntry& e, std::uint64_t memory_version, pom_msgs_ObjectEntry& m);
ObjectEntry from_msg(const pom_msgs_ObjectEntry& m);

void to_msg(const FrameRecord& r, pom_msgs_FrameRecord& m);

//! The assigned, changed and removed ids of an applied batch into its ack.
void to_msg(const ApplyResult& r, pom_msgs_UpdateAck& m);
FrameRecord from_msg(const pom_msgs_FrameRecord& m);

Pose from_msg(const pom_msgs_Pose& p);
void to_msg(const Pose& p, pom_msgs_Pose& m);

//! dds_string_dup of a std::string.
char* dup(const std::string& s);
//! Gives IDL sequence `s` `n` zeroed elements allocated with dds_alloc (freed with the sample).
template <typename Seq>
auto* alloc_seq(Seq& s, std::size_t n) {
  using Elem = std::remove_pointer_t<decltype(s._buffer)>;
  s._maximum = s._length = std::uint32_t(n);
  s._release = true;
  s._buffer = n ? static_cast<Elem*>(dds_alloc(n * sizeof(Elem))) : nullptr;
  if (n) std::memset(static_cast<void*>(s._buffer), 0, n * sizeof(Elem));
  return s._buffer;
}
std::string str(const char* s);

}  // namespace pom::node
