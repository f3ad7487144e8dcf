#pragma once
// The topics of the node graph in one table: name, IDL type (its idlc descriptor), the QoS
// profile the graph uses for it, producers and consumers (docs/topics.md). Nodes make their
// topics from it by name (NodeContext::topic), generic tools (pom_record, pom_replay of a
// recording) look types up in it.

#include <string>
#include <vector>

#include "dds.hpp"
#include "pom.h"
#include "pom/memory/memory_update.hpp"

namespace pom::node {

//! Topic names of the graph.
namespace topics {
constexpr const char* kFrame = "pom/frame";
constexpr const char* kDetections = "pom/detections";
constexpr const char* kObservations = "pom/observations";
constexpr const char* kNarration = "pom/narration";
//! One update topic per writer role, so that DDS Security's permissions grant each role its own
//! topic (docs/security.md); the owner also checks that an update's role is its topic's.
constexpr const char* kMemoryUpdateReid = "pom/memory_update/reid";
constexpr const char* kMemoryUpdateRelations = "pom/memory_update/relations";
constexpr const char* kMemoryUpdateState = "pom/memory_update/state";
constexpr const char* kUpdateAck = "pom/update_ack";
constexpr const char* kObject = "pom/object";
constexpr const char* kFrameRecord = "pom/frame_record";
constexpr const char* kToolRequest = "pom/tool_request";
constexpr const char* kToolReply = "pom/tool_reply";
constexpr const char* kHealth = "pom/health";
constexpr const char* kOwner = "pom/owner";
constexpr const char* kSource = "pom/source";
}  // namespace topics

//! The update topic of writer role `r` (topics::kMemoryUpdate*).
const char* update_topic(Role r);

//! The idlc descriptor of message type T (specialised for every message of idl/pom.idl).
template <typename T>
const dds_topic_descriptor_t* descriptor_of();

struct TopicInfo {
  const char* name;                          //!< e.g. "pom/frame" (topics::kFrame)
  const dds_topic_descriptor_t* descriptor;  //!< idlc's, e.g. &pom_msgs_Frame_desc
  QosProfile qos;                            //!< the profile of the lossless graph
  const char* producers;                     //!< documentation only
  const char* consumers;
  bool keyed;  //!< has @key fields (instances, disposes)
  //! The IDL type name, "pom_msgs::Frame" (the descriptor's m_typename).
  std::string type_name() const { return descriptor->m_typename; }
  //! A fingerprint of the type's definition (FNV-1a 64 of idlc's XTypes TypeInformation, which
  //! holds the hashes of the type objects): it changes whenever the IDL of the type changes.
  //! Hex; "" when idlc generated no type information.
  std::string type_hash() const;
};

//! Every topic of the graph, in data-flow order.
const std::vector<TopicInfo>& topic_registry();

//! The entry of `name`; throws InputError listing the known topics when there is none.
const TopicInfo& find_topic(const std::string& name);

//! Parses "pom/frame,pom/narration" (or "all") into registry entries, in the order given,
//! without duplicates. Throws InputError naming an unknown topic.
std::vector<const TopicInfo*> parse_topic_list(const std::string& list);

//! Topic `name` of the registry on `p` with its profile; with `realtime`, a stream keeps only
//! the newest samples (QosProfile::kLatest). Throws InputError for an unknown name.
Topic make_topic(const Participant& p, const char* name, bool realtime = false);

//! The profile's name as the configs spell it ("stream", "state", ...).
const char* to_string(QosProfile p);

}  // namespace pom::node
