// The only translation unit of the detectors that includes OpenCV DNN.
#include "pom/memory/onnx_detector.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "pom/memory/errors.hpp"
#include "pom/memory/limits.hpp"

namespace pom {
namespace {

[[noreturn]] void bad_field(const std::string& field, const std::string& rule) {
  throw InputError("detector.onnx: " + field + " " + rule);
}

std::string shape_text(const cv::Mat& m) {
  std::string s = "[";
  for (int i = 0; i < m.dims; ++i) s += (i ? ", " : "") + std::to_string(m.size[i]);
  return s + "]";
}

std::vector<std::string> read_vocabulary(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("onnx detector: vocabulary file '" + path + "' cannot be read");
  std::vector<std::string> names;
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (line.size() > kMaxCategoryBytes) {
      throw InputError("onnx detector: vocabulary '" + path + "':" + std::to_string(line_no) +
                       ": a class name longer than " + std::to_string(kMaxCategoryBytes) +
                       " bytes");
    }
    names.push_back(line);
  }
  if (names.empty()) throw InputError("onnx detector: vocabulary file '" + path + "' is empty");
  return names;
}

class OnnxDetector final : public Detector {
 public:
  explicit OnnxDetector(const OnnxDetectorConfig& config) : config_(config) {
    config_.validate();
    const std::filesystem::path path(config_.model_path);
    name_ = "onnx:" + path.stem().string();
    vocabulary_ = read_vocabulary(config_.vocabulary_path);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) {
      throw InputError("onnx detector: model file '" + config_.model_path +
                       "' does not exist or is not a regular file");
    }
    try {
      net_ = cv::dnn::readNetFromONNX(config_.model_path);
    } catch (const cv::Exception& e) {
      throw InputError(
          "onnx detector: cannot load model '" + config_.model_path +
          "' (not an ONNX file, truncated, or an operator OpenCV DNN lacks): " + e.what());
    }
    if (net_.empty()) {
      throw InputError("onnx detector: model '" + config_.model_path + "' has no layers");
    }
    // Dry run on a grey image of the input size: the output shapes must be the layout's.
    const cv::Mat grey(config_.input_height, config_.input_width, CV_8UC3, cv::Scalar::all(114));
    std::vector<cv::Mat> outs;
    try {
      outs = forward(letterbox_blob(grey, input_size()));
    } catch (const InputError& e) {
      throw InputError("onnx detector: model '" + config_.model_path + "' fails on a " +
                       expected_input() + " input: " + e.what());
    }
    check_outputs(outs);
  }

  const std::string& name() const override { return name_; }

  std::vector<Detection> detect(const FrameInput& frame) override {
    const cv::Mat& bgr = frame.rgb;
    if (bgr.empty() || bgr.type() != CV_8UC3) {
      throw InputError("onnx detector '" + name_ + "': frame " + std::to_string(frame.frame_id) +
                       " has no BGR colour image");
    }
    Letterbox lb;
    const std::vector<cv::Mat> outs = forward(letterbox_blob(bgr, input_size(), &lb));
    check_outputs(outs);
    const cv::Mat& head = outs[std::size_t(head_)];
    for (const cv::Mat& o : outs) {
      if (!cv::checkRange(o)) {
        throw InputError("onnx detector '" + name_ + "': frame " + std::to_string(frame.frame_id) +
                         ": the model output " + shape_text(o) + " holds NaN or infinite values");
      }
    }
    return decode(head, lb, bgr.size(), outs);
  }

 private:
  cv::Size input_size() const { return {config_.input_width, config_.input_height}; }
  std::string expected_input() const {
    return "[1, 3, " + std::to_string(config_.input_height) + ", " +
           std::to_string(config_.input_width) + "]";
  }
  int classes() const { return int(vocabulary_.size()); }

  std::vector<cv::Mat> forward(const cv::Mat& blob) {
    std::vector<cv::Mat> outs;
    try {
      net_.setInput(blob);
      net_.forward(outs, net_.getUnconnectedOutLayersNames());
    } catch (const cv::Exception& e) {
      throw InputError(std::string("forward pass failed: ") + e.what());
    }
    for (cv::Mat& o : outs) {
      if (o.depth() != CV_32F) o.convertTo(o, CV_32F);
      if (!o.isContinuous()) o = o.clone();
    }
    return outs;
  }

