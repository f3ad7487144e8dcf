#pragma once
// Pinhole camera and camera-to-world pose. Camera frame: x right, y down, z forward (optical).
// Pixel (col u, row v) has its centre at integer coordinates, as in the authors' implementation
// (docs/algorithms.md, A): u = cx + fx x / z, v = cy + fy y / z.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>

namespace pom {

struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;

  //! The authors' convention: fx = fy = (W/2)/tan(hfov/2), cx = W/2, cy = H/2.
  static Intrinsics from_hfov(int width, int height, double hfov_rad);
  //! Throws InputError naming the bad field (non-finite, non-positive focal length, a size
  //! outside limits.hpp's image bounds).
  void validate() const;
  bool operator==(const Intrinsics& o) const {
    return fx == o.fx && fy == o.fy && cx == o.cx && cy == o.cy && width == o.width &&
           height == o.height;
  }
};

//! Camera-to-world rigid transform: p_world = R p_cam + t.
struct Pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  //! From TUM's `tx ty tz qx qy qz qw` (Hamilton, scalar last). The quaternion is normalised;
  //! a zero or non-finite quaternion throws InputError.
  static Pose from_tum(double tx, double ty, double tz, double qx, double qy, double qz, double qw);
  //! Throws InputError if any value is not finite, |t| > kMaxTranslationM (1e4 m) or R is not
  //! a rotation (|RᵀR − I| > kMaxRotationError = 1e-3, or det R <= 0); limits.hpp.
  void validate() const;

  Eigen::Vector3d to_world(const Eigen::Vector3d& p_cam) const { return R * p_cam + t; }
  Eigen::Vector3d to_camera(const Eigen::Vector3d& p_world) const {
    return R.transpose() * (p_world - t);
  }
  Eigen::Quaterniond quaternion() const { return Eigen::Quaterniond(R); }
};

//! Throws InputError unless |q| is 1 within kMaxRotationError (1e-3): a quaternion read from a
//! file (TUM's `qx qy qz qw`) that is far from unit is a wrong column or garbage, not a pose.
void check_unit_quaternion(double qx, double qy, double qz, double qw);

struct PixelProjection {
  double u = 0;      //!< column
  double v = 0;      //!< row
  double depth = 0;  //!< camera z of the point (planar depth), signed
};

//! Projects a world point. Returns nullopt for a point at or behind the plane z = min_depth:
//! unlike the authors' |z| (which mirrors points behind the camera into the image), a point
//! behind the camera has no pixel.
std::optional<PixelProjection> project(const Intrinsics& K, const Pose& pose,
                                       const Eigen::Vector3d& p_world, double min_depth = 1e-3);

//! Camera-frame point of pixel (u, v) at planar depth z.
inline Eigen::Vector3d back_project(const Intrinsics& K, double u, double v, double z) {
  return {(u - K.cx) * z / K.fx, (v - K.cy) * z / K.fy, z};
}

//! True when pixel (u, v) rounds to a pixel inside the image.
inline bool in_image(const Intrinsics& K, double u, double v) {
  return u >= -0.5 && v >= -0.5 && u < K.width - 0.5 && v < K.height - 0.5;
}

//! Camera-to-world pose of a camera at `eye` looking at `target`, with world `up` (optical
//! frame: x right, y down, z forward).
Pose look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
             const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

}  // namespace pom
