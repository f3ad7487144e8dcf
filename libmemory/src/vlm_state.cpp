#include "pom/memory/vlm_state.hpp"

#include <opencv2/imgproc.hpp>
#include <string>

#include "pom/memory/errors.hpp"

namespace pom {

std::vector<IdMarker> project_markers(const std::vector<ObjectId>& ids, const Memory& memory,
                                      const Intrinsics& K, const Pose& pose) {
  std::vector<IdMarker> out;
  for (ObjectId id : ids) {
    const ObjectEntry* e = memory.find(id);
    if (!e) continue;
    const auto p = project(K, pose, e->box.center());
    if (!p || !in_image(K, p->u, p->v)) continue;
    out.push_back({id, p->u, p->v});
  }
  return out;
}

void draw_id_markers(cv::Mat& bgr, const std::vector<IdMarker>& markers,
                     const IdMarkerStyle& style) {
  if (bgr.type() != CV_8UC3) throw InputError("draw_id_markers: the image must be 8-bit BGR");
  for (const IdMarker& m : markers) {
    // The authors truncate (int(col), int(row)); so do we, so that markers land on the same
    // pixels as theirs.
    const cv::Point c(int(m.u), int(m.v));
    cv::circle(bgr, c, style.radius, style.fill, cv::FILLED);
    cv::putText(bgr, std::to_string(m.id), c + cv::Point(style.text_dx, style.text_dy), style.font,
                style.font_scale, style.text, style.thickness);
  }
}

}  // namespace pom
