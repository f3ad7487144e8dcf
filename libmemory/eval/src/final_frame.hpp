#pragma once
// Private to pom::eval: the final frame of a GT object, shared by the metrics and the oracle.

#include <algorithm>

#include "pom/eval/ground_truth.hpp"

namespace pom {
namespace eval_detail {

//! The last frame <= t covered by a box segment of o, or -1.
inline FrameId final_frame_of(const GtObject& o, FrameId t) {
  FrameId best = -1;
  for (const auto& s : o.boxes) {
    if (s.from > t) break;
    best = std::min(s.to, t);
  }
  return best;
}

}  // namespace eval_detail
}  // namespace pom
