#include "pom/io/memory_json.hpp"

namespace pom {

nlohmann::ordered_json entry_to_json(const ObjectEntry& e) {
  nlohmann::ordered_json rel = nlohmann::ordered_json::array();
  for (const RelatedObject& r : e.related) {
    rel.push_back({{"relation", std::string(to_string(r.relation))}, {"id", r.other_id}});
  }
  return {
      {"id", e.id},
      {"category", e.category},
      {"state", std::string(to_string(e.state))},
      {"min", {e.box.min.x(), e.box.min.y(), e.box.min.z()}},
      {"max", {e.box.max.x(), e.box.max.y(), e.box.max.z()}},
      {"relations", rel},
      {"dynamic", e.dynamic},
      {"status", std::string(to_string(e.status))},
      {"carried", e.carried},
      {"observations", e.observation_count},
      {"category_votes", e.category_votes},
      {"first_seen_frame", e.first_seen_frame},
      {"last_seen_frame", e.last_seen_frame},
      {"features",
       {{"obj", e.obj_feat.model}, {"dino", e.dino_feat.model}, {"ctx", e.ctx_feat.model}}},
      {"revision", e.revision},
  };
}

std::string memory_to_json(const Memory& memory, int indent, bool include_tentative) {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const auto& [id, e] : memory.entries()) {
    if (e.status == TrackStatus::kTentative && !include_tentative) continue;
    list.push_back(entry_to_json(e));
  }
  return list.dump(indent);
}

}  // namespace pom
