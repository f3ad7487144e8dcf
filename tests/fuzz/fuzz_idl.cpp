// libFuzzer target: IDL samples as they arrive from the bus or a recording. The first byte picks
// a topic of the registry; the rest is a serialized sample (encapsulation header + CDR) that
// Cyclone validates (serdata_from_bytes) and deserializes, and the node runtime converts into the
// engine's types (nodes/common/convert.hpp). The only allowed refusal of a valid stream is an
// InputError; a crash, a sanitizer report or another exception is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "convert.hpp"
#include "pom/memory/errors.hpp"
#include "raw_dds.hpp"
#include "topic_registry.hpp"

namespace {

using namespace pom::node;

struct Types {
  Participant participant;
  std::vector<Topic> topics;  // keep the sertypes alive
  std::vector<const ddsi_sertype*> sertypes;
  Types()
      : participant(
            int(std::strtol(std::getenv("POM_FUZZ_DOMAIN") ? std::getenv("POM_FUZZ_DOMAIN") : "229",
                            nullptr, 10))) {
    for (const TopicInfo& t : topic_registry()) {
      topics.push_back(make_topic(participant, t.name));
      sertypes.push_back(domain_sertype(participant, t));
    }
  }
};

const Types& types() {
  static const Types t;
  return t;
}

template <typename Msg, typename F>
void convert(const ddsi_serdata* d, const dds_topic_descriptor_t* desc, F&& f) {
  void* sample = dds_alloc(desc->m_size);  // zeroed
  if (ddsi_serdata_to_sample(d, sample, nullptr, nullptr)) {
    try {
      f(*static_cast<const Msg*>(sample));
    } catch (const pom::InputError&) {
    }
  }
  dds_sample_free(sample, desc, DDS_FREE_ALL);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // The repository's loopback configuration, unless the caller chose one.
  setenv("CYCLONEDDS_URI", "file://" POM_SOURCE_DIR "/config/dds.xml", 0);
  (void)types();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const Types& t = types();
  const std::size_t k = data[0] % t.sertypes.size();
  const TopicInfo& info = topic_registry()[k];
  const SerdataPtr d = serdata_from_bytes(t.sertypes[k], false, data + 1, size - 1);
  if (!d) return 0;  // Cyclone refused the stream
  const std::string name = info.name;
  const dds_topic_descriptor_t* desc = info.descriptor;
  if (name == topics::kFrame) {
    convert<pom_msgs_Frame>(d.get(), desc, [](const auto& m) { (void)from_msg(m); });
  } else if (name == topics::kDetections) {
    convert<pom_msgs_Detections>(d.get(), desc, [](const auto& m) {
      const std::vector<pom::Detection> dets = from_msg(m.items, 0, 0);
      check_mask_boxes(dets, 64, 48);
    });
  } else if (name == topics::kObservations) {
    convert<pom_msgs_Observations>(d.get(), desc, [](const auto& m) { (void)from_msg(m); });
  } else if (info.descriptor == &pom_msgs_MemoryUpdate_desc) {
    convert<pom_msgs_MemoryUpdate>(d.get(), desc, [](const auto& m) { (void)from_msg(m); });
  } else if (name == topics::kObject) {
    convert<pom_msgs_ObjectEntry>(d.get(), desc, [](const auto& m) { (void)from_msg(m); });
  } else if (name == topics::kFrameRecord) {
    convert<pom_msgs_FrameRecord>(d.get(), desc, [](const auto& m) { (void)from_msg(m); });
  } else {
    convert<char>(d.get(), desc, [](const auto&) {});  // deserialized and freed
  }
  return 0;
}
