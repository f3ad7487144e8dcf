#include "pom/memory/frame.hpp"

#include <cmath>
#include <string>

#include "pom/memory/errors.hpp"
#include "pom/memory/limits.hpp"

namespace pom {
namespace {

std::string size_str(cv::Size s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}
std::string size_str(const cv::Mat& m) { return size_str(m.size()); }

}  // namespace

cv::Mat mask_over_box(const cv::Mat& mask, const cv::Rect& box, cv::Size image) {
  if (mask.empty()) return mask;
  const cv::Rect frame(cv::Point(0, 0), image);
  if (mask.size() == image) return mask(box & frame);
  if (mask.size() == box.size()) {
    if ((box & frame) != box) {
      throw InputError("box-sized mask: box (" + std::to_string(box.x) + ", " +
                       std::to_string(box.y) + ", " + size_str(box.size()) + ") leaves the " +
                       size_str(image) + " image");
    }
    return mask;
  }
  throw InputError("mask is " + size_str(mask) + ", neither the box (" + size_str(box.size()) +
                   ") nor the image (" + size_str(image) + ")");
}

cv::Mat full_size_mask(const cv::Mat& mask, const cv::Rect& box, cv::Size image) {
  if (mask.empty() || mask.size() == image) return mask;
  cv::Mat full = cv::Mat::zeros(image, CV_8UC1);
  mask_over_box(mask, box, image).copyTo(full(box));
  return full;
}

void validate_frame(const FrameInput& f) {
  const std::string where = "frame " + std::to_string(f.frame_id) + ": ";
  try {
    f.intrinsics.validate();
    f.pose.validate();
  } catch (const InputError& e) {
    throw InputError(where + e.what());
  }
  const int W = f.intrinsics.width, H = f.intrinsics.height;
  if (f.depth.empty()) throw InputError(where + "depth image is empty");
  if (f.depth.type() != CV_32FC1) {
    throw InputError(where + "depth must be CV_32FC1 metres (type " +
                     std::to_string(f.depth.type()) + ")");
  }
  if (f.depth.cols != W || f.depth.rows != H) {
    throw InputError(where + "depth is " + size_str(f.depth) + ", intrinsics say " +
                     std::to_string(W) + "x" + std::to_string(H));
  }
  if (!f.rgb.empty()) {
    if (f.rgb.type() != CV_8UC3) throw InputError(where + "rgb must be CV_8UC3 (BGR)");
    if (f.rgb.cols != W || f.rgb.rows != H) {
      throw InputError(where + "rgb is " + size_str(f.rgb) + ", depth is " + size_str(f.depth));
    }
  }
  try {
    check_detection_count(f.detections.size());
  } catch (const InputError& e) {
    throw InputError(where + e.what());
  }
  for (std::size_t i = 0; i < f.detections.size(); ++i) {
    const Detection& d = f.detections[i];
    check_category(d.category, where + "detection " + std::to_string(i));
    const std::string dw = where + "detection " + std::to_string(i) + " ('" + d.category + "'): ";
    if (!std::isfinite(d.score)) throw InputError(dw + "score is not finite");
    if (d.box.width <= 0 || d.box.height <= 0) {
      throw InputError(dw + "box has no area (" + std::to_string(d.box.width) + "x" +
                       std::to_string(d.box.height) + ")");
    }
    if ((d.box & cv::Rect(0, 0, W, H)).area() <= 0) {
      throw InputError(dw + "box lies outside the image");
    }
    if (!d.mask.empty()) {
      if (d.mask.type() != CV_8UC1) throw InputError(dw + "mask must be CV_8UC1");
      try {
        mask_over_box(d.mask, d.box, cv::Size(W, H));
      } catch (const InputError& e) {
        throw InputError(dw + e.what());
      }
    }
  }
}

cv::Mat depth_to_metres(const cv::Mat& depth_u16, double scale) {
  if (!(scale > 0) || !std::isfinite(scale)) {
    throw InputError("depth scale must be positive, got " + std::to_string(scale));
  }
  if (depth_u16.type() != CV_16UC1) {
    throw InputError("depth image must be 16-bit single channel (type " +
                     std::to_string(depth_u16.type()) + ")");
  }
  cv::Mat out;
  depth_u16.convertTo(out, CV_32FC1, 1.0 / scale);
  return out;
}

}  // namespace pom
