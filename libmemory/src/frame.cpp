#include "pom/memory/frame.hpp"

#include <cmath>
#include <string>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

std::string size_str(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows);
}

}  // namespace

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
  for (std::size_t i = 0; i < f.detections.size(); ++i) {
    const Detection& d = f.detections[i];
    const std::string dw = where + "detection " + std::to_string(i) + " ('" + d.category + "'): ";
    if (d.category.empty()) throw InputError(dw + "category is empty");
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
      if (d.mask.cols != W || d.mask.rows != H) {
        throw InputError(dw + "mask is " + size_str(d.mask) + ", image is " + std::to_string(W) +
                         "x" + std::to_string(H));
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
