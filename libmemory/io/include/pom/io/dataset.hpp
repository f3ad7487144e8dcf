#pragma once
// Reading a dataset folder into frames. The layout is detected from the files present, in this
// order (the first match wins):
//
//  - "tum_keyframes_bbox" (truth_cam_poses.txt or bbox_2d_yolov2/ present): the keyframe layout of
//    tum_fr3_cabinet_kf58_bbox, one of the real TUM fixtures (CMake variable
//    POM_SHARED_DATA_DIR), exactly as it is. rgb.txt / depth.txt are
//    `index path` (the first column is the keyframe index, not a time); line i of
//    truth_cam_poses.txt (tab separated, a trailing tab allowed) is keyframe i:
//    `timestamp tx ty tz qx qy qz qw`, camera to world; the frame's stamp is that timestamp.
//    bbox_2d_yolov2/NNNN_yolo2_0.15.txt (NNNN = keyframe index) holds `x y w h score` lines,
//    category "cabinet" (the source repository's loader hard-codes it); a missing or empty file
//    means no detection. Intrinsics: intrinsics.yaml if present, else the TUM fr3 preset
//    (the images are undistorted). Depth scale 5000.
//  - "pom" (poses.txt present, or intrinsics.yaml without groundtruth.txt): our own layout, what
//  the simulator writes.
//    intrinsics.yaml (required): width, height, depth_scale and either fx, fy, cx, cy or
//    hfov_deg (Intrinsics::from_hfov: fx = fy = (W/2)/tan(hfov/2), cx = W/2, cy = H/2); any other
//    key is an error (a typo must not fall back to a default silently).
//    rgb.txt, depth.txt (`timestamp path`, '#' comments) and poses.txt (`timestamp tx ty tz qx
//    qy qz qw`, camera to world) are read line by line: entry i of each file is frame i, so the
//    three must have the same number of entries and the depth and pose stamps of entry i must
//    equal the rgb stamp within DatasetConfig::pom_max_dt_ns. The stamp is the rgb stamp.
//  - "tum" (groundtruth.txt present): a TUM RGB-D sequence as distributed (rgb.txt, depth.txt,
//    groundtruth.txt). Each rgb entry is paired with the depth entry nearest in time and is
//    skipped when that is more than max_depth_dt_ns away (20 ms); its pose is interpolated
//    from groundtruth.txt at the rgb stamp (linear translation, quaternion slerp between the
//    two samples that bracket it, the nearest sample at either end) and the entry is skipped
//    when no gt sample is within max_pose_dt_ns (50 ms). associations.txt, when present, is
//    not read: its column count differs between tools (4 for associate.py, 12 in our fr1
//    subset) and the rules above reproduce the pairing from the raw lists. Depth scale 5000.
//    Intrinsics: intrinsics.yaml if present, else the TUM preset named by the folder
//    ("fr1"/"freiburg1": fx = fy = 525, cx = 319.5, cy = 239.5, the values TUM recommends for
//    the registered depth; "fr2": 520.9, 521.0, 325.1, 249.7; "fr3": 535.4, 539.2, 320.1,
//    247.6; all 640x480), else InputError.
//
// "pom" and "tum" may also have detections.jsonl: one JSON object per line,
//   {"frame": 12, "detections": [{"category": "mug", "score": 0.9, "box": [x, y, w, h],
//                                 "mask": "masks/000012_03.png"}]}
// where "frame" is the 0-based frame index of this Dataset (after the tum association rules
// drop frames), not a timestamp. Several lines for one frame add up. score defaults to 1;
// box corners are rounded to the nearest pixel (x1 = round(x), x2 = round(x + w)); mask is
// optional, relative to the folder, a PNG of the image size whose non-zero pixels are the
// object (only the part inside the box is read). Unknown JSON keys are ignored (room for ids,
// stamps, ...). Blank lines are skipped. In intrinsics.yaml of "tum" and "tum_keyframes_bbox",
// depth_scale is optional (5000).
//
// All timestamps are decimal seconds parsed exactly into nanoseconds. Rgb, depth and gt stamps
// must increase strictly within their file. Every malformed thing throws InputError whose
// message starts with the file (and `:line` when there is one).
//
// Bounds (pom/memory/limits.hpp, the same as the node graph's) refuse one frame, not the
// dataset: open() notes the reason in the frame's spec, load() throws it, and the other frames
// are read as usual. A frame is refused when
//  - a file it names (rgb, depth, a mask) resolves outside the dataset folder, symbolic links
//    and ".." followed (`../../etc/passwd`); the message names the path as written and where
//    it leads;
//  - its pose has a quaternion whose norm is not 1 within 1e-3, or a translation farther than
//    1e4 m from the origin (tum: a frame interpolated from such a sample);
//  - it has more than 4096 detections (all lines of detections.jsonl for it together), or a
//    category longer than 128 bytes.
// Images are checked from their header (PNG or JPEG only; image_header.hpp) against the
// intrinsics before they are decoded, so a small file that claims 16000x16000 pixels costs
// nothing. Masks are decoded by load(), one at a time, and only their box is kept
// (Detection::mask is box-sized; a masked detection's box is clipped to the image).

#include <optional>
#include <string>
#include <vector>

#include "pom/memory/frame.hpp"

namespace pom {

struct DetectionSpec {
  std::string category;
  double score = 1.0;
  cv::Rect box;
  std::string mask_path;  //!< absolute; empty = no mask
};

struct DatasetFrameSpec {
  FrameId frame_id = -1;  //!< 0-based index in the sequence
  StampNs stamp = 0;
  std::string rgb_path, depth_path;  //!< absolute
  Pose pose;
  std::vector<DetectionSpec> detections;
  //! Why load() refuses this frame (file:line and the bound it passed); empty: it is read.
  std::string error;
};

//! Association tolerances (see the layout notes above).
struct DatasetConfig {
  StampNs max_depth_dt_ns = 20'000'000;  //!< tum: rgb ↔ nearest depth, else the frame is skipped
  StampNs max_pose_dt_ns = 50'000'000;   //!< tum: rgb ↔ nearest gt sample, else skipped
  StampNs pom_max_dt_ns = 1'000'000;     //!< pom: entry i of depth/poses vs rgb, else InputError
};

class Dataset {
 public:
  //! Reads the folder's index files. Throws InputError naming the file and line on any problem
  //! (missing file, malformed line, NaN pose, unknown layout).
  static Dataset open(const std::string& dir);
  static Dataset open(const std::string& dir, const DatasetConfig& config);

  const std::string& dir() const { return dir_; }
  const std::string& layout() const { return layout_; }
  const Intrinsics& intrinsics() const { return intrinsics_; }
  double depth_scale() const { return depth_scale_; }  //!< raw 16-bit value per metre
  std::size_t size() const { return frames_.size(); }
  const DatasetFrameSpec& spec(std::size_t i) const { return frames_.at(i); }
  //! Loads images, converts depth to metres, reads masks. Throws InputError on a refused frame
  //! (spec(i).error) or an unreadable or wrongly sized image.
  FrameInput load(std::size_t i) const;
  //! rgb entries dropped by the tum association rules (0 for the other layouts).
  std::size_t skipped() const { return skipped_; }

 private:
  std::string dir_, layout_;
  Intrinsics intrinsics_;
  double depth_scale_ = 5000.0;
  std::vector<DatasetFrameSpec> frames_;
  std::size_t skipped_ = 0;
};

}  // namespace pom
