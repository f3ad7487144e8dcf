#pragma once
// The world's up axis (docs/algorithms.md, conventions at the top: z up by default; habitat is
// y up). Wherever "height" appears (relations, support surfaces) it comes from here.

#include <string>

#include "pom/memory/aabb.hpp"

namespace pom {

struct UpAxis {
  int axis = 2;       //!< 0 = x, 1 = y, 2 = z
  double sign = 1.0;  //!< -1 when the named axis points down
  //! "x", "y", "z" with an optional sign ("-y"). Throws InputError.
  static UpAxis parse(const std::string& s);
  double height(const Eigen::Vector3d& p) const { return sign * p[axis]; }
  double top(const Aabb& b) const { return sign > 0 ? b.max[axis] : -b.min[axis]; }
  double bottom(const Aabb& b) const { return sign > 0 ? b.min[axis] : -b.max[axis]; }
};

}  // namespace pom
