#pragma once
// Merging an observation into a memory entry (Appendix C, "moving average"), and merging a
// duplicate entry into its survivor.

#include <string>

#include "pom/memory/object_entry.hpp"
#include "pom/memory/observation.hpp"

namespace pom {

struct MergeConfig {
  //! "window": the paper's moving average over the last N observations, kept without history
  //! as a running mean that becomes an exponential average with weight 1/N once N observations
  //! are in (r = 1 / min(n + 1, N)). "fixed": the authors' implementation, x ← (1 − r) x + r y
  //! with a constant r (0.2 static, 1.0 dynamic).
  std::string averaging = "window";
  int static_window = 10;     //!< C: static objects, window 10
  int dynamic_window = 2;     //!< C: dynamic objects, window 2
  double static_rate = 0.2;   //!< the authors' implementation (averaging: fixed)
  double dynamic_rate = 1.0;  //!< the authors' implementation (averaging: fixed)
  //! After a dynamic re-ID the object has moved: the boxes seen before the move are not
  //! evidence of where it is now, so its box restarts from the observation (features, which
  //! do not change with a move, keep the window-2 average).
  bool reset_box_on_move = true;
  void validate() const;  //!< throws InputError naming the bad key
};

enum class MergeKind { kStatic, kDynamic };

//! A new entry (id left unset) from an observation seen at (frame, stamp).
ObjectEntry entry_from_observation(const Observation& obs, FrameId frame, StampNs stamp);

//! Merges `obs` into `entry`: box and features averaged (on the faces the observation did not
//! bound, obs.unseen_faces, the box is only widened), category vote added and category
//! re-decided by majority, counts and last-seen updated. A dynamic merge also clears `dynamic`.
void merge_observation(ObjectEntry& entry, const Observation& obs, MergeKind kind,
                       const MergeConfig& config, FrameId frame, StampNs stamp);

//! Folds a duplicate into the survivor, weighting by the evidence each holds (observation
//! counts, capped at the static window): boxes and features averaged, votes and counts summed,
//! first/last seen widened. Unlike the authors' implementation, nothing the duplicate saw is
//! discarded.
void merge_duplicate(ObjectEntry& survivor, const ObjectEntry& duplicate,
                     const MergeConfig& config);

//! Folds `copy`, an object created at the new place of a moved object before the move was
//! noticed, into `moved` (the older entry): the box and its count are the copy's (where the
//! object is now), features are averaged with the dynamic window, votes and counts summed,
//! last seen widened, and the result is static.
void absorb_moved_copy(ObjectEntry& moved, const ObjectEntry& copy, const MergeConfig& config);

}  // namespace pom
