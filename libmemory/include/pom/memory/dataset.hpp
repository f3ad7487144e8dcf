#pragma once
// Reading a dataset folder into frames. Layouts:
//  - "pom": TUM RGB-D style rgb.txt, depth.txt, poses.txt (or groundtruth.txt) with
//    `timestamp tx ty tz qx qy qz qw` camera-to-world, intrinsics.yaml, optional detections.jsonl
//  - "tum": a TUM RGB-D sequence as distributed (rgb.txt, depth.txt, groundtruth.txt,
//    optionally associations.txt); intrinsics from intrinsics.yaml or the TUM preset named by
//    the folder (fr1/fr2/fr3)
//  - "tum_keyframes_bbox": the keyframe layout of ../shared/data/tum_fr3_cabinet_kf58_bbox
//    (index-keyed rgb.txt/depth.txt, truth_cam_poses.txt, bbox_2d_yolov2/ boxes)
// The format is documented in the README ("Dataset folder").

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
};

class Dataset {
 public:
  //! Reads the folder's index files. Throws InputError naming the file and line on any problem
  //! (missing file, malformed line, NaN pose, unknown layout).
  static Dataset open(const std::string& dir);

  const std::string& dir() const { return dir_; }
  const std::string& layout() const { return layout_; }
  const Intrinsics& intrinsics() const { return intrinsics_; }
  double depth_scale() const { return depth_scale_; }  //!< raw 16-bit value per metre
  std::size_t size() const { return frames_.size(); }
  const DatasetFrameSpec& spec(std::size_t i) const { return frames_.at(i); }
  //! Loads images, converts depth to metres, reads masks. Throws InputError on an unreadable
  //! or wrongly sized image.
  FrameInput load(std::size_t i) const;

 private:
  std::string dir_, layout_;
  Intrinsics intrinsics_;
  double depth_scale_ = 5000.0;
  std::vector<DatasetFrameSpec> frames_;
};

}  // namespace pom
