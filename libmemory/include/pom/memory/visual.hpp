#pragma once
// Visual similarity of Appendix C.1 (docs/algorithms.md, C.1):
// Visual = 0.15 · sigmoid(20 · (cos_CLIP − 0.925)) + 0.85 · cos_DINO.

#include "pom/memory/feature.hpp"

namespace pom {

struct VisualConfig {
  double clip_weight = 0.15;           //!< C.1
  double dino_weight = 0.85;           //!< C.1
  double clip_sigmoid_center = 0.925;  //!< authors' implementation (VideoAgent's CLIP sigmoid)
  double clip_sigmoid_slope = 20.0;    //!< authors' implementation; argument clipped to [−30, 30]
};

//! 1 / (1 + exp(−slope (c − center))), argument clipped to [−30, 30].
double clip_score(double cosine_clip, const VisualConfig& config = {});

//! Visual score of two objects from their OBJ (CLIP-kind) and DINO features. A missing pair of
//! features contributes 0 for its term. Throws FeatureModelMismatch on mixed models.
double visual_similarity(const Feature& obj_a, const Feature& dino_a, const Feature& obj_b,
                         const Feature& dino_b, const VisualConfig& config = {});

}  // namespace pom
