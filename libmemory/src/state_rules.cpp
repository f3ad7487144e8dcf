#include "pom/memory/state_rules.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <sstream>
#include <tuple>

#include "pom/memory/errors.hpp"
#include "pom/memory/limits.hpp"

namespace pom {
namespace {

const std::map<std::string, ObjectState>& rules() {
  static const std::map<std::string, ObjectState> r = {
      {"pick", ObjectState::kInHand}, {"take", ObjectState::kInHand},
      {"grab", ObjectState::kInHand}, {"lift", ObjectState::kInHand},
      {"hold", ObjectState::kInHand}, {"carry", ObjectState::kInHand},
      {"put", ObjectState::kNormal},  {"place", ObjectState::kNormal},
      {"drop", ObjectState::kNormal}, {"leave", ObjectState::kNormal},
      {"open", ObjectState::kOpen},   {"close", ObjectState::kClose},
      {"shut", ObjectState::kClose},
  };
  return r;
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// "picks" -> "pick", "closes" -> "close", "places" -> "place", "carries" -> "carry".
std::string base_verb(std::string v) {
  v = lower(v);
  if (rules().count(v)) return v;
  if (v.size() > 3 && v.compare(v.size() - 3, 3, "ies") == 0)
    return v.substr(0, v.size() - 3) + "y";
  if (v.size() > 1 && v.back() == 's' && rules().count(v.substr(0, v.size() - 1)))
    return v.substr(0, v.size() - 1);
  if (v.size() > 2 && v.compare(v.size() - 2, 2, "es") == 0) return v.substr(0, v.size() - 2);
  return v;
}

std::string singular(const std::string& w) {
  if (w.size() > 3 && w.compare(w.size() - 3, 3, "ies") == 0)
    return w.substr(0, w.size() - 3) + "y";
  if (w.size() > 1 && w.back() == 's' && w[w.size() - 2] != 's') return w.substr(0, w.size() - 1);
  return w;
}

}  // namespace

void check_narration(const Narration& n, const std::string& where) {
  if (n.objects.size() > kMaxActionObjects) {
    throw InputError(where + ": " + std::to_string(n.objects.size()) + " object nouns (at most " +
                     std::to_string(kMaxActionObjects) + ")");
  }
  for (std::size_t i = 0; i < n.objects.size(); ++i) {
    check_category(n.objects[i], where + ": object noun " + std::to_string(i));
  }
  if (n.object_ids.size() > kMaxActionObjects) {
    throw InputError(where + ": " + std::to_string(n.object_ids.size()) + " object ids (at most " +
                     std::to_string(kMaxActionObjects) + ")");
  }
}

Narration parse_narration(const std::string& text) {
  Narration n;
  n.text = text;
  std::istringstream in(text);
  std::vector<std::string> words;
  for (std::string w; in >> w;) {
    w.erase(std::remove_if(w.begin(), w.end(), [](char c) { return c == ',' || c == '.'; }),
            w.end());
    if (!w.empty()) words.push_back(w);
  }
  std::size_t i = 0;
  while (i < words.size() && (words[i][0] == '#' || words[i] == "C" || words[i] == "c")) ++i;
  if (i < words.size()) n.verb = base_verb(words[i++]);
  for (; i < words.size(); ++i) {
    const std::string w = lower(words[i]);
    if ((w == "the" || w == "a" || w == "an") && i + 1 < words.size()) {
      n.objects.push_back(lower(words[i + 1]));
      ++i;
    }
  }
  return n;
}

Narration completed(const Narration& given) {
  Narration n = given;
  if (n.verb.empty() || n.objects.empty()) {
    const Narration p = parse_narration(n.text);
    if (n.verb.empty()) n.verb = p.verb;
    if (n.objects.empty()) n.objects = p.objects;
  }
  n.verb = base_verb(n.verb);
  return n;
}

std::optional<ObjectState> rule_state(const std::string& verb) {
  const auto rule = rules().find(base_verb(verb));
  if (rule == rules().end()) return std::nullopt;
  return rule->second;
}

bool names_category(const std::string& category, const std::string& noun) {
  const std::string c = lower(category), w = lower(noun);
  return c == w || singular(c) == singular(w);
}

std::vector<ObjectId> named_candidates(const Narration& given, const Memory& memory) {
  const Narration n = completed(given);
  std::vector<ObjectId> out;
  if (n.objects.empty()) return out;
  for (const auto& [id, e] : memory.entries()) {
    if (e.status != TrackStatus::kAbsent && names_category(e.category, n.objects.front())) {
      out.push_back(id);
    }
  }
  return out;
}

namespace {

// Whether `e` is on or in an object the noun names.
bool rests_on(const ObjectEntry& e, const std::string& receptacle, const Memory& memory) {
  if (receptacle.empty()) return false;
  for (const RelatedObject& r : e.related) {
    if (r.relation != Relation::kOn && r.relation != Relation::kIn) continue;
    const ObjectEntry* other = memory.find(r.other_id);
    if (other && names_category(other->category, receptacle)) return true;
  }
  return false;
}

}  // namespace

std::optional<ObjectId> associate_by_rules(const Narration& given, std::optional<ObjectState> to,
                                           const std::vector<ObjectId>& candidates,
                                           const Memory& memory) {
  const Narration n = completed(given);
  // The receptacle the narration names ("from the counter", "out of the fridge"), if any.
  const std::string receptacle = n.objects.size() >= 2 ? lower(n.objects[1]) : std::string();
  const bool pick = to == ObjectState::kInHand, put_down = to == ObjectState::kNormal;
  // Rank of a candidate, smaller is better: what the action can apply to first (a pick takes an
  // object not in hand yet, a put-down one in hand or moving with the camera); then the likely
  // one: for a pick, one moving with the camera already (lifted) or resting on or in the
  // receptacle the narration names; for a put-down, one moving with the camera (carried) before
  // one only marked in hand; for open / close, one on or in the named receptacle. Then confirmed
  // before tentative, seen most recently, nearest to the optical axis at its last observation
  // (the wearer looks at what they handle), nearest to that camera. Everything comes from the
  // entries, so a replica without frames decides as the owner does.
  auto rank = [&](const ObjectEntry& e) {
    const bool in_hand = e.state == ObjectState::kInHand;
    const bool fits = pick ? !in_hand : put_down ? in_hand || e.carried : true;
    const bool on_receptacle = rests_on(e, receptacle, memory);
    const bool likely = pick ? e.carried || on_receptacle : put_down ? e.carried : on_receptacle;
    const Eigen::Vector3d& c = e.seen_from_camera;
    const double off_axis = c.z() > 0 ? std::hypot(c.x(), c.y()) / c.z() : 1e9;
    return std::make_tuple(!fits, !likely, e.status != TrackStatus::kConfirmed, -e.last_seen_frame,
                           off_axis, c.norm(), e.id);
  };
  const ObjectEntry* best = nullptr;
  for (ObjectId id : candidates) {
    const ObjectEntry* e = memory.find(id);
    if (e && (!best || rank(*e) < rank(*best))) best = e;
  }
  if (!best) return std::nullopt;
  return best->id;
}

std::optional<ObjectId> named_receptacle(const Narration& given, ObjectId target,
                                         const Memory& memory) {
  const Narration n = completed(given);
  const ObjectEntry* e = memory.find(target);
  if (!e || n.objects.size() < 2) return std::nullopt;
  for (const RelatedObject& r : e->related) {
    if (r.relation != Relation::kOn && r.relation != Relation::kIn) continue;
    const ObjectEntry* other = memory.find(r.other_id);
    if (other && names_category(other->category, n.objects[1])) return other->id;
  }
  return std::nullopt;
}

std::optional<std::pair<ObjectId, ObjectState>> state_from_narration(const Narration& given,
                                                                     const Memory& memory) {
  const Narration n = completed(given);
  const std::optional<ObjectState> to = rule_state(n.verb);
  if (!to || n.objects.empty()) return std::nullopt;
  const auto id = associate_by_rules(n, *to, named_candidates(n, memory), memory);
  if (!id) return std::nullopt;
  return std::make_pair(*id, *to);
}

std::optional<ActionDecision> decide_by_rules(const Narration& given, const Memory& memory) {
  const Narration n = completed(given);
  const std::optional<ObjectState> to = rule_state(n.verb);
  if (!to) return std::nullopt;
  ActionDecision d;
  d.state = *to;
  if (!n.object_ids.empty()) {
    // The agent acted on these (Appendix D): no association; nothing checks the outcome here.
    for (ObjectId id : n.object_ids) {
      if (!memory.find(id)) return std::nullopt;
    }
    d.object_ids = n.object_ids;
    d.decided_by = ActionSource::kAgent;
    d.success = ActionSuccess::kAssumed;
    return d;
  }
  const auto change = state_from_narration(n, memory);
  if (!change) return std::nullopt;
  d.object_ids = {change->first};
  if (const auto r = named_receptacle(n, change->first, memory)) d.object_ids.push_back(*r);
  return d;
}

MemoryUpdate action_update(const Narration& given, const ActionDecision& d, const Memory& memory) {
  const Narration n = completed(given);
  MemoryUpdate u;
  u.update_id = make_update_id(Role::kState, n.frame, n.stamp);
  u.role = Role::kState;
  u.base_version = memory.version();
  if (d.object_ids.empty()) return u;
  const ObjectEntry* e = memory.find(d.object_ids.front());
  if (e && e->state != d.state && d.success != ActionSuccess::kNo) {
    MemoryOp op;
    op.kind = OpKind::kSetState;
    op.object_id = e->id;
    op.base_revision = e->revision;
    op.state = d.state;
    u.ops.push_back(op);
  }
  MemoryOp rec;
  rec.kind = OpKind::kRecordAction;
  rec.object_id = d.object_ids.front();
  ActionRecord& a = rec.action;
  a.stamp = n.stamp;
  a.frame = n.frame;
  a.verb = n.verb.empty() ? std::string("?") : n.verb.substr(0, kMaxActionVerb);
  a.state = d.state;
  a.object_ids = d.object_ids;
  // Bounded as the owner requires; a longer narration is cut, not refused.
  a.narration = n.text.substr(0, kMaxActionText);
  a.decided_by = d.decided_by;
  a.state_by = d.state_by;
  a.success = d.success;
  u.ops.push_back(std::move(rec));
  return u;
}

MemoryUpdate state_update_from_narration(const Narration& n, const Memory& memory) {
  const std::optional<ActionDecision> d = decide_by_rules(n, memory);
  return action_update(n, d ? *d : ActionDecision{}, memory);
}

void InitialStateConfig::validate() const {
  for (std::size_t i = 0; i < starts_closed.size(); ++i) {
    check_category(starts_closed[i], "state.starts_closed item " + std::to_string(i));
  }
}

std::optional<MemoryUpdate> initial_state_update(const ObjectEntry& e,
                                                 const InitialStateConfig& config,
                                                 std::uint64_t base_version) {
  if (e.status != TrackStatus::kConfirmed || e.state != ObjectState::kNormal) return std::nullopt;
  const bool closed =
      std::any_of(config.starts_closed.begin(), config.starts_closed.end(),
                  [&](const std::string& c) { return names_category(e.category, c); });
  if (!closed) return std::nullopt;
  MemoryUpdate u;
  u.update_id = make_update_id(Role::kState, e.first_seen_frame, e.first_seen_stamp,
                               "initial-" + std::to_string(e.id));
  u.role = Role::kState;
  u.base_version = base_version;
  MemoryOp op;
  op.kind = OpKind::kSetState;
  op.object_id = e.id;
  op.base_revision = e.revision;
  op.state = ObjectState::kClose;
  u.ops.push_back(op);
  return u;
}

}  // namespace pom
