#include "raw_dds.hpp"

#include <dds/ddsi/q_protocol.h>  // NN_STATUSINFO_DISPOSE
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <map>
#include <thread>

#include "pom/memory/errors.hpp"

namespace pom::node {

std::vector<std::uint8_t> serdata_bytes(const ddsi_serdata* d) {
  std::vector<std::uint8_t> out(ddsi_serdata_size(d));
  if (!out.empty()) ddsi_serdata_to_ser(d, 0, out.size(), out.data());
  return out;
}

const ddsi_sertype* domain_sertype(const Participant& p, const TopicInfo& info) {
  // Cyclone 0.10 has no dds_get_entity_sertype. Its sertypes are interned per domain (equal
  // types share one sertype, the one every topic, reader and writer of that type uses), and a
  // serdata names its sertype: so write one zeroed sample on a private topic of the same type,
  // take it back as a serdata from a reader in this participant (local delivery, nothing goes
  // on the network but the discovery of the private topic) and read its type.
  static std::atomic<int> sequence{0};
  const std::string name =
      "pom/_sertype_probe/" + std::to_string(::getpid()) + "/" + std::to_string(sequence++);
  Entity topic(check(dds_create_topic(p.get(), info.descriptor, name.c_str(), nullptr, nullptr),
                     "create probe topic " + name));
  const QosPtr qos = make_qos(QosProfile::kEvents);
  Entity reader(
      check(dds_create_reader(p.get(), topic.get(), qos.get(), nullptr), "create probe reader"));
  Entity writer(
      check(dds_create_writer(p.get(), topic.get(), qos.get(), nullptr), "create probe writer"));
  std::vector<std::uint8_t> zero(info.descriptor->m_size + 16, 0);
  for (int attempt = 0; attempt < 100; ++attempt) {
    check(dds_write(writer.get(), zero.data()), "write probe sample");
    for (int poll = 0; poll < 10; ++poll) {
      ddsi_serdata* d = nullptr;
      dds_sample_info_t si;
      if (check(dds_takecdr(reader.get(), &d, 1, &si, DDS_ANY_STATE), "take probe sample") == 1) {
        const ddsi_sertype* t = d->type;
        ddsi_serdata_unref(d);
        return t;  // stays alive: the caller's topic of this type holds a reference
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  throw DdsError(std::string("cannot find the sertype of ") + info.type_name());
}

SerdataPtr serdata_from_bytes(const ddsi_sertype* type, bool key, const std::uint8_t* bytes,
                              std::size_t size) {
  // Shorter than the encapsulation header is never valid (and Cyclone would read past it).
  if (size < 4) return nullptr;
  ddsrt_iovec_t iov;
  iov.iov_base = const_cast<std::uint8_t*>(bytes);
  iov.iov_len = static_cast<decltype(iov.iov_len)>(size);
  return SerdataPtr(ddsi_serdata_from_ser_iov(type, key ? SDK_KEY : SDK_DATA, 1, &iov, size));
}

namespace {

QosPtr recorder_qos(QosProfile profile) {
  QosPtr q = make_qos(profile);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_ALL, 0);
  return q;
}

}  // namespace

RawReader::RawReader(const Participant& p, const TopicInfo& info)
    : info_(info),
      topic_(p, info.descriptor, info.name, info.qos),
      reader_(check(dds_create_reader(p.get(), topic_.get(), recorder_qos(info.qos).get(), nullptr),
                    std::string("create reader on ") + info.name)),
      type_(domain_sertype(p, info)) {}

std::vector<std::uint8_t> RawReader::canonical_key(const ddsi_serdata* d) const {
  // Through a sample: the key as a writer serializes it for a dispose, whatever form the
  // reader holds it in (a data sample, or its instance's key in XCDR2).
  const dds_topic_descriptor_t* desc = info_.descriptor;
  void* sample = dds_alloc(desc->m_size);
  std::memset(sample, 0, desc->m_size);
  const bool ok = d->type ? ddsi_serdata_to_sample(d, sample, nullptr, nullptr)
                          : ddsi_serdata_untyped_to_sample(type_, d, sample, nullptr, nullptr);
  std::vector<std::uint8_t> out;
  if (ok) {
    SerdataPtr key(ddsi_serdata_from_sample(type_, SDK_KEY, sample));
    if (key) out = serdata_bytes(key.get());
  }
  dds_sample_free(sample, desc, DDS_FREE_ALL);
  if (out.empty()) throw DdsError(std::string("cannot serialize a key of ") + info_.type_name());
  return out;
}

int RawReader::take(const std::function<void(const RawSample&)>& on_sample) {
  constexpr std::uint32_t kBatch = 64;
  std::vector<RawSample> taken;
  // A disposal that arrives while samples of its instance are still unread is not a sample of
  // its own: DDS reports it as the instance state of those samples. Such disposals are added
  // after the samples taken now (their own time is not known).
  std::map<dds_instance_handle_t, std::vector<std::uint8_t>> disposed_with_data;
  for (;;) {
    ddsi_serdata* buf[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    const dds_return_t n = check(dds_takecdr(reader_.get(), buf, kBatch, infos, DDS_ANY_STATE),
                                 std::string("take from ") + info_.name);
    std::vector<SerdataPtr> held;
    for (dds_return_t i = 0; i < n; ++i) held.emplace_back(buf[i]);
    for (dds_return_t i = 0; i < n; ++i) {
      const dds_sample_info_t& si = infos[i];
      const bool disposed = si.instance_state == DDS_IST_NOT_ALIVE_DISPOSED && info_.keyed;
      RawSample s;
      s.source_time = si.source_timestamp;
      if (si.valid_data) {
        s.bytes = serdata_bytes(buf[i]);
        if (disposed)
          disposed_with_data[si.instance_handle] = canonical_key(buf[i]);
        else
          disposed_with_data.erase(si.instance_handle);
      } else if (disposed) {
        // (A keyless topic has one instance, "disposed" when its writer goes: not an event.)
        s.dispose = true;
        s.bytes = canonical_key(buf[i]);
        disposed_with_data.erase(si.instance_handle);
      } else {
        continue;  // NOT_ALIVE_NO_WRITERS: the writer went away, not something to replay
      }
      taken.push_back(std::move(s));
    }
    if (n < dds_return_t(kBatch)) break;
  }
  // A take returns the samples of a keyed topic instance by instance; put them back in the
  // order they were written (source timestamps; stable, so ties keep the take order). DDS
  // orders the samples of one instance, not those of different instances.
  std::stable_sort(taken.begin(), taken.end(), [](const RawSample& a, const RawSample& b) {
    return a.source_time < b.source_time;
  });
  for (auto& [ih, key] : disposed_with_data) {
    RawSample s;
    s.dispose = true;
    s.bytes = std::move(key);
    s.source_time = dds_time();
    taken.push_back(std::move(s));
  }
  for (const RawSample& s : taken) on_sample(s);
  return int(taken.size());
}

namespace {

QosPtr replay_qos(QosProfile profile) {
  QosPtr q = make_qos(profile);
  // Every recorded sample must reach the readers, also the older revisions of a keyed instance
  // (a keep-last writer would drop a superseded sample that still needs a retransmission).
  // History is not a requested/offered policy; late joiners of a transient-local topic still
  // get the durability_service depth per instance.
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_ALL, 0);
  // A replay publishes the disposals the recording holds and no others: deleting the writer at
  // the end must not dispose the instances still alive.
  dds_qset_writer_data_lifecycle(q.get(), false);
  return q;
}

}  // namespace

RawWriter::RawWriter(const Participant& p, const TopicInfo& info) : RawWriter(p, info, info.qos) {}

RawWriter::RawWriter(const Participant& p, const TopicInfo& info, QosProfile qos)
    : info_(info),
      topic_(p, info.descriptor, info.name, qos),
      writer_(check(dds_create_writer(p.get(), topic_.get(), replay_qos(qos).get(), nullptr),
                    std::string("create writer on ") + info.name)),
      type_(domain_sertype(p, info)) {}

void RawWriter::write(const std::uint8_t* bytes, std::size_t size, bool dispose) {
  SerdataPtr d = serdata_from_bytes(type_, dispose, bytes, size);
  if (!d) {
    throw InputError(std::string("the ") + std::to_string(size) + " bytes are not a valid " +
                     (dispose ? "key of " : "serialization of ") + info_.type_name());
  }
  if (!dispose) {
    // dds_writecdr consumes the reference (and sets the timestamp and status to a write).
    check(dds_writecdr(writer_.get(), d.release()), std::string("write to ") + info_.name);
  } else {
    d->statusinfo = NN_STATUSINFO_DISPOSE;
    d->timestamp.v = dds_time();
    // dds_forwardcdr keeps the status (dispose) the serdata carries; it consumes the reference.
    check(dds_forwardcdr(writer_.get(), d.release()), std::string("dispose on ") + info_.name);
  }
}

std::vector<std::uint8_t> RawWriter::serialize(const void* sample) const {
  SerdataPtr d(ddsi_serdata_from_sample(type_, SDK_DATA, sample));
  if (!d) throw InputError(std::string("cannot serialize a ") + info_.type_name());
  return serdata_bytes(d.get());
}

std::vector<std::uint8_t> RawWriter::serialize_key(const void* sample) const {
  SerdataPtr d(ddsi_serdata_from_sample(type_, SDK_KEY, sample));
  if (!d) throw InputError(std::string("cannot serialize the key of a ") + info_.type_name());
  return serdata_bytes(d.get());
}

bool RawWriter::deserialize(const std::uint8_t* bytes, std::size_t size, void* sample) const {
  SerdataPtr d = serdata_from_bytes(type_, false, bytes, size);
  return d && ddsi_serdata_to_sample(d.get(), sample, nullptr, nullptr);
}

bool RawWriter::valid(const std::uint8_t* bytes, std::size_t size, bool key) const {
  SerdataPtr d = serdata_from_bytes(type_, key, bytes, size);
  if (!d) return false;
  if (key) return true;
  const dds_topic_descriptor_t* desc = info_.descriptor;
  void* sample = dds_alloc(desc->m_size);
  std::memset(sample, 0, desc->m_size);
  const bool ok = ddsi_serdata_to_sample(d.get(), sample, nullptr, nullptr);
  dds_sample_free(sample, desc, DDS_FREE_ALL);
  return ok;
}

int RawWriter::matched() const {
  dds_publication_matched_status_t st{};
  dds_get_publication_matched_status(writer_.get(), &st);
  return int(st.current_count);
}

bool RawWriter::wait_for_readers(int n, std::chrono::milliseconds timeout) const {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (matched() < n) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

bool RawWriter::wait_for_acks(std::chrono::milliseconds timeout) const {
  return dds_wait_for_acks(writer_.get(), DDS_MSECS(timeout.count())) == DDS_RETCODE_OK;
}

}  // namespace pom::node
