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
// decides as the owner does.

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
};

struct StateRule {
  std::string verb;   //!< normalised verb ("pick")
  ObjectState state;  //!< what it sets on the first object
};

//! Parses verb and object nouns from "#C C picks the mug from the counter": the word after the
//! actor tag is the verb (third person -s/-es removed), the nouns are the words after articles.
Narration parse_narration(const std::string& text);

//! The STATE change a narration implies, or nullopt when the verb has no rule or no memory
//! object of the named category exists. Returns (object id, new state).
std::optional<std::pair<ObjectId, ObjectState>> state_from_narration(const Narration& n,
                                                                     const Memory& memory);

//! A state-role MemoryUpdate for the narration (empty ops when nothing applies or the state is
//! already that).
MemoryUpdate state_update_from_narration(const Narration& n, const Memory& memory);

}  // namespace pom
