#pragma once
// STATE from action narrations (Appendix D) with built-in rules, the default backend of the
// VLM state updater: the verb of a LaViLa-style narration ("#C C picks the mug from the
// counter") sets the STATE of the object it names: pick/take/grab/lift/hold -> in hand;
// put/place/drop/leave -> normal; open -> open; close/shut -> close. The object is the memory
// object of that category the action can apply to (a pick: one not in hand yet; a put-down: one
// in hand or moving with the camera), and of those the likely one (a pick: one already moving
// with the camera or resting on / in the receptacle the narration names second, "from the
// counter"; a put-down: one moving with the camera; open / close: one on / in the named
// receptacle); confirmed before tentative, never absent, seen most recently, then nearest to the
// middle of the view at its last observation (the wearer looks at what they handle), then
// nearest to that camera. Only the entries are read, so a replica of the memory (without frames)
// decides as the owner does. Each decided action also goes to the action buffer (a
// record_action op in the same batch as the set_state); the LLM / VLM backends of the same steps
// are pom::actions::ActionDecider (libmemory/actions).

#include <optional>
#include <string>
#include <vector>

#include "pom/memory/memory.hpp"

namespace pom {

struct Narration {
  FrameId frame = -1;
  StampNs stamp = 0;
  std::string text;
  std::string verb;                  //!< optional; parsed from the text when empty
  std::vector<std::string> objects;  //!< optional; parsed from the text when empty
  //! The agent's own action names its targets (Appendix D: association is skipped); empty for
  //! an observed narration.
  std::vector<ObjectId> object_ids;
};

struct StateRule {
  std::string verb;   //!< normalised verb ("pick")
  ObjectState state;  //!< what it sets on the first object
};

//! Throws InputError "<where>: ..." when the narration names more than kMaxActionObjects nouns
//! or object ids, or a noun that is empty or longer than kMaxCategoryBytes (limits.hpp): what
//! every reader of narrations (the bus, narrations.jsonl) holds them to. The text is not
//! bounded here: action_update cuts it to kMaxActionText.
void check_narration(const Narration& n, const std::string& where);

//! Parses verb and object nouns from "#C C picks the mug from the counter": the word after the
//! actor tag is the verb (third person -s/-es removed), the nouns are the words after articles.
Narration parse_narration(const std::string& text);

//! `n` with verb and objects parsed from its text where they are empty.
Narration completed(const Narration& n);

//! The STATE a (normalised or third-person) verb sets by the built-in rules, or nullopt.
std::optional<ObjectState> rule_state(const std::string& verb);

//! Whether a memory category is what a narration noun names ("mugs" names "mug").
bool names_category(const std::string& category, const std::string& noun);

//! The memory objects a narration's first noun names (not absent), in id order: the candidates
//! of the association.
std::vector<ObjectId> named_candidates(const Narration& n, const Memory& memory);

//! The built-in association: of `candidates` (ids in `memory`), the object the narration acts
//! on (the ranking of the header comment, for the STATE `to` the action sets; nullopt: a verb
//! without a rule, ranked as open / close); nullopt when none of them is in the memory.
std::optional<ObjectId> associate_by_rules(const Narration& n, std::optional<ObjectState> to,
                                           const std::vector<ObjectId>& candidates,
                                           const Memory& memory);

//! The object the narration names second ("from the counter") that `target` is on or in, if
//! any: recorded with the action.
std::optional<ObjectId> named_receptacle(const Narration& n, ObjectId target, const Memory& memory);

//! The STATE change a narration implies, or nullopt when the verb has no rule or no memory
//! object of the named category exists. Returns (object id, new state).
std::optional<std::pair<ObjectId, ObjectState>> state_from_narration(const Narration& n,
                                                                     const Memory& memory);

//! A decided action: what the update of the narration records and sets.
struct ActionDecision {
  std::vector<ObjectId> object_ids;  //!< the first is the object acted on
  ObjectState state = ObjectState::kNormal;
  ActionSource decided_by = ActionSource::kRules;
  ActionSource state_by = ActionSource::kRules;
  ActionSuccess success = ActionSuccess::kUnchecked;
};

//! The built-in decision (verb rules, rules association); for the agent's own action
//! (n.object_ids given) the named ids, taken as successful. nullopt when the verb has no rule,
//! nothing is named or an agent's target is not in the memory.
std::optional<ActionDecision> decide_by_rules(const Narration& n, const Memory& memory);

//! The state-role MemoryUpdate of a decided action: a set_state of the first object when the
//! action did not fail and the state is not already that, and a record_action op (the action
//! buffer, Appendix D). Update id make_update_id(kState, frame, stamp).
MemoryUpdate action_update(const Narration& n, const ActionDecision& d, const Memory& memory);

//! decide_by_rules + action_update: a state-role MemoryUpdate for the narration (no ops when
//! nothing is decided). What pom_offline and the rules backend of pom_vlm_state send.
MemoryUpdate state_update_from_narration(const Narration& n, const Memory& memory);

//! The STATE an object has before any narration (ours; the paper starts every object
//! `normal`): a closed door is what an appliance with a door is left as, so `starts_closed`
//! categories start `close`. The memory still cannot see a door that was left open: only a
//! narration (or a VLM asked then) changes it.
struct InitialStateConfig {
  //! Categories (names_category: "fridges" names "fridge") whose objects start `close`.
  std::vector<std::string> starts_closed = {"fridge", "refrigerator", "freezer",        "microwave",
                                            "oven",   "dishwasher",   "washing machine"};
  void validate() const;  //!< throws InputError naming a bad category
};

//! The update that gives `e` its initial STATE: a set_state `close` when `e` is confirmed,
//! still `normal`, and of a starts_closed category; nullopt otherwise. Its id is
//! make_update_id(kState, first seen frame, its stamp, "initial-<id>"), so each object gets it
//! once (a resend, a second replay or a restarted writer is a duplicate); a caller skips it
//! when `memory.was_applied` says so (the owner's memory) or it sent it before (a replica).
std::optional<MemoryUpdate> initial_state_update(const ObjectEntry& e,
                                                 const InitialStateConfig& config,
                                                 std::uint64_t base_version);

}  // namespace pom
