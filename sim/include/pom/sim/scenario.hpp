#pragma once
// Named scenarios: a camera walk through a procedural apartment plus scripted events in the
// Embodied VideoAgent sense (the camera wearer picks, carries and places objects, opens and
// closes the fridge and the microwave; a second person moves an object while the camera looks
// away), with LaViLa-style narrations on a 2-second grid.
//
// A Script is pure data: the true camera pose of every frame and the events. World turns it
// into the state of every object at any frame (where it is, whether it is in hand, how far a
// door is open), which is what the renderer draws and what the ground truth records.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "pom/memory/object_entry.hpp"
#include "pom/sim/apartment.hpp"
#include "pom/sim/trajectory.hpp"

namespace pom::sim {

struct ScenarioInfo {
  std::string name;
  std::uint64_t default_seed = 1;
  std::string default_noise = "none";  //!< what --noise defaults to
  std::string summary;
};

//! The six named scenarios, in a fixed order.
const std::vector<ScenarioInfo>& scenarios();
//! nullptr when unknown.
const ScenarioInfo* find_scenario(std::string_view name);

struct SimEvent {
  FrameId frame = -1;     //!< pick / open / close: first frame of the change; place: first frame
                          //!< at rest on the receptacle; move_by_other: the frame of the move
  std::string type;       //!< pick | place | open | close | move_by_other
  int object = 0;         //!< GT id
  int receptacle = 0;     //!< GT id, 0 when none (open / close: 0)
  std::string actor;      //!< camera_wearer | other_person
  std::string narration;  //!< empty for other_person (the wearer does not see it)
  std::string verb;
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();  //!< place / move_by_other: new anchor
};

struct Narration {
  FrameId frame = 0;
  StampNs stamp = 0;
  std::string text, verb;
  std::vector<std::string> objects;  //!< categories, in the order of the text
  std::vector<int> object_ids;       //!< GT ids, same order
};

struct ScriptTiming {
  double hz = 15.0;
  int narration_period = 30;  //!< frames between narrations (2 s at 15 Hz)
  int transit_frames = 8;     //!< a pick lifts the object to the hand / a place lowers it
  int door_frames = 15;       //!< a door takes 1 s to open or close
  //! Where the hand holds an object, in the camera frame (x right, y down, z forward), metres:
  //! low and right of the image centre, inside the 6 % border rule.
  Eigen::Vector3d hand = Eigen::Vector3d(0.12, 0.13, 0.55);
};

struct Script {
  std::string scenario;
  std::uint64_t seed = 0;
  ScriptTiming timing;
  std::vector<CameraSample> camera;   //!< one per frame: the true pose
  std::vector<SimEvent> events;       //!< sorted by frame
  std::vector<Narration> narrations;  //!< one every narration_period frames
  std::vector<std::string> plan;      //!< human-readable ("frame 120: pick mug_2 from counter_1")
  int frames() const { return int(camera.size()); }
};

//! Builds the named scenario in `apt` (the scenario's random choices, e.g. which mug, come from
//! `seed` too). Throws std::invalid_argument for an unknown name and std::runtime_error when
//! the apartment lacks what the script needs.
Script build_script(const Apartment& apt, const std::string& scenario, std::uint64_t seed,
                    const ScriptTiming& timing = {});

struct ObjectPlacement {
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();  //!< pickable: bottom centre
  double door_angle = 0;                             //!< articulated: radians open
  ObjectState state = ObjectState::kNormal;
  bool resting = true;  //!< false while in hand or travelling to / from the hand
  int receptacle = 0;   //!< what it rests on / in by the script (0 in hand, or none)
};

class World {
 public:
  World(const Apartment& apt, const Script& script);
  ObjectPlacement at(int id, FrameId frame) const;
  //! Structure and every object at `frame`.
  void primitives(FrameId frame, std::vector<Primitive>& out) const;
  Aabb box(int id, FrameId frame) const;
  const Apartment& apartment() const { return apt_; }
  const Script& script() const { return script_; }

 private:
  const Apartment& apt_;
  const Script& script_;
  std::vector<std::vector<const SimEvent*>> by_object_;  //!< events per object id
};

}  // namespace pom::sim