  //! Finds the head (and the prototypes) among the outputs and checks their shapes.
  void check_outputs(const std::vector<cv::Mat>& outs) {
    const bool seg = config_.layout == "yolo_seg";
    const std::string want_head = seg ? "[1, 4 + " + std::to_string(classes()) + " classes + M, N]"
                                      : "[1, 4 + " + std::to_string(classes()) + " classes, N]";
    auto fail = [&](const std::string& what) {
      std::string got;
      for (const cv::Mat& o : outs) got += (got.empty() ? "" : ", ") + shape_text(o);
      throw InputError("onnx detector: model '" + config_.model_path + "' for input " +
                       expected_input() + " with the vocabulary '" + config_.vocabulary_path +
                       "' (" + std::to_string(classes()) + " names): " + what + "; expected " +
                       want_head + (seg ? " and prototypes [1, M, H/4, W/4]" : "") + ", got " +
                       (got.empty() ? "no output" : got));
    };
    head_ = proto_ = -1;
    for (std::size_t i = 0; i < outs.size(); ++i) {
      if (outs[i].dims == 3 && head_ < 0) head_ = int(i);
      if (outs[i].dims == 4 && proto_ < 0) proto_ = int(i);
    }
    if (head_ < 0) fail("no output of 3 dimensions");
    const cv::Mat& h = outs[std::size_t(head_)];
    if (h.size[0] != 1 || h.size[2] < 1) fail("the head is not [1, rows, N]");
    if (!seg) {
      if (h.size[1] != 4 + classes()) fail("the head's rows are not 4 + the vocabulary's size");
      masks_ = 0;
      return;
    }
    if (proto_ < 0) fail("no prototype output of 4 dimensions");
    const cv::Mat& p = outs[std::size_t(proto_)];
    masks_ = p.size[1];
    if (p.size[0] != 1 || masks_ < 1) fail("the prototypes are not [1, M, H, W]");
    if (h.size[1] != 4 + classes() + masks_) {
      fail("the head's rows are not 4 + the vocabulary's size + M = " +
           std::to_string(4 + classes() + masks_));
    }
  }

  std::vector<Detection> decode(const cv::Mat& head, const Letterbox& lb, cv::Size image,
                                const std::vector<cv::Mat>& outs) const {
    const int n = head.size[2];
    const float* data = head.ptr<float>();
    auto at = [&](int r, int i) { return data[std::size_t(r) * std::size_t(n) + std::size_t(i)]; };
    std::vector<cv::Rect> boxes;
    std::vector<float> scores;
    std::vector<int> cls, cand;
    const cv::Rect frame_rect(0, 0, image.width, image.height);
    for (int i = 0; i < n; ++i) {
      int best = 0;
      float score = at(4, i);
      for (int c = 1; c < classes(); ++c) {
        if (at(4 + c, i) > score) {
          score = at(4 + c, i);
          best = c;
        }
      }
      if (!(score >= config_.score_threshold)) continue;
      const double cx = at(0, i), cy = at(1, i), w = at(2, i), h = at(3, i);
      const double x0 = (cx - w / 2 - lb.pad_x) / lb.scale, y0 = (cy - h / 2 - lb.pad_y) / lb.scale;
      const double x1 = (cx + w / 2 - lb.pad_x) / lb.scale, y1 = (cy + h / 2 - lb.pad_y) / lb.scale;
      const cv::Rect r = cv::Rect(cv::Point(int(std::floor(x0)), int(std::floor(y0))),
                                  cv::Point(int(std::ceil(x1)), int(std::ceil(y1)))) &
                         frame_rect;
      if (r.area() <= 0) continue;
      boxes.push_back(r);
      scores.push_back(score);
      cls.push_back(best);
      cand.push_back(i);
    }
    // Class-wise NMS: boxes of different classes never suppress each other (ultralytics'
    // agnostic=False), done by shifting each class to its own region, as ultralytics does.
    std::vector<cv::Rect> shifted(boxes.size());
    const int offset = std::max(image.width, image.height) + 1;
    for (std::size_t k = 0; k < boxes.size(); ++k) {
      shifted[k] = boxes[k] + cv::Point(cls[k] * offset, 0);
    }
    std::vector<int> keep;
    cv::dnn::NMSBoxes(shifted, scores, float(config_.score_threshold), float(config_.nms_iou), keep,
                      1.f, config_.max_detections);
    std::vector<Detection> out;
    for (const int k : keep) {
      Detection d;
      d.category = vocabulary_[std::size_t(cls[std::size_t(k)])];
      d.score = scores[std::size_t(k)];
      d.box = boxes[std::size_t(k)];
      if (masks_ > 0) d.mask = mask_of(head, cand[std::size_t(k)], d.box, lb, image, outs);
      out.push_back(std::move(d));
    }
    return out;
  }

