#pragma once
// The built-in demo scene: a room with two tables and small objects on them, seen along a
// camera path; while the camera looks away, the mug is carried from one table to the other.
// Frames carry oracle detections (masks from the instance image).

#include <map>
#include <string>
#include <vector>

#include "box_scene.hpp"
#include "pom/memory/frame.hpp"

namespace pom::test {

struct DemoObject {
  int instance = 0;
  std::string category;
  Aabb box_before, box_after;  //!< where it is before / after the move (equal unless moved)
};

struct DemoSequence {
  Intrinsics intrinsics;
  std::vector<FrameInput> frames;
  std::vector<DemoObject> objects;
  int moved_instance = 0;  //!< the object carried between the tables
  int move_frame = 0;      //!< first frame rendered with the object at its new place
};

//! Renders the sequence (about 60 frames). `min_mask_pixels` drops tiny detections.
DemoSequence make_demo_sequence(int width = 640, int height = 480, int min_mask_pixels = 150);

//! Oracle detections of a render: one per instance id > 0 with at least `min_pixels` pixels.
std::vector<Detection> oracle_detections(const Render& r,
                                         const std::map<int, std::string>& categories,
                                         int min_pixels);

}  // namespace pom::test
