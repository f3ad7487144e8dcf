#include "pom/memory/object_entry.hpp"

#include <string>

#include "pom/memory/errors.hpp"

namespace pom {

std::string_view to_string(ObjectState s) {
  switch (s) {
    case ObjectState::kNormal:
      return "normal";
    case ObjectState::kOpen:
      return "open";
    case ObjectState::kClose:
      return "close";
    case ObjectState::kInHand:
      return "in hand";
  }
  return "normal";
}

ObjectState object_state_from_string(std::string_view s) {
  if (s == "normal") return ObjectState::kNormal;
  if (s == "open") return ObjectState::kOpen;
  if (s == "close" || s == "closed") return ObjectState::kClose;
  if (s == "in hand" || s == "in_hand") return ObjectState::kInHand;
  throw InputError("unknown object state '" + std::string(s) +
                   "' (expected normal, open, close or in hand)");
}

std::string_view to_string(TrackStatus s) {
  switch (s) {
    case TrackStatus::kTentative:
      return "tentative";
    case TrackStatus::kConfirmed:
      return "confirmed";
    case TrackStatus::kAbsent:
      return "absent";
  }
  return "confirmed";
}

TrackStatus track_status_from_string(std::string_view s) {
  if (s == "tentative") return TrackStatus::kTentative;
  if (s == "confirmed") return TrackStatus::kConfirmed;
  if (s == "absent") return TrackStatus::kAbsent;
  throw InputError("unknown track status '" + std::string(s) +
                   "' (expected tentative, confirmed or absent)");
}

std::string_view to_string(Relation r) {
  switch (r) {
    case Relation::kOn:
      return "on";
    case Relation::kUphold:
      return "uphold";
    case Relation::kIn:
      return "in";
    case Relation::kContain:
      return "contain";
  }
  return "on";
}

Relation relation_from_string(std::string_view s) {
  if (s == "on") return Relation::kOn;
  if (s == "uphold") return Relation::kUphold;
  if (s == "in") return Relation::kIn;
  if (s == "contain") return Relation::kContain;
  throw InputError("unknown relation '" + std::string(s) +
                   "' (expected on, uphold, in or contain)");
}

Relation inverse(Relation r) {
  switch (r) {
    case Relation::kOn:
      return Relation::kUphold;
    case Relation::kUphold:
      return Relation::kOn;
    case Relation::kIn:
      return Relation::kContain;
    case Relation::kContain:
      return Relation::kIn;
  }
  return r;
}

void ObjectEntry::update_category() {
  int best = -1;
  const std::string* best_name = nullptr;
  for (const auto& [name, votes] : category_votes) {  // map order: smaller name first
    if (votes > best) {
      best = votes;
      best_name = &name;
    }
  }
  if (best_name == nullptr) return;
  const auto current = category_votes.find(category);
  if (current != category_votes.end() && current->second == best) return;  // incumbent keeps ties
  category = *best_name;
}

}  // namespace pom
