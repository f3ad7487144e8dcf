#pragma once
// Spatial similarity scores of Appendix C.2, with the epsilons of the authors' implementation
// (docs/algorithms.md, C.2).

#include "pom/memory/aabb.hpp"

namespace pom {

//! V∩: product of the per-axis overlaps, each clamped at 0.
double intersection_volume(const Aabb& a, const Aabb& b);
//! Spatial_IoU = V∩ / (V₁ + V₂ − V∩ + 1e-10).
double iou(const Aabb& a, const Aabb& b);
//! Spatial_MaxIoS = max(V∩ / (V₁ + 1e-10), V∩ / (V₂ + 1e-10)).
double max_ios(const Aabb& a, const Aabb& b);
//! Spatial_Vol_Sim = min(V₁, V₂) / (max(V₁, V₂) + 1e-10).
double vol_sim(const Aabb& a, const Aabb& b);

}  // namespace pom
