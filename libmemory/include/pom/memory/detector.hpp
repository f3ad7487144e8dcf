#pragma once
// The 2D detector in front of Appendix B: what turns a frame into detections. Backends, chosen
// by `detector.type` in the engine config (config/memory.yaml; docs/algorithms.md, Detectors):
//  - "oracle": the detections the frame carries (a simulator, a labelled recording);
//  - "geometry": class-agnostic objects from depth alone, no model file (geometry_detector.hpp);
//  - "onnx": an open-vocabulary detector exported to ONNX (onnx_detector.hpp);
//  - "auto" (the default): "oracle" when the source carries detections, else "geometry".

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pom/memory/box_segmentation.hpp"
#include "pom/memory/frame.hpp"

namespace pom {

//! The geometry detector (ours; the paper detects with YOLO-World): the support planes of the
//! whole frame are removed and what stands on or in front of them is clustered, with the rules
//! of box_segmentation.hpp applied to the image instead of one box; each cluster that passes the
//! size and range gates below is one detection, its mask the cluster's pixels.
struct GeometryDetectorConfig {
  //! Planes and clusters (box_segmentation.hpp's rules). A frame holds more planes than a box
  //! (floor, walls, table tops, shelves), so more are fitted; the stride keeps it within a few
  //! milliseconds at 640x480.
  BoxSegmentationConfig segmentation = [] {
    BoxSegmentationConfig c;
    c.pixel_stride = 4;
    c.max_planes = 10;
    c.max_plane_attempts = 12;
    c.min_plane_fraction = 0.06;
    c.min_plane_share_of_all = 0.02;
    c.min_cluster_points = 12;
    c.plane_max_iterations = 100;
    c.plane_fit_stride = 8;
    c.support_min_extent = 0.9;
    c.support_band = 0.5;
    c.support_min_evidence = 0.05;
    c.plane_min_component = 0.05;
    c.support_max_tilt_deg = 15.0;
    c.wall_min_rise = 0.1;
    return c;
  }();
  //! Metres: a cluster whose median depth is farther is dropped (depth noise grows with z²: a
  //! Kinect's 1-2 cm at 1 m is 6-8 cm at 4 m, clusters there are mostly noise).
  double max_range = 4.0;
  //! Metres: a cluster whose largest 3D extent is smaller is dropped (noise, plane residue).
  double min_size = 0.05;
  //! Metres: a cluster whose largest 3D extent is larger is structure (a wall at a slant, a
  //! room corner, the rest of a sofa), not an object.
  double max_size = 2.0;
  //! Clusters with fewer mask pixels are dropped (at the frame's resolution).
  int min_mask_pixels = 150;
  //! Clusters whose mask covers less of their box are dropped: on real depth, the speckle of
  //! holes and mixed pixels (a black screen, the edge of a table) clusters into sparse blotches.
  double min_fill = 0.3;
  //! The category every geometry detection gets. One class for all: re-ID's IoS term and the
  //! duplicate merge only join boxes of one category, and a shape class read from one partial
  //! view flips between views, which would split an object (docs/algorithms.md, Detectors).
  std::string category = "object";
  //! The world's up axis (up_axis.hpp: "z", "-y", ...), turned into the camera frame with each
  //! frame's pose, so that horizontal planes below the camera are supports; "none" when the
  //! poses' world has no known up. The engine config's top-level up_axis unless set here.
  std::string up_axis = "z";
  //! Throws InputError naming the bad field.
  void validate() const;
};

//! An ONNX detector (YOLO-World or YOLOv8-seg style exports; onnx_detector.hpp).
struct OnnxDetectorConfig {
  std::string model_path;       //!< the .onnx file
  std::string vocabulary_path;  //!< one class name per line, in the model's class order
  //! Output layout: "yolo" (boxes + class scores, YOLO-World and YOLOv8 detection heads:
  //! [1, 4 + C, N]) or "yolo_seg" (YOLOv8-seg: [1, 4 + C + M, N] and prototypes [1, M, H, W]).
  std::string layout = "yolo";
  int input_width = 640, input_height = 640;  //!< the export's fixed input size
  double score_threshold = 0.25;              //!< per detection, the best class score
  double nms_iou = 0.45;                      //!< class-wise non-maximum suppression
  double mask_threshold = 0.5;                //!< yolo_seg: sigmoid(mask) above this is the object
  int max_detections = 100;
  //! Throws InputError naming the bad field.
  void validate() const;
};

struct DetectorConfig {
  //! "auto", "oracle", "geometry" or "onnx" (see the top of this file).
  std::string type = "auto";
  GeometryDetectorConfig geometry;
  OnnxDetectorConfig onnx;
  //! Throws InputError naming the bad field (only the chosen backend's section is checked).
  void validate() const;
};

//! Names accepted as DetectorConfig::type.
std::vector<std::string> detector_types();

class Detector {
 public:
  virtual ~Detector() = default;
  //! "oracle", "geometry", "onnx:<model stem>"; "auto" resolves per frame (backend_for()).
  virtual const std::string& name() const = 0;
  //! Detections of `frame` (its own detections are input only to the oracle). Masks are
  //! box-sized (Detection::mask). Throws InputError on a bad frame (depth of the wrong size or
  //! type, an image the model cannot take, model outputs that are not finite).
  virtual std::vector<Detection> detect(const FrameInput& frame) = 0;
};

//! The backend of `config.type`. For "auto", `source_has_detections` says whether the source
//! carries detections (a dataset's detections.jsonl, its boxes): oracle when true, geometry
//! when false; unknown (a live stream) decides per stream: oracle from the first frame that
//! carries detections on, geometry for the frames before it. Throws InputError on a bad config
//! or a model that cannot be loaded (naming the file and what was expected).
std::unique_ptr<Detector> make_detector(const DetectorConfig& config,
                                        std::optional<bool> source_has_detections = std::nullopt);

}  // namespace pom
