#pragma once
// Samples as serialized bytes: taking them from a reader and writing them to a writer without
// knowing their type (Cyclone's serdata interface: dds_takecdr / dds_writecdr). This is what
// makes a recording byte-exact: the bytes a recorder takes are the bytes the original writer
// put on the wire, and the replayer hands the same bytes to its writer unchanged.

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dds.hpp"
#include "topic_registry.hpp"

namespace pom::node {

//! Owns one reference to a serdata.
struct SerdataUnref {
  void operator()(ddsi_serdata* d) const {
    if (d) ddsi_serdata_unref(d);
  }
};
using SerdataPtr = std::unique_ptr<ddsi_serdata, SerdataUnref>;

//! The serialized form of `d`: the 4-byte encapsulation header (CDR / XCDR2, endianness)
//! followed by the CDR stream, exactly ddsi_serdata_size(d) bytes.
std::vector<std::uint8_t> serdata_bytes(const ddsi_serdata* d);

//! The sertype the topics, readers and writers of `info`'s type use in `p`'s domain (so that
//! dds_writecdr of a serdata of it needs no conversion). A topic of that type must exist in
//! `p` for as long as the pointer is used.
const ddsi_sertype* domain_sertype(const Participant& p, const TopicInfo& info);

//! A serdata of `type` holding `bytes` (a whole sample, or only its key when `key`). Returns
//! null when the bytes are not a valid serialization of the type (Cyclone checks the stream:
//! lengths, string terminators, booleans, enum ranges).
SerdataPtr serdata_from_bytes(const ddsi_sertype* type, bool key, const std::uint8_t* bytes,
                              std::size_t size);

//! One sample taken as bytes.
struct RawSample {
  //! true: the instance was disposed; `bytes` is its key as a writer serializes it for a
  //! dispose (the same bytes however the reader learnt of the disposal)
  bool dispose = false;
  std::vector<std::uint8_t> bytes;
  dds_time_t source_time = 0;  //!< the writer's timestamp (ns)
};

//! A reader of one registry topic that takes samples as bytes. Its QoS is the topic's profile
//! with KEEP_ALL history (a recorder must not lose a sample of a keep-last topic such as
//! pom/object between two takes; history is not a requested/offered policy, so it still
//! matches every writer of the graph).
class RawReader {
 public:
  RawReader(const Participant& p, const TopicInfo& info);
  //! Takes everything pending; calls `on_sample` for each data sample and each disposal
  //! (instances that lost their writers are not samples and are skipped), in write order per
  //! instance. A disposal DDS reported only as the state of unread samples comes after the
  //! samples of this take; a dispose followed by a new write of the same instance between two
  //! takes is not seen. Returns the count.
  int take(const std::function<void(const RawSample&)>& on_sample);
  dds_entity_t get() const { return reader_.get(); }
  const TopicInfo& info() const { return info_; }

 private:
  std::vector<std::uint8_t> canonical_key(const ddsi_serdata* d) const;
  const TopicInfo& info_;
  Topic topic_;
  Entity reader_;
  const ddsi_sertype* type_;
};

//! A writer of one registry topic that publishes serialized samples unchanged.
class RawWriter {
 public:
  RawWriter(const Participant& p, const TopicInfo& info);
  RawWriter(const Participant& p, const TopicInfo& info, QosProfile qos);
  //! Publishes `bytes` (a sample, or with `dispose` a key to dispose). Throws InputError when
  //! the bytes do not deserialize as the topic's type, DdsError when the write fails.
  void write(const std::uint8_t* bytes, std::size_t size, bool dispose);
  //! Serializes a typed sample (in memory, nothing is sent): the bytes `write` of that sample
  //! would put on the wire.
  std::vector<std::uint8_t> serialize(const void* sample) const;
  //! The serialized key of a sample (what a disposal of its instance carries).
  std::vector<std::uint8_t> serialize_key(const void* sample) const;
  //! Deserializes `bytes` into `sample` (zeroed or previously freed, of the topic's type).
  //! Returns false when they are not a valid serialization.
  bool deserialize(const std::uint8_t* bytes, std::size_t size, void* sample) const;
  //! True when `bytes` are a valid serialization of the topic's type (or of its key): Cyclone
  //! accepts them and they deserialize.
  bool valid(const std::uint8_t* bytes, std::size_t size, bool key) const;
  int matched() const;
  bool wait_for_readers(int n, std::chrono::milliseconds timeout) const;
  //! Waits until every matched reliable reader acknowledged everything written.
  bool wait_for_acks(std::chrono::milliseconds timeout) const;
  dds_entity_t get() const { return writer_.get(); }
  const TopicInfo& info() const { return info_; }

 private:
  const TopicInfo& info_;
  Topic topic_;
  Entity writer_;
  const ddsi_sertype* type_ = nullptr;
};

}  // namespace pom::node
