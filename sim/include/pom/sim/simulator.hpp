#pragma once
// The apartment simulator end to end: apartment from the seed, the scenario's script, a render
// of every frame, oracle detections (masks from the instance image), noise, and the ground
// truth (libmemory's pom::GroundTruth) recorded from the true geometry.
//
// Ground truth, per frame f:
//  - boxes: the world AABB of all of an object's primitives at f (the door included, at its
//    angle); a carried object's box follows the hand (camera-frame point ScriptTiming::hand).
//  - states: normal; in hand from the pick frame until the place frame; fridge and microwave
//    close / open from the frame of the open / close event (the door then takes 1 s to turn).
//  - relations: computed from the TRUE boxes with the engine's own rules (pom::is_in, then
//    pom::is_on with the 5 cm contact tolerance of RelationConfig, z up), for every pair of
//    objects, in the order relations_of tests them: in, contain, on, uphold. An object in hand
//    has no relations (and nothing relates to it), as its box is not resting anywhere.
//  - visible: the ids with at least 50 pixels in the instance image at 640x480 (scaled with the
//    image area at other sizes), whether detected or not.
//  - detections: the GT id behind each detection of detections.jsonl, in its order; 0 for a
//    spurious detection. The oracle detector reports every id with at least 100 pixels (scaled).

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "pom/eval/ground_truth.hpp"
#include "pom/memory/frame.hpp"
#include "pom/sim/apartment.hpp"
#include "pom/sim/noise.hpp"
#include "pom/sim/renderer.hpp"
#include "pom/sim/scenario.hpp"

namespace pom::sim {

struct SimOptions {
  std::string scenario = "static_walkthrough";
  std::optional<std::uint64_t> seed;  //!< default: the scenario's seed
  std::string noise;                  //!< "" = the scenario's default preset
  int width = 640, height = 480;
  double hfov_deg = 70.0;          //!< fx = fy = (W/2) / tan(hfov/2), the authors' convention
  int png_compression = 1;         //!< zlib level of the PNGs: 1 = fastest (OpenCV 4 default)
  int min_visible_pixels = 50;     //!< at 640x480; scaled by the image area
  int min_detection_pixels = 100;  //!< at 640x480; scaled by the image area
};

//! One simulated frame as handed to a sink.
struct SimFrame {
  const FrameInput& input;                //!< what is written: noisy pose, depth and detections
  const std::vector<int>& detection_ids;  //!< GT id per detection (0 = spurious)
  const Render& truth;                    //!< the clean render (true depth, instance ids)
  const Pose& true_pose;                  //!< the camera pose the frame was rendered from
  const GtFrame& gt;
};

struct SimStats {
  int frames = 0;
  long long detections = 0;
  double render_s = 0, detect_s = 0, noise_s = 0, ground_truth_s = 0, sink_s = 0, total_s = 0;
};

struct SimOutput {
  std::uint64_t seed = 0;
  Apartment apartment;
  Script script;
  NoiseConfig noise;
  Intrinsics intrinsics;
  GroundTruth ground_truth;
  SimStats stats;
};

//! Runs the scenario and calls `sink` for each frame in order (an empty sink only records the
//! ground truth). Throws std::invalid_argument on bad options (unknown scenario or preset, image
//! size below 32 x 24, hfov outside (10, 170) degrees).
SimOutput simulate(const SimOptions& options,
                   const std::function<void(const SimFrame&)>& sink = {});

//! simulate() writing DIR: the dataset in POM's layout (detections.jsonl with "instance" keys),
//! narrations.jsonl, ground_truth.json (pom::write_ground_truth) and scenario.txt (the plan in
//! words). Earlier outputs in DIR are replaced.
SimOutput write_scenario(const SimOptions& options, const std::string& dir);

//! One JSON object per line: frame, stamp_ns, text, verb, objects, object_ids.
void write_narrations(const Script& script, const std::string& path);

//! Oracle detections of a render: one per instance id with at least `min_pixels` pixels, in
//! increasing id order; `ids` gets the instance id of each.
std::vector<Detection> oracle_detections_with_ids(const Render& r, const Apartment& apt,
                                                  int min_pixels, std::vector<int>& ids);

//! Ground-truth relations of every object from true boxes (see the header comment); `boxes`
//! and `in_hand` are indexed by id (index 0 unused).
std::vector<std::vector<RelatedObject>> true_relations(const std::vector<Aabb>& boxes,
                                                       const std::vector<bool>& in_hand);

}  // namespace pom::sim
