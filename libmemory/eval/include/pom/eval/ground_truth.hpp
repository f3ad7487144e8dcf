#pragma once
// Ground truth of a simulated (or labelled) sequence, as written to ground_truth.json by the
// simulator and read by the evaluation. The file format (JSON, format "pom_ground_truth_v1"):
//
// {
//   "format": "pom_ground_truth_v1",
//   "scenario": "move_one_object", "seed": 7, "noise": "none", "up_axis": "z",
//   "frames": [                      // one per dataset frame, in order
//     {"frame": 0, "stamp_ns": 0,
//      "visible": [3, 5],           // GT ids with enough visible pixels (>= 50) in this frame
//      "detections": [3, 5, 0]}     // GT id behind each detection of detections.jsonl for this
//   ],                              // frame, in its order (0 = spurious detection)
//   "objects": [
//     {"id": 3, "name": "mug_1", "category": "mug",
//      "kind": "pickable",          // pickable | receptacle | articulated | fixed
//      "boxes": [{"from": 0, "to": 120, "min": [x, y, z], "max": [x, y, z]}, ...],
//      "states": [{"from": 0, "to": 599, "state": "normal"}],      // normal|open|close|in hand
//      "relations": [{"from": 0, "to": 120, "relations": [{"relation": "on", "id": 7}]}]}
//   ],                              // segments are inclusive frame ranges, piecewise constant,
//                                   // sorted, covering every frame where the object exists
//   "events": [{"frame": 130, "type": "pick", "object": 3, "receptacle": 7,
//               "actor": "camera_wearer", "narration": "#C C picks the mug from the counter"}]
// }
//
// Relations use the engine's words (on, uphold, in, contain) and hold from the object to "id".
//
// Rules the reader checks (and the writer, before writing): "format" is "pom_ground_truth_v1";
// "frames" and "objects" are required, "events" and the scalar header fields are optional;
// unknown keys are ignored (so a producer may add fields). Object ids are > 0 and unique; frame
// numbers are >= 0 and strictly increasing; every id in "visible", "detections" (except 0),
// "relations" and "events" names an object of the file; segments have from <= to, are sorted
// and do not overlap; boxes are finite with min <= max; states and relations are the engine's
// words (object_state_from_string, relation_from_string); "up_axis" is what UpAxis::parse takes.

#include <optional>
#include <string>
#include <vector>

#include "pom/memory/aabb.hpp"
#include "pom/memory/object_entry.hpp"

namespace pom {

struct GtFrame {
  FrameId frame = -1;
  StampNs stamp = 0;
  std::vector<int> visible;     //!< GT object ids
  std::vector<int> detections;  //!< GT object id per detection (0 = spurious)
};

template <typename T>
struct GtSegment {
  FrameId from = 0, to = 0;  //!< inclusive
  T value{};
};

struct GtObject {
  int id = 0;
  std::string name, category, kind;
  std::vector<GtSegment<Aabb>> boxes;
  std::vector<GtSegment<ObjectState>> states;
  std::vector<GtSegment<std::vector<RelatedObject>>> relations;

  //! The value at `frame`, or nullopt when no segment covers it.
  std::optional<Aabb> box_at(FrameId frame) const;
  std::optional<ObjectState> state_at(FrameId frame) const;
  std::vector<RelatedObject> relations_at(FrameId frame) const;
  //! First / last frame covered by a box segment (the object exists); -1 when it has none.
  FrameId first_frame() const;
  FrameId last_frame() const;
};

struct GtEvent {
  FrameId frame = -1;
  std::string type;    //!< pick | place | open | close | move_by_other
  int object = 0;      //!< GT id
  int receptacle = 0;  //!< GT id, 0 when none
  std::string actor;   //!< camera_wearer | robot | other_person
  std::string narration;
};

struct GroundTruth {
  std::string scenario, noise, up_axis = "z";
  long seed = 0;
  std::vector<GtFrame> frames;
  std::vector<GtObject> objects;
  std::vector<GtEvent> events;

  const GtObject* find(int id) const;
};

//! Throws InputError naming the file and the JSON path of a bad value
//! ("ground truth gt.json: objects[3].boxes[0].min: expected 3 finite numbers").
GroundTruth read_ground_truth(const std::string& path);
//! The same from text; `source` names it in messages.
GroundTruth parse_ground_truth(const std::string& text, const std::string& source);
//! The file's text: one line per frame, object and event. Throws InputError naming the JSON path
//! when `gt` breaks a rule above (so a producer's bug is caught where it is made).
std::string ground_truth_to_json(const GroundTruth& gt);
//! Writes ground_truth_to_json(gt) to `path` (through a temporary file and a rename). Throws
//! InputError when gt is invalid or the file cannot be written.
void write_ground_truth(const GroundTruth& gt, const std::string& path);

}  // namespace pom
