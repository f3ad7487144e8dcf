#pragma once
// Axis-aligned boxes in the world frame (metres), the 3D box of Appendix A.

#include <Eigen/Core>
#include <cstdint>

namespace pom {

//! A set of faces of an axis-aligned box, as bits: bit 2·axis is the min face, bit 2·axis + 1
//! the max face (x, y, z = axes 0, 1, 2).
using BoxFaces = std::uint8_t;
constexpr BoxFaces kNoFaces = 0;
constexpr BoxFaces kAllFaces = 0x3f;
constexpr BoxFaces face_bit(int axis, bool max_side) {
  return BoxFaces(1u << (2 * axis + (max_side ? 1 : 0)));
}

struct Aabb {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();

  Eigen::Vector3d extent() const { return (max - min).cwiseMax(0.0); }
  Eigen::Vector3d center() const { return 0.5 * (min + max); }
  double volume() const {
    const Eigen::Vector3d e = extent();
    return e.x() * e.y() * e.z();
  }
  //! Finite, with min <= max on every axis.
  bool valid() const {
    return min.allFinite() && max.allFinite() && (min.array() <= max.array()).all();
  }
  //! Inclusive containment, with the box grown by `tol` on every side.
  bool contains(const Eigen::Vector3d& p, double tol = 0.0) const {
    return (p.array() >= min.array() - tol).all() && (p.array() <= max.array() + tol).all();
  }
  bool intersects(const Aabb& o, double tol = 0.0) const {
    return (min.array() <= o.max.array() + tol).all() && (o.min.array() <= max.array() + tol).all();
  }
  Aabb grown(double d) const { return {min.array() - d, max.array() + d}; }
  bool operator==(const Aabb& o) const { return min == o.min && max == o.max; }
};

}  // namespace pom