  //! sigmoid(coefficients · prototypes) → input size → the image part of the letterbox → the
  //! image size → the box, above mask_threshold (box-sized CV_8UC1, 255 = object).
  cv::Mat mask_of(const cv::Mat& head, int i, const cv::Rect& box, const Letterbox& lb,
                  cv::Size image, const std::vector<cv::Mat>& outs) const {
    const cv::Mat& protos = outs[std::size_t(proto_)];
    const int ph = protos.size[2], pw = protos.size[3], n = head.size[2];
    const float* data = head.ptr<float>();
    cv::Mat coeff(1, masks_, CV_32F);
    for (int m = 0; m < masks_; ++m) {
      coeff.at<float>(0, m) =
          data[std::size_t(4 + classes() + m) * std::size_t(n) + std::size_t(i)];
    }
    const cv::Mat p(masks_, ph * pw, CV_32F, const_cast<float*>(protos.ptr<float>()));
    const cv::Mat flat = coeff * p;
    const cv::Mat logits = flat.reshape(1, ph);
    cv::Mat up;
    cv::resize(logits, up, input_size(), 0, 0, cv::INTER_LINEAR);
    const cv::Rect inner = cv::Rect(lb.pad_x, lb.pad_y, lb.resized.width, lb.resized.height) &
                           cv::Rect(0, 0, up.cols, up.rows);
    cv::Mat full;
    cv::resize(up(inner), full, image, 0, 0, cv::INTER_LINEAR);
    // sigmoid(x) > t  ⇔  x > log(t / (1 − t))
    const double t = config_.mask_threshold;
    return full(box) > std::log(t / (1 - t));
  }

  OnnxDetectorConfig config_;
  std::string name_;
  std::vector<std::string> vocabulary_;
  cv::dnn::Net net_;
  int head_ = -1, proto_ = -1, masks_ = 0;
};

}  // namespace

void OnnxDetectorConfig::validate() const {
  if (model_path.empty()) bad_field("model", "is required");
  if (vocabulary_path.empty()) bad_field("vocabulary", "is required");
  if (layout != "yolo" && layout != "yolo_seg") {
    bad_field("layout", "must be yolo or yolo_seg, got '" + layout + "'");
  }
  if (input_width < 32 || input_height < 32 || input_width > 4096 || input_height > 4096) {
    bad_field("input_width/input_height", "must be in [32, 4096]");
  }
  if (!(score_threshold > 0 && score_threshold <= 1))
    bad_field("score_threshold", "must be in (0, 1]");
  if (!(nms_iou > 0 && nms_iou <= 1)) bad_field("nms_iou", "must be in (0, 1]");
  if (!(mask_threshold > 0 && mask_threshold < 1)) bad_field("mask_threshold", "must be in (0, 1)");
  if (max_detections < 1 || max_detections > int(kMaxDetectionsPerFrame)) {
    bad_field("max_detections", "must be in [1, " + std::to_string(kMaxDetectionsPerFrame) + "]");
  }
}

Letterbox letterbox_geometry(cv::Size image, cv::Size input) {
  Letterbox lb;
  lb.scale = std::min(double(input.width) / image.width, double(input.height) / image.height);
  lb.resized =
      cv::Size(int(std::lround(image.width * lb.scale)), int(std::lround(image.height * lb.scale)));
  // ultralytics: top = round(dh - 0.1), left = round(dw - 0.1) with dw, dh the half paddings.
  lb.pad_x = int(std::lround((input.width - lb.resized.width) / 2.0 - 0.1));
  lb.pad_y = int(std::lround((input.height - lb.resized.height) / 2.0 - 0.1));
  return lb;
}

cv::Mat letterbox_blob(const cv::Mat& bgr, cv::Size input, Letterbox* geometry) {
  const Letterbox lb = letterbox_geometry(bgr.size(), input);
  cv::Mat canvas(input, CV_8UC3, cv::Scalar::all(114));
  cv::Mat resized = bgr;
  if (lb.resized != bgr.size()) cv::resize(bgr, resized, lb.resized, 0, 0, cv::INTER_LINEAR);
  resized.copyTo(canvas(cv::Rect(cv::Point(lb.pad_x, lb.pad_y), lb.resized)));
  if (geometry) *geometry = lb;
  return cv::dnn::blobFromImage(canvas, 1.0 / 255, cv::Size(), cv::Scalar(), /*swapRB=*/true, false,
                                CV_32F);
}

std::unique_ptr<Detector> make_onnx_detector(const OnnxDetectorConfig& config) {
  return std::make_unique<OnnxDetector>(config);
}

}  // namespace pom
