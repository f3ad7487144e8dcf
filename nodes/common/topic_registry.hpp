#pragma once
// The topics of the node graph in one table: name, IDL type (its idlc descriptor), the QoS
// profile the graph uses for it, producers and consumers. Generic tools (pom_record,
// pom_replay of a recording) look topics up here instead of hard-coding types; nodes keep using
// topics:: names and the profiles written in their mains, which must agree with this table.

#include <string>
#include <vector>

#include "dds.hpp"
#include "pom.h"

namespace pom::node {

struct TopicInfo {
  const char* name;                          //!< e.g. "pom/frame" (topics:: in node.hpp)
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

//! The profile's name as the configs spell it ("stream", "state", ...).
const char* to_string(QosProfile p);

}  // namespace pom::node
