#include "pom/io/overlay.hpp"

#include <algorithm>
#include <array>
#include <opencv2/imgproc.hpp>
#include <string>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

constexpr double kNear = 0.05;  //!< metres: edges are cut at this camera depth

cv::Scalar colour_of(ObjectId id) {
  // Hue steps of the golden angle: neighbouring ids get distant colours.
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(double((id * 137) % 180), 220, 255)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

cv::Point2d pixel(const Intrinsics& K, const Eigen::Vector3d& p) {
  return {K.cx + K.fx * p.x() / p.z(), K.cy + K.fy * p.y() / p.z()};
}

}  // namespace

cv::Mat draw_memory_boxes(const cv::Mat& bgr, const Intrinsics& K, const Pose& pose,
                          const Memory& memory, int* drawn) {
  if (bgr.empty() || bgr.type() != CV_8UC3 || bgr.cols != K.width || bgr.rows != K.height) {
    throw InputError("draw_memory_boxes: the image must be CV_8UC3 of the intrinsics' size");
  }
  cv::Mat out = bgr.clone();
  int count = 0;
  const cv::Rect frame(0, 0, out.cols, out.rows);
  for (const auto& [id, e] : memory.entries()) {
    if (e.status != TrackStatus::kConfirmed) continue;
    std::array<Eigen::Vector3d, 8> c;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d w((k & 1) ? e.box.max.x() : e.box.min.x(),
                              (k & 2) ? e.box.max.y() : e.box.min.y(),
                              (k & 4) ? e.box.max.z() : e.box.min.z());
      c[std::size_t(k)] = pose.to_camera(w);
    }
    const cv::Scalar colour = colour_of(id);
    bool any = false;
    cv::Point2d top(0, 1e18);
    for (int a = 0; a < 8; ++a) {
      for (int bit = 1; bit < 8; bit <<= 1) {
        const int b = a | bit;
        if (b == a) continue;
        Eigen::Vector3d p = c[std::size_t(a)], q = c[std::size_t(b)];
        if (p.z() < kNear && q.z() < kNear) continue;
        // Cut the edge at the near plane.
        if (p.z() < kNear) p = p + (q - p) * ((kNear - p.z()) / (q.z() - p.z()));
        if (q.z() < kNear) q = q + (p - q) * ((kNear - q.z()) / (p.z() - q.z()));
        cv::Point pi = pixel(K, p), qi = pixel(K, q);
        if (!cv::clipLine(frame, pi, qi)) continue;
        cv::line(out, pi, qi, colour, 2, cv::LINE_AA);
        any = true;
        if (pi.y < top.y) top = pi;
        if (qi.y < top.y) top = qi;
      }
    }
    if (!any) continue;
    ++count;
    const std::string label = std::to_string(id) + " " + e.category;
    const cv::Point at(std::clamp(int(top.x), 0, out.cols - 1),
                       std::clamp(int(top.y) - 4, 12, out.rows - 1));
    cv::putText(out, label, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar::all(0), 3, cv::LINE_AA);
    cv::putText(out, label, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, colour, 1, cv::LINE_AA);
  }
  if (drawn) *drawn = count;
  return out;
}

}  // namespace pom
