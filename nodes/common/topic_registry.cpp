#include "topic_registry.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "node.hpp"
#include "pom/memory/errors.hpp"

namespace pom::node {

#define POM_MESSAGE(T)                               \
  template <>                                        \
  const dds_topic_descriptor_t* descriptor_of<T>() { \
    return &T##_desc;                                \
  }
POM_MESSAGE(pom_msgs_Frame)
POM_MESSAGE(pom_msgs_Detections)
POM_MESSAGE(pom_msgs_Observations)
POM_MESSAGE(pom_msgs_Narration)
POM_MESSAGE(pom_msgs_MemoryUpdate)
POM_MESSAGE(pom_msgs_UpdateAck)
POM_MESSAGE(pom_msgs_ObjectEntry)
POM_MESSAGE(pom_msgs_FrameRecord)
POM_MESSAGE(pom_msgs_Health)
POM_MESSAGE(pom_msgs_ToolRequest)
POM_MESSAGE(pom_msgs_ToolReply)
POM_MESSAGE(pom_msgs_Claim)
#undef POM_MESSAGE

std::string TopicInfo::type_hash() const {
  if (!(descriptor->m_flagset & DDS_TOPIC_XTYPES_METADATA) || !descriptor->type_information.data)
    return "";
  std::uint64_t h = 1469598103934665603ull;
  for (std::uint32_t i = 0; i < descriptor->type_information.sz; ++i) {
    h = (h ^ descriptor->type_information.data[i]) * 1099511628211ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

const char* update_topic(Role r) {
  switch (r) {
    case Role::kReid:
      return topics::kMemoryUpdateReid;
    case Role::kRelations:
      return topics::kMemoryUpdateRelations;
    case Role::kState:
      return topics::kMemoryUpdateState;
  }
  return topics::kMemoryUpdateReid;  // unreachable: every role is listed
}

const std::vector<TopicInfo>& topic_registry() {
  // docs/topics.md explains each row.
  static const std::vector<TopicInfo> table = {
      {topics::kFrame, &pom_msgs_Frame_desc, QosProfile::kStream, "sensor source (replay, sim)",
       "detector, lifting, reid", false},
      {topics::kDetections, &pom_msgs_Detections_desc, QosProfile::kStream, "detector", "lifting",
       false},
      {topics::kObservations, &pom_msgs_Observations_desc, QosProfile::kStream, "lifting", "reid",
       false},
      {topics::kNarration, &pom_msgs_Narration_desc, QosProfile::kEvents, "sensor source, narrator",
       "vlm_state", false},
      {topics::kMemoryUpdateReid, &pom_msgs_MemoryUpdate_desc, QosProfile::kEvents, "reid",
       "memory_owner", false},
      {topics::kMemoryUpdateRelations, &pom_msgs_MemoryUpdate_desc, QosProfile::kEvents,
       "relations", "memory_owner", false},
      {topics::kMemoryUpdateState, &pom_msgs_MemoryUpdate_desc, QosProfile::kEvents, "vlm_state",
       "memory_owner", false},
      {topics::kUpdateAck, &pom_msgs_UpdateAck_desc, QosProfile::kEvents, "memory_owner",
       "reid, relations, replay", false},
      {topics::kObject, &pom_msgs_ObjectEntry_desc, QosProfile::kState, "memory_owner",
       "reid, relations, vlm_state, tool_server, viewers", true},
      {topics::kFrameRecord, &pom_msgs_FrameRecord_desc, QosProfile::kEvents, "memory_owner",
       "tool_server, viewers", false},
      {topics::kHealth, &pom_msgs_Health_desc, QosProfile::kHealth, "every node", "monitors",
       false},
      {topics::kToolRequest, &pom_msgs_ToolRequest_desc, QosProfile::kEvents, "agents, clients",
       "tool_server", false},
      {topics::kToolReply, &pom_msgs_ToolReply_desc, QosProfile::kEvents, "tool_server",
       "agents, clients", false},
      {topics::kOwner, &pom_msgs_Claim_desc, QosProfile::kState, "memory_owner",
       "every reader of pom/object or pom/update_ack, memory owners, monitors", true},
      {topics::kSource, &pom_msgs_Claim_desc, QosProfile::kState, "replay", "replays, monitors",
       true},
  };
  return table;
}

const TopicInfo& find_topic(const std::string& name) {
  for (const TopicInfo& t : topic_registry()) {
    if (name == t.name) return t;
  }
  std::ostringstream known;
  for (const TopicInfo& t : topic_registry()) known << " " << t.name;
  throw InputError("unknown topic '" + name + "' (known:" + known.str() + ")");
}

std::vector<const TopicInfo*> parse_topic_list(const std::string& list) {
  std::vector<const TopicInfo*> out;
  if (list == "all") {
    for (const TopicInfo& t : topic_registry()) out.push_back(&t);
    return out;
  }
  std::stringstream in(list);
  std::string name;
  while (std::getline(in, name, ',')) {
    if (name.empty()) continue;
    const TopicInfo* t = &find_topic(name);
    if (std::find(out.begin(), out.end(), t) == out.end()) out.push_back(t);
  }
  if (out.empty()) throw InputError("empty topic list '" + list + "'");
  return out;
}

const char* to_string(QosProfile p) {
  switch (p) {
    case QosProfile::kStream:
      return "stream";
    case QosProfile::kLatest:
      return "latest";
    case QosProfile::kEvents:
      return "events";
    case QosProfile::kState:
      return "state";
    case QosProfile::kHealth:
      return "health";
  }
  return "?";
}

Topic make_topic(const Participant& p, const char* name, bool realtime) {
  const TopicInfo& info = find_topic(name);
  QosProfile qos = info.qos;
  if (realtime && qos == QosProfile::kStream) qos = QosProfile::kLatest;
  return Topic(p, info.descriptor, name, qos);
}

}  // namespace pom::node
