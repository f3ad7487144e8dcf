#pragma once
// Memory operations: the plain-data changes that the update algorithms propose and the memory
// owner applies (docs/protocol.md). The same structures travel over DDS as pom_msgs::MemoryUpdate.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pom/memory/camera.hpp"
#include "pom/memory/limits.hpp"
#include "pom/memory/object_entry.hpp"

namespace pom {

//! Who proposes an update. Each role owns fields: reid the existence, box, features, category
//! and dynamic flag; relations the related objects; state the STATE.
enum class Role : std::uint8_t { kReid = 0, kRelations = 1, kState = 2 };
std::string_view to_string(Role r);
Role role_from_string(std::string_view s);

enum class OpKind : std::uint8_t {
  kCreate = 0,        //!< reid: a new object (object_id is a placeholder < 0, unique in the batch)
  kUpdate = 1,        //!< reid: new values of the reid-owned fields of an existing object
  kSetDynamic = 2,    //!< reid: move the object into / out of the dynamic list D
  kMergeInto = 3,     //!< reid: object_id is a duplicate of into_id; remove it, keep its frames
  kRemove = 4,        //!< reid: the object no longer exists
  kSetRelations = 5,  //!< relations: the full related-object list of object_id
  kSetState = 6,      //!< state: STATE of object_id
  //! state: one entry of the action buffer (Appendix D), MemoryOp::action; changes no entry
  kRecordAction = 7,
};
std::string_view to_string(OpKind k);
Role owner_of(OpKind k);

//! Who decided which objects an action of the action buffer is about.
enum class ActionSource : std::uint8_t {
  kRules = 0,  //!< the built-in association (state_rules.hpp)
  kVlm = 1,    //!< the VLM, over the frame with id markers drawn (Appendix D)
  kAgent = 2,  //!< the agent acted itself and named the objects (association skipped)
};
std::string_view to_string(ActionSource s);
ActionSource action_source_from_string(std::string_view s);

//! Whether an action succeeded. Only the agent's own actions are validated (Appendix D).
enum class ActionSuccess : std::uint8_t {
  kUnchecked = 0,  //!< an observed narration: the wearer did it
  kYes = 1,        //!< the VLM saw it succeed
  kNo = 2,         //!< the VLM saw it fail (no STATE change is made)
  kAssumed = 3,    //!< the agent's action without a VLM to check it: taken as successful
};
std::string_view to_string(ActionSuccess s);
ActionSuccess action_success_from_string(std::string_view s);

//! One entry of the action buffer (Appendix D): a decided action, kept by the memory owner with
//! the STATE change it caused. Object ids are those of the time it was recorded: a later merge
//! does not rewrite them (as object_history).
struct ActionRecord {
  StampNs stamp = 0;                               //!< of the narration (or the agent's action), ns
  FrameId frame = -1;                              //!< the frame it belongs to
  std::string verb;                                //!< normalised ("pick")
  ObjectState state = ObjectState::kNormal;        //!< the STATE the action gives the first object
  std::vector<ObjectId> object_ids;                //!< the first is the object acted on
  std::string narration;                           //!< the narration text as received
  ActionSource decided_by = ActionSource::kRules;  //!< who chose object_ids
  ActionSource state_by = ActionSource::kRules;    //!< who chose `state` (kRules or kVlm)
  ActionSuccess success = ActionSuccess::kUnchecked;
  bool operator==(const ActionRecord& o) const {
    return stamp == o.stamp && frame == o.frame && verb == o.verb && state == o.state &&
           object_ids == o.object_ids && narration == o.narration && decided_by == o.decided_by &&
           state_by == o.state_by && success == o.success;
  }
};

// Memory::prepare holds a category to kMaxCategoryBytes and an action to kMaxActionText,
// kMaxActionVerb and kMaxActionObjects (limits.hpp); the store refuses to load longer ones.

struct MemoryOp {
  OpKind kind = OpKind::kUpdate;
  ObjectId object_id = -1;
  //! What the op was computed against (ignored for kCreate). Rule for stale ops: reid ops
  //! (kUpdate, kSetDynamic, kMergeInto, kRemove) carry the object's reid_revision and must match
  //! it exactly or the whole batch is refused (another reid change came in between); changes by
  //! other roles do not make them stale. kSetRelations and kSetState are rebased onto the
  //! current revision (they touch fields no other role writes), but refused if the object, or
  //! a related object, is gone.
  std::uint64_t base_revision = 0;
  ObjectEntry entry;                         //!< kCreate / kUpdate: reid-owned fields
  ObjectId into_id = -1;                     //!< kMergeInto: the surviving object
  bool dynamic = false;                      //!< kSetDynamic
  std::vector<RelatedObject> relations;      //!< kSetRelations (other ids may be placeholders)
  ObjectState state = ObjectState::kNormal;  //!< kSetState
  ActionRecord action;                       //!< kRecordAction (object_id is ignored)
};

//! Which memory object a detection of the frame became (for evaluation and the tools).
struct FrameObservation {
  int detection = -1;  //!< index into the frame's detections
  ObjectId object_id = -1;
  bool operator==(const FrameObservation& o) const {
    return detection == o.detection && object_id == o.object_id;
  }
};

//! A keyframe of the temporal memory: the frame's colour image as JPEG and the camera that took
//! it, scaled to the JPEG's size (the VQA tools project boxes with it).
struct Keyframe {
  std::string jpeg;  //!< JPEG bytes
  Intrinsics intrinsics;
};

//! The temporal memory of one processed frame (Appendix F's M_T, and Objects_Frames).
struct FrameRecord {
  FrameId frame_id = -1;
  StampNs stamp = 0;
  Pose pose;
  Feature ctx_feat;                            //!< feature of the whole frame
  std::vector<ObjectId> visible_ids;           //!< may hold placeholders of this batch's creates
  std::vector<FrameObservation> observations;  //!< lifted detections, by detection index
  //! Set at the keyframe cadence (KeyframeConfig). The store keeps it; the in-process memory
  //! drops it on commit, so keyframes cost disk, not RAM.
  std::shared_ptr<const Keyframe> keyframe;
};

struct MemoryUpdate {
  std::string update_id;  //!< unique per update; a repeated id is applied once
  Role role = Role::kReid;
  std::uint64_t base_version = 0;  //!< memory version the ops were computed against
  std::vector<MemoryOp> ops;
  std::optional<FrameRecord> frame;  //!< reid only
  //! Not empty: the writer passes its frame on without an update, and says why (an upstream
  //! stage rejected the frame). No ops, no frame; the owner answers it "skipped" without
  //! applying or recording anything (docs/protocol.md, "Rejected frames").
  std::string skip_reason;
};

//! The idempotency key of an update, stored by the store with every applied batch: a resent
//! update with the same id is applied once. One format for every writer:
//! "<role>/<frame id>/<frame stamp>[/<suffix>]" (e.g. "reid/12/1700000000", "reid/5/0/rejected").
inline std::string make_update_id(Role role, FrameId frame, StampNs stamp,
                                  std::string_view suffix = {}) {
  std::string id =
      std::string(to_string(role)) + "/" + std::to_string(frame) + "/" + std::to_string(stamp);
  if (!suffix.empty()) (id += "/") += suffix;
  return id;
}

}  // namespace pom
