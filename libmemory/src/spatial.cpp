#include "pom/memory/spatial.hpp"

#include <algorithm>

namespace pom {

namespace {
constexpr double kEps = 1e-10;  // the authors' epsilon
}

double intersection_volume(const Aabb& a, const Aabb& b) {
  double v = 1.0;
  for (int i = 0; i < 3; ++i) {
    v *= std::max(0.0, std::min(a.max[i], b.max[i]) - std::max(a.min[i], b.min[i]));
  }
  return v;
}

double iou(const Aabb& a, const Aabb& b) {
  const double inter = intersection_volume(a, b);
  return inter / (a.volume() + b.volume() - inter + kEps);
}

double max_ios(const Aabb& a, const Aabb& b) {
  const double inter = intersection_volume(a, b);
  return std::max(inter / (a.volume() + kEps), inter / (b.volume() + kEps));
}

double vol_sim(const Aabb& a, const Aabb& b) {
  const double va = a.volume(), vb = b.volume();
  return std::min(va, vb) / (std::max(va, vb) + kEps);
}

}  // namespace pom
