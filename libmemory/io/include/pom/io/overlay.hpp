#pragma once
// Pictures of a memory: its world boxes projected into a camera view (what `pom_offline --draw`
// writes), to look at what the memory holds against a real frame.

#include <opencv2/core.hpp>

#include "pom/memory/memory.hpp"

namespace pom {

//! A copy of `bgr` (CV_8UC3, the intrinsics' size) with the 12 edges of every confirmed entry's
//! box drawn as seen from `pose` (camera to world; edges cut at the camera's near plane, so a
//! box around or behind the camera draws only what lies in front), each box in a colour of its
//! id, labelled "id category" at its highest projected corner. Returns how many boxes had at
//! least one edge in view through `drawn` (when given). Throws InputError on a bad image.
cv::Mat draw_memory_boxes(const cv::Mat& bgr, const Intrinsics& K, const Pose& pose,
                          const Memory& memory, int* drawn = nullptr);

}  // namespace pom
