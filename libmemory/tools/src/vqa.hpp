#pragma once
// Private to the toolbox: the VQA tools' two backends (a VLM through ChatBackend, or answers
// from the memory) and the keyframe geometry of object_vqa (projected box, drawing).

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pom/memory/camera.hpp"
#include "pom/memory/memory.hpp"
#include "pom/tools/text_match.hpp"

namespace pom::llm {
class ChatBackend;
}

namespace pom::tools {

struct VqaContext {
  std::string question;
  std::vector<const ObjectEntry*> objects;  //!< what the image shows (a frame's visible objects)
  const Memory& memory;
  const TextMatcher& matcher;
  const ObjectEntry* object = nullptr;  //!< object_vqa: the object asked about
  std::string subject;                  //!< "frame 12 at 3.40 s", "mug 3"
};

struct VqaReply {
  std::string description;
  std::string answer;
  bool needs_vlm = false;  //!< the memory could not answer the question
};

//! Appendix F's VQA: the VLM first describes the image, then answers. Throws llm::ChatError.
VqaReply ask_vlm(llm::ChatBackend& vlm, const VqaContext& ctx, const std::string& jpeg);
//! The built-in: counts, colours, states, relations and positions from the memory; for
//! anything else it says plainly that the question needs a VLM.
VqaReply answer_from_memory(const VqaContext& ctx);

//! How good a view of `box` a camera gives: projected area (pixels) times the share of the
//! box's corners in front of the camera and inside the image; 0 when it is not in view.
//! `corners` receives the 8 projected corners.
double projected_score(const Aabb& box, const Pose& pose, const Intrinsics& K,
                       std::vector<cv::Point2d>& corners);
//! Draws the 12 edges of a projected box (corners from projected_score) in red.
void draw_box(cv::Mat& bgr, const std::vector<cv::Point2d>& corners);

}  // namespace pom::tools
