#pragma once
// The entry of the Persistent Object Memory (Appendix A): ID + category, STATE, related objects,
// 3D box, OBJ / DINO / CTX features, plus the bookkeeping the update algorithms need.

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "pom/memory/aabb.hpp"
#include "pom/memory/feature.hpp"

namespace pom {

using ObjectId = std::int64_t;  //!< >= 0 in the memory; < 0 is a placeholder inside one batch
using FrameId = std::int64_t;
using StampNs = std::int64_t;  //!< nanoseconds

//! Where an entry is in its life (docs/algorithms.md, Tracks). A tentative entry has been seen too
//! few times to be believed; it is stored and replicated like the others but the tools, the
//! memory file and the evaluation leave it out unless asked. An absent entry was confirmed, and
//! its place has since been seen empty: it keeps its history, is not where it was, and comes back
//! through dynamic re-ID when it is seen elsewhere.
enum class TrackStatus : std::uint8_t { kTentative = 0, kConfirmed = 1, kAbsent = 2 };
std::string_view to_string(TrackStatus s);
//! "tentative", "confirmed", "absent". Throws InputError.
TrackStatus track_status_from_string(std::string_view s);

enum class ObjectState : std::uint8_t { kNormal = 0, kOpen = 1, kClose = 2, kInHand = 3 };
std::string_view to_string(ObjectState s);
//! Accepts "normal", "open", "close" (also "closed"), "in hand" (also "in_hand"). Throws
//! InputError.
ObjectState object_state_from_string(std::string_view s);

//! The relation `relation` holds from the entry to `other_id`: entry ON other, entry UPHOLDS
//! other, entry IN other, entry CONTAINS other.
enum class Relation : std::uint8_t { kOn = 0, kUphold = 1, kIn = 2, kContain = 3 };
std::string_view to_string(Relation r);
Relation relation_from_string(std::string_view s);
Relation inverse(Relation r);

struct RelatedObject {
  Relation relation = Relation::kOn;
  ObjectId other_id = -1;
  bool operator==(const RelatedObject& o) const {
    return relation == o.relation && other_id == o.other_id;
  }
  bool operator<(const RelatedObject& o) const {
    return other_id != o.other_id ? other_id < o.other_id : relation < o.relation;
  }
};

struct ObjectEntry {
  ObjectId id = -1;
  std::string category;  //!< majority of category_votes (ties: keep current)
  std::map<std::string, int> category_votes;
  ObjectState state = ObjectState::kNormal;  //!< owned by the STATE updater (Appendix D)
  std::vector<RelatedObject> related;        //!< owned by the relation updater; sorted
  Aabb box;                                  //!< world AABB, moving-averaged
  Feature obj_feat;                          //!< CLIP-kind feature of the object crop
  Feature dino_feat;                         //!< DINOv2-kind feature of the object crop
  Feature ctx_feat;      //!< CLIP-kind feature of the frames where the object was seen
  bool dynamic = false;  //!< in the dynamic list D of Appendix C.3
  TrackStatus status = TrackStatus::kConfirmed;
  //! Moving with the camera at its last observation (carried, or held in hand): re-identified
  //! frame to frame by where it was in the camera, before static re-ID (docs/algorithms.md,
  //! Tracks).
  bool carried = false;
  //! Centre of the last observation's box in that frame's camera (optical) frame, metres.
  Eigen::Vector3d seen_from_camera = Eigen::Vector3d::Zero();
  //! How fast that centre moved in the camera frame between its last two observations, m/s
  //! (zero after a gap): a picked object travels to the hand.
  Eigen::Vector3d camera_velocity = Eigen::Vector3d::Zero();
  //! Frames in which its place was seen empty since it was last seen (the absence test).
  std::uint32_t absent_evidence = 0;
  std::uint32_t observation_count = 0;      //!< observations merged into this entry
  std::uint32_t box_observation_count = 0;  //!< observations since the box was last reset (a move)
  FrameId first_seen_frame = -1;
  FrameId last_seen_frame = -1;
  StampNs first_seen_stamp = 0;
  StampNs last_seen_stamp = 0;
  std::uint64_t revision = 0;  //!< +1 each time the memory owner changes it
  //! The revision at which the reid-owned fields last changed: what reid ops are checked
  //! against, so that a relations or STATE change does not make reid's next op stale.
  std::uint64_t reid_revision = 0;

  //! Recomputes `category` from the votes; the incumbent wins ties, then the smaller name.
  void update_category();
};

}  // namespace pom
