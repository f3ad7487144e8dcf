#pragma once
// RAII over Cyclone DDS's C API: participant, topic, reader, writer, waitset, QoS profiles by
// name. Every entity is deleted with its owner; errors become pom::node::DdsError naming the
// call and Cyclone's message.

#include <dds/dds.h>

#include <chrono>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace pom::node {

class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! Throws DdsError when `rc` is a DDS error code.
dds_return_t check(dds_return_t rc, const std::string& what);

//! A DDS entity handle deleted on destruction.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t h) : h_(h) {}
  ~Entity() { reset(); }
  Entity(Entity&& o) noexcept : h_(o.h_) { o.h_ = 0; }
  Entity& operator=(Entity&& o) noexcept {
    if (this != &o) {
      reset();
      h_ = o.h_;
      o.h_ = 0;
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  dds_entity_t get() const { return h_; }
  void reset() {
    if (h_ > 0) dds_delete(h_);
    h_ = 0;
  }

 private:
  dds_entity_t h_ = 0;
};

//! QoS profiles, by name in configs:
//!  - "stream": reliable, volatile, keep-all (lossless streams: frames, observations)
//!  - "latest": reliable, volatile, keep-last 2 (realtime streams: the newest wins)
//!  - "events": reliable, volatile, keep-all (updates, acks, narrations)
//!  - "state": reliable, transient-local, keep-last 1 per key (the replicated memory)
//!  - "health": best effort, volatile, keep-last 1
enum class QosProfile { kStream, kLatest, kEvents, kState, kHealth };
QosProfile qos_profile_from_string(const std::string& name);
using QosPtr = std::unique_ptr<dds_qos_t, void (*)(dds_qos_t*)>;
QosPtr make_qos(QosProfile p);

class Participant {
 public:
  explicit Participant(dds_domainid_t domain);
  dds_entity_t get() const { return e_.get(); }
  dds_domainid_t domain() const { return domain_; }

 private:
  Entity e_;
  dds_domainid_t domain_;
};

class Topic {
 public:
  Topic(const Participant& p, const dds_topic_descriptor_t* desc, const std::string& name,
        QosProfile qos);
  dds_entity_t get() const { return e_.get(); }
  const std::string& name() const { return name_; }
  const dds_topic_descriptor_t* descriptor() const { return desc_; }
  QosProfile qos() const { return qos_; }

 private:
  Entity e_;
  const dds_topic_descriptor_t* desc_;
  std::string name_;
  QosProfile qos_;
};

template <typename T>
class Writer {
 public:
  Writer(const Participant& p, const Topic& t)
      : e_(check(dds_create_writer(p.get(), t.get(), make_qos(t.qos()).get(), nullptr),
                 "create writer on " + t.name())),
        topic_(t.name()) {}
  void write(const T& sample) const { check(dds_write(e_.get(), &sample), "write " + topic_); }
  //! Disposes the instance whose key `sample` carries (keyed topics).
  void dispose(const T& sample) const {
    check(dds_dispose(e_.get(), &sample), "dispose on " + topic_);
  }
  //! Number of matched readers.
  int matched() const {
    dds_publication_matched_status_t st{};
    dds_get_publication_matched_status(e_.get(), &st);
    return int(st.current_count);
  }
  //! Waits until `n` readers are matched or the timeout passes.
  bool wait_for_readers(int n, std::chrono::milliseconds timeout) const;
  dds_entity_t get() const { return e_.get(); }

 private:
  Entity e_;
  std::string topic_;
};

template <typename T>
class Reader {
 public:
  Reader(const Participant& p, const Topic& t)
      : e_(check(dds_create_reader(p.get(), t.get(), make_qos(t.qos()).get(), nullptr),
                 "create reader on " + t.name())),
        topic_(t.name()) {}
  //! Takes up to `max` samples and calls on_data(sample, info) for each valid one and
  //! on_dispose(sample, info) (key fields only) for disposed instances. Returns the count.
  template <typename OnData, typename OnDispose>
  int take(OnData on_data, OnDispose on_dispose, int max = 64) const {
    return take_states(on_data, on_dispose, DDS_IST_NOT_ALIVE_DISPOSED, max);
  }
  //! As take(), but on_gone(sample, info) (key fields only) is called for every instance that
  //! is no longer alive: disposed, or left without writers (they were deleted, or their
  //! process died and its lease expired).
  template <typename OnData, typename OnGone>
  int take_alive(OnData on_data, OnGone on_gone, int max = 64) const {
    return take_states(on_data, on_gone, DDS_IST_NOT_ALIVE_DISPOSED | DDS_IST_NOT_ALIVE_NO_WRITERS,
                       max);
  }
  template <typename OnData>
  int take(OnData on_data, int max = 64) const {
    return take(
        on_data, [](const T&, const dds_sample_info_t&) {}, max);
  }
  //! Takes up to `max` samples and calls on_batch(samples) once with the valid ones, still
  //! Cyclone's (no copy; valid only during the call), so that a node can pick one of them
  //! (realtime: the newest). Returns the count taken.
  template <typename OnBatch>
  int take_all(OnBatch on_batch, int max = 64) const {
    std::vector<void*> samples(static_cast<std::size_t>(max), nullptr);
    std::vector<dds_sample_info_t> infos(static_cast<std::size_t>(max));
    const dds_return_t n =
        dds_take(e_.get(), samples.data(), infos.data(), std::size_t(max), std::uint32_t(max));
    check(n, "take from " + topic_);
    std::vector<const T*> valid;
    for (int i = 0; i < n; ++i) {
      if (infos[std::size_t(i)].valid_data)
        valid.push_back(static_cast<const T*>(samples[std::size_t(i)]));
    }
    if (n > 0) {
      // The loan goes back even when on_batch throws.
      struct Loan {
        dds_entity_t r;
        std::vector<void*>& s;
        dds_return_t n;
        ~Loan() { dds_return_loan(r, s.data(), n); }
      } loan{e_.get(), samples, n};
      on_batch(valid);
    }
    return n;
  }
  dds_entity_t get() const { return e_.get(); }
  const std::string& topic() const { return topic_; }

 private:
  template <typename OnData, typename OnGone>
  int take_states(OnData& on_data, OnGone& on_gone, std::uint32_t gone_states, int max) const {
    std::vector<void*> samples(static_cast<std::size_t>(max), nullptr);
    std::vector<dds_sample_info_t> infos(static_cast<std::size_t>(max));
    const dds_return_t n =
        dds_take(e_.get(), samples.data(), infos.data(), std::size_t(max), std::uint32_t(max));
    check(n, "take from " + topic_);
    for (int i = 0; i < n; ++i) {
      const T& s = *static_cast<const T*>(samples[std::size_t(i)]);
      const dds_sample_info_t& info = infos[std::size_t(i)];
      if (info.valid_data) on_data(s, info);
      // A disposal can also arrive as the instance state of an unread data sample.
      if (std::uint32_t(info.instance_state) & gone_states) on_gone(s, info);
    }
    if (n > 0) dds_return_loan(e_.get(), samples.data(), n);
    return n;
  }

  Entity e_;
  std::string topic_;
};

//! Waits on readers' data and a guard condition (stop / wake-up).
class WaitSet {
 public:
  explicit WaitSet(const Participant& p);
  //! Wakes when `reader` has unread data.
  void attach(dds_entity_t reader);
  //! Wakes wait() from another thread or a signal handler.
  void trigger();
  //! Returns false on timeout.
  bool wait(std::chrono::milliseconds timeout);

 private:
  Entity ws_, guard_;
  std::vector<Entity> conditions_;
};

template <typename T>
bool Writer<T>::wait_for_readers(int n, std::chrono::milliseconds timeout) const {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (matched() < n) {
    if (std::chrono::steady_clock::now() > end) return false;
    dds_sleepfor(DDS_MSECS(10));
  }
  return true;
}

}  // namespace pom::node
