#pragma once
// Track life and frame-to-frame following (ours, not in the paper or the authors'
// implementation; docs/algorithms.md, Tracks): an observation that matches nothing becomes a
// tentative entry, confirmed after k observations within a window and dropped otherwise; an
// object that moves with the camera (carried, or in hand by narration) is followed from where
// it was in the camera instead of being created again; an object whose place is seen empty in
// several frames becomes absent.

#include <optional>

#include "pom/memory/camera.hpp"
#include "pom/memory/object_entry.hpp"
#include "pom/memory/observation.hpp"
#include "pom/memory/reid.hpp"

namespace pom {

struct TrackConfig {
  //! Observations that confirm a new entry (ConceptGraphs' obj_min_detections is 3). 1 is the
  //! paper: every new object is confirmed at once.
  int confirm_observations = 3;
  //! A tentative entry not confirmed this long after its first observation is dropped, seconds.
  double confirm_window_s = 2.0;
  //! Follow objects that move with the camera from frame to frame.
  bool follow_carried = true;
  //! Only entries seen this recently are followed with the camera, seconds.
  double carry_max_gap_s = 0.7;
  //! Largest distance between where the entry should be (its last position in the camera, seen
  //! from the current pose) and the observation's centre: max(carry_gate_m, carry_gate_size ×
  //! the entry's box diagonal), metres.
  double carry_gate_m = 0.12;
  double carry_gate_size = 0.5;
  //! A followed observation must have VolSim >= this with the entry (a hand hides part of it).
  double carry_volsim_gate = 0.5;
  //! An object whose place was seen empty in this many frames is absent (0 = never).
  int absent_after_frames = 3;
  void validate() const;  //!< throws InputError naming the bad key
};

//! Where a carried object is now: the entry's box moved so that its centre is where it was in
//! the camera at its last observation, advanced by its camera-frame velocity for `dt_s`
//! seconds, seen from `pose`.
Aabb carried_box(const ObjectEntry& entry, const Pose& pose, double dt_s = 0);

//! Edge weight of following `entry` with the camera to `obs` (higher is better), or nullopt
//! when the category is unknown to the entry, the centre is beyond the gate, VolSim is below
//! the gate or, with features on both sides, Visual is below the dynamic re-ID gate.
std::optional<double> carry_edge_weight(const Observation& obs, const ObjectEntry& entry,
                                        const Pose& pose, StampNs now, const TrackConfig& config,
                                        const DynamicReidConfig& reid);

//! Book-keeping after `obs` (seen from `pose` at `now`) was merged into `entry`, whose
//! previous observation was at `previous_stamp` (0 = none): where it is in the camera and how
//! fast it moves there, no absence evidence, tentative -> confirmed once it has enough
//! observations, absent -> confirmed.
void note_observation(ObjectEntry& entry, const Observation& obs, const Pose& pose, StampNs now,
                      StampNs previous_stamp, const TrackConfig& config);

//! A tentative entry whose window has passed at `now` without confirmation.
bool tentative_expired(const ObjectEntry& entry, StampNs now, const TrackConfig& config);

}  // namespace pom
