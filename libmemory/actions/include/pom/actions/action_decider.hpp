#pragma once
// The VLM-based memory update of Appendix D, step by step, each with a built-in fallback:
//  1. narration -> the objects it mentions: an LLM asked for a JSON list of nouns
//     ("#C C picks the bottle from the fridge" -> ["bottle", "fridge"]), or the parser;
//  2. association: of the memory objects of the first noun's category whose centre is in view,
//     the one the narration is about: the VLM over the frame with an id marker on each
//     candidate (vlm_state.hpp), or the built-in ranking (state_rules.hpp);
//  3. the STATE after the action (open, close, in hand, normal): the VLM, or the verb rules;
//  4. the agent's own action names its targets: no association, and the VLM (when there is
//     one) only says whether it succeeded.
// A step whose model fails (no reply, a reply that is not of the asked form, an id that is not
// a candidate) falls back to the built-in one and says so in Decision::notes. The result is an
// ActionDecision; pom::action_update turns it into the state-role MemoryUpdate (set_state and
// the record_action of the action buffer).

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pom/llm/chat.hpp"
#include "pom/memory/state_rules.hpp"
#include "pom/memory/vlm_state.hpp"

namespace pom::actions {

//! Who decides association and STATE.
enum class Backend { kRules, kVlm };

struct DeciderConfig {
  Backend backend = Backend::kRules;  //!< association and STATE (Appendix D: the VLM)
  int max_image_width = 640;          //!< the marked frame is scaled down to this width, px
  int jpeg_quality = 90;              //!< of the image sent
  std::size_t max_nouns = 8;          //!< an LLM reply with more is malformed
  int max_reply_tokens = 64;          //!< every question has a one-word or one-list answer
  IdMarkerStyle marker;               //!< the authors' marker
};

//! A frame the VLM is shown: colour image (8-bit BGR) and the camera that took it.
struct FrameView {
  FrameId frame_id = -1;
  StampNs stamp = 0;
  cv::Mat bgr;
  Intrinsics intrinsics;
  Pose pose;
};

// ---- prompts and their strict parsers (public for tests) -----------------------------------

//! The LLM request for the object nouns of a narration.
llm::ChatRequest noun_request(const std::string& narration);
//! The nouns of a reply that is exactly a JSON list of 1..max_nouns non-empty strings of at most
//! kMaxCategoryBytes (one ```json fence around it is allowed), lower-cased; nullopt for anything
//! else.
std::optional<std::vector<std::string>> parse_noun_reply(const std::string& reply,
                                                         std::size_t max_nouns = 8);

//! The VLM request of the association: the marked image, the narration, the candidate ids.
llm::ChatRequest association_request(const std::string& narration, const std::string& noun,
                                     const std::vector<ObjectId>& candidates,
                                     const std::string& jpeg);
//! The id of a reply that is one integer (optionally "id 3", quoted or with a final period)
//! and one of `candidates`; nullopt for "None", anything else, or an id not offered.
std::optional<ObjectId> parse_id_reply(const std::string& reply,
                                       const std::vector<ObjectId>& candidates);

//! The VLM request for the STATE of object `id` after the action.
llm::ChatRequest state_request(const std::string& narration, ObjectId id, const std::string& jpeg);
//! open, close (or the authors' "closed"), in hand, normal; nullopt for anything else.
std::optional<ObjectState> parse_state_reply(const std::string& reply);

//! The VLM request validating the agent's action on `ids`.
llm::ChatRequest validation_request(const std::string& narration, const std::vector<ObjectId>& ids,
                                    const std::string& jpeg);
//! yes / no; nullopt for anything else.
std::optional<bool> parse_yes_no(const std::string& reply);

//! `frame` with markers at `markers`, scaled to at most `max_width` and JPEG-encoded.
std::string marked_jpeg(const FrameView& frame, const std::vector<IdMarker>& markers,
                        const DeciderConfig& config);

// ---- the decider ---------------------------------------------------------------------------

struct Decision {
  std::optional<ActionDecision> action;  //!< nullopt: nothing decided (no rule, no object)
  std::vector<std::string> objects;      //!< the nouns used
  std::vector<std::string> notes;        //!< fallbacks taken and why (for the node's log)
};

class ActionDecider {
 public:
  //! `llm` (nullable): the noun extractor, else the parser. `vlm` (nullable): association and
  //! STATE when config.backend is kVlm, and the agent's validation whenever it is set. Throws
  //! InputError when config.backend is kVlm without a vlm.
  ActionDecider(DeciderConfig config, std::shared_ptr<llm::ChatBackend> llm,
                std::shared_ptr<llm::ChatBackend> vlm);

  //! Decides the narration against `memory` (a replica is fine). `frame` (nullable): the frame
  //! of the narration; without it the VLM steps fall back to the rules.
  Decision decide(const Narration& narration, const Memory& memory, const FrameView* frame) const;

  //! True when decide() can use a frame (a VLM is configured).
  bool wants_frames() const { return vlm_ != nullptr; }
  const DeciderConfig& config() const { return config_; }

 private:
  std::vector<std::string> nouns(const Narration& n, Decision& out) const;
  std::optional<ObjectId> associate_by_vlm(const Narration& n, const std::vector<ObjectId>& ids,
                                           const Memory& memory, const FrameView& frame,
                                           Decision& out) const;
  std::optional<ObjectState> state_by_vlm(const Narration& n, ObjectId id, const Memory& memory,
                                          const FrameView& frame, Decision& out) const;
  ActionSuccess validate(const Narration& n, const Memory& memory, const FrameView* frame,
                         Decision& out) const;
  //! The reply text, or nullopt (with a note) when the backend failed.
  std::optional<std::string> ask(llm::ChatBackend& backend, const llm::ChatRequest& r,
                                 const char* step, Decision& out) const;

  DeciderConfig config_;
  std::shared_ptr<llm::ChatBackend> llm_;
  std::shared_ptr<llm::ChatBackend> vlm_;
};

}  // namespace pom::actions
