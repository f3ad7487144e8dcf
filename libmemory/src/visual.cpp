#include "pom/memory/visual.hpp"

#include <algorithm>
#include <cmath>

namespace pom {

double clip_score(double c, const VisualConfig& config) {
  const double x =
      std::clamp(config.clip_sigmoid_slope * (c - config.clip_sigmoid_center), -30.0, 30.0);
  return 1.0 / (1.0 + std::exp(-x));
}

double visual_similarity(const Feature& obj_a, const Feature& dino_a, const Feature& obj_b,
                         const Feature& dino_b, const VisualConfig& config) {
  double score = 0.0;
  if (!obj_a.empty() && !obj_b.empty()) {
    score += config.clip_weight * clip_score(cosine(obj_a, obj_b), config);
  }
  if (!dino_a.empty() && !dino_b.empty()) {
    // Raw cosine, no sigmoid (the authors' implementation).
    score += config.dino_weight * cosine(dino_a, dino_b);
  }
  return score;
}

}  // namespace pom
