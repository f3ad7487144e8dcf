#include "dds.hpp"

#include "security.hpp"

namespace pom::node {

dds_return_t check(dds_return_t rc, const std::string& what) {
  if (rc < 0) throw DdsError(what + ": " + dds_strretcode(rc));
  return rc;
}

QosProfile qos_profile_from_string(const std::string& name) {
  if (name == "stream") return QosProfile::kStream;
  if (name == "latest") return QosProfile::kLatest;
  if (name == "events") return QosProfile::kEvents;
  if (name == "state") return QosProfile::kState;
  if (name == "health") return QosProfile::kHealth;
  throw DdsError("unknown QoS profile '" + name + "' (stream, latest, events, state, health)");
}

QosPtr make_qos(QosProfile p) {
  QosPtr q(dds_create_qos(), dds_delete_qos);
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
  switch (p) {
    case QosProfile::kStream:
    case QosProfile::kEvents:
      dds_qset_history(q.get(), DDS_HISTORY_KEEP_ALL, 0);
      // Bound what a slow reader can make the writer hold: keep-all blocks the writer instead.
      dds_qset_resource_limits(q.get(), 256, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
      break;
    case QosProfile::kLatest:
      dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 2);
      break;
    case QosProfile::kState:
      dds_qset_durability(q.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
      dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
      // Late joiners get durability_service history depth samples per key
      // (docs/architecture.md, Build).
      dds_qset_durability_service(q.get(), 0, DDS_HISTORY_KEEP_LAST, 1, DDS_LENGTH_UNLIMITED,
                                  DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
      // A stopping owner must not tell every view that all objects are gone: only explicit
      // removals dispose instances.
      dds_qset_writer_data_lifecycle(q.get(), false);
      break;
    case QosProfile::kHealth:
      dds_qset_reliability(q.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
      dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
      break;
  }
  return q;
}

namespace {
dds_entity_t create_participant(dds_domainid_t domain) {
  const auto& security = process_security();
  if (!security) {
    return check(dds_create_participant(domain, nullptr, nullptr),
                 "create participant on domain " + std::to_string(domain));
  }
  QosPtr q(dds_create_qos(), dds_delete_qos);
  add_security_properties(q.get(), *security);
  return check(dds_create_participant(domain, q.get(), nullptr),
               "create participant on domain " + std::to_string(domain) +
                   " with DDS Security identity '" + security->identity + "' of " + security->dir +
                   " (an expired, foreign or unsigned certificate or document?)");
}
}  // namespace

Participant::Participant(dds_domainid_t domain) : e_(create_participant(domain)), domain_(domain) {}

Topic::Topic(const Participant& p, const dds_topic_descriptor_t* desc, const std::string& name,
             QosProfile qos)
    : e_(check(dds_create_topic(p.get(), desc, name.c_str(), make_qos(qos).get(), nullptr),
               "create topic " + name)),
      desc_(desc),
      name_(name),
      qos_(qos) {}

WaitSet::WaitSet(const Participant& p)
    : ws_(check(dds_create_waitset(p.get()), "create waitset")),
      guard_(check(dds_create_guardcondition(p.get()), "create guard condition")) {
  check(dds_waitset_attach(ws_.get(), guard_.get(), 0), "attach guard condition");
}

void WaitSet::attach(dds_entity_t reader) {
  Entity cond(check(dds_create_readcondition(reader, DDS_ANY_STATE), "create read condition"));
  check(dds_waitset_attach(ws_.get(), cond.get(), reader), "attach read condition");
  conditions_.push_back(std::move(cond));
}

void WaitSet::trigger() { dds_set_guardcondition(guard_.get(), true); }

bool WaitSet::wait(std::chrono::milliseconds timeout) {
  const dds_return_t n = dds_waitset_wait(ws_.get(), nullptr, 0, DDS_MSECS(timeout.count()));
  check(n, "waitset wait");
  bool triggered = false;
  dds_read_guardcondition(guard_.get(), &triggered);
  if (triggered) dds_take_guardcondition(guard_.get(), &triggered);
  return n > 0;
}

}  // namespace pom::node
