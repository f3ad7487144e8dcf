#include "pom/memory/tracks.hpp"

#include <algorithm>

#include "pom/memory/errors.hpp"
#include "pom/memory/spatial.hpp"
#include "pom/memory/visual.hpp"

namespace pom {

namespace {
constexpr double kMaxCarrySpeed = 5.0;  //!< m/s
}  // namespace

void TrackConfig::validate() const {
  if (confirm_observations < 1) throw InputError("tracks.confirm_observations must be >= 1");
  if (!(confirm_window_s > 0)) throw InputError("tracks.confirm_window_s must be > 0");
  if (!(carry_max_gap_s > 0)) throw InputError("tracks.carry_max_gap_s must be > 0");
  if (!(carry_gate_m > 0)) throw InputError("tracks.carry_gate_m must be > 0");
  if (!(carry_gate_size >= 0)) throw InputError("tracks.carry_gate_size must be >= 0");
  if (!(carry_volsim_gate >= 0 && carry_volsim_gate <= 1)) {
    throw InputError("tracks.carry_volsim_gate must be in [0, 1]");
  }
  if (absent_after_frames < 0) throw InputError("tracks.absent_after_frames must be >= 0");
}

Aabb carried_box(const ObjectEntry& entry, const Pose& pose, double dt_s) {
  const Eigen::Vector3d in_camera = entry.seen_from_camera + dt_s * entry.camera_velocity;
  const Eigen::Vector3d shift = pose.R * in_camera + pose.t - entry.box.center();
  return {entry.box.min + shift, entry.box.max + shift};
}

std::optional<double> carry_edge_weight(const Observation& obs, const ObjectEntry& entry,
                                        const Pose& pose, StampNs now, const TrackConfig& config,
                                        const DynamicReidConfig& reid) {
  if (!entry.category_votes.count(obs.category)) return std::nullopt;
  const double dt = std::max(0.0, double(now - entry.last_seen_stamp) * 1e-9);
  const Aabb predicted = carried_box(entry, pose, dt);
  // Half the predicted step again: the velocity changes (a pick accelerates, then stops).
  const double gate =
      std::max(config.carry_gate_m, config.carry_gate_size * entry.box.extent().norm()) +
      0.5 * entry.camera_velocity.norm() * dt;
  const double distance = (predicted.center() - obs.box.center()).norm();
  if (!(distance <= gate)) return std::nullopt;
  const double vs = vol_sim(obs.box, entry.box);
  if (!(vs >= config.carry_volsim_gate)) return std::nullopt;
  double visual = 0;
  const bool features = !obs.dino_feat.empty() && !entry.dino_feat.empty();
  if (features) {
    visual = visual_similarity(obs.obj_feat, obs.dino_feat, entry.obj_feat, entry.dino_feat,
                               reid.visual);
    if (!(visual >= reid.visual_gate)) return std::nullopt;
  }
  return (1.0 - distance / gate) + vs + visual;
}

void note_observation(ObjectEntry& entry, const Observation& obs, const Pose& pose, StampNs now,
                      StampNs previous_stamp, const TrackConfig& config) {
  const Eigen::Vector3d in_camera = pose.R.transpose() * (obs.box.center() - pose.t);
  const double dt = double(now - previous_stamp) * 1e-9;
  if (previous_stamp > 0 && dt > 0 && dt <= config.carry_max_gap_s) {
    entry.camera_velocity = (in_camera - entry.seen_from_camera) / dt;
    // Nothing carried by a person or a robot goes faster than a few m/s: beyond that the two
    // observations disagree (noise), not the object.
    const double speed = entry.camera_velocity.norm();
    if (speed > kMaxCarrySpeed) entry.camera_velocity *= kMaxCarrySpeed / speed;
  } else {
    entry.camera_velocity.setZero();
  }
  entry.seen_from_camera = in_camera;
  entry.absent_evidence = 0;
  if (entry.status == TrackStatus::kAbsent) entry.status = TrackStatus::kConfirmed;
  if (entry.status == TrackStatus::kTentative &&
      entry.observation_count >= std::uint32_t(config.confirm_observations)) {
    entry.status = TrackStatus::kConfirmed;
  }
}

bool tentative_expired(const ObjectEntry& entry, StampNs now, const TrackConfig& config) {
  return entry.status == TrackStatus::kTentative &&
         double(now - entry.first_seen_stamp) > config.confirm_window_s * 1e9;
}

}  // namespace pom
