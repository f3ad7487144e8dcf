#pragma once
// The "onnx" detector (detector.hpp): an open-vocabulary detector exported to ONNX with a fixed
// vocabulary, run through OpenCV DNN (docs/models.md has the exports).
//
// Layouts (what ultralytics exports):
//  - "yolo": one output [1, 4 + C, N] — per candidate n: box centre x, centre y, width, height in
//    input pixels, then C class scores (already sigmoid-ed). YOLO-World with set_classes() and
//    YOLOv8 detection heads.
//  - "yolo_seg": YOLOv8-seg — [1, 4 + C + M, N] (the same, then M mask coefficients) and the
//    prototypes [1, M, Hp, Wp] (Hp = input height / 4). A mask is sigmoid(coefficients ·
//    prototypes), cut to its box, above mask_threshold.
// C is the number of lines of the vocabulary file; M and N are read from the outputs.
//
// Preprocessing: letterbox (ultralytics' LetterBox, centred): resize by r = min(W / w, H / h)
// with bilinear interpolation, pad to W x H with grey 114, RGB, 0..1, NCHW. Decoding: the best
// class per candidate, kept when its score is at least score_threshold, boxes mapped back through
// the letterbox and clipped to the image, class-wise NMS at nms_iou, the max_detections best.
// Box-only layouts give detections without masks: lifting segments their boxes from depth
// (box_segmentation.hpp).

#include <memory>

#include "pom/memory/detector.hpp"

namespace pom {

//! Loads the model and the vocabulary and checks them with a dry run: a file that is missing,
//! not ONNX or truncated, a vocabulary of the wrong length, outputs of the wrong shape for the
//! layout and input size — each an InputError naming the file and the expected shape.
std::unique_ptr<Detector> make_onnx_detector(const OnnxDetectorConfig& config);

//! Letterbox geometry: image pixel (x, y) is input pixel (x * scale + pad_x, y * scale + pad_y).
struct Letterbox {
  double scale = 1;
  int pad_x = 0, pad_y = 0;
  cv::Size resized;  //!< the image's size inside the input
};
Letterbox letterbox_geometry(cv::Size image, cv::Size input);
//! The network input (1 x 3 x H x W float, RGB, 0..1) of a BGR image.
cv::Mat letterbox_blob(const cv::Mat& bgr, cv::Size input, Letterbox* geometry = nullptr);

}  // namespace pom
