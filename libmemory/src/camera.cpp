#include "pom/memory/camera.hpp"

#include <cmath>
#include <cstdio>
#include <string>

#include "pom/memory/errors.hpp"
#include "pom/memory/limits.hpp"

namespace pom {

Intrinsics Intrinsics::from_hfov(int width, int height, double hfov_rad) {
  if (!(hfov_rad > 0.0 && hfov_rad < M_PI)) {
    throw InputError("intrinsics: hfov must be in (0, pi) radians, got " +
                     std::to_string(hfov_rad));
  }
  Intrinsics K;
  K.width = width;
  K.height = height;
  K.fx = K.fy = (width / 2.0) / std::tan(hfov_rad / 2.0);
  K.cx = width / 2.0;
  K.cy = height / 2.0;
  K.validate();
  return K;
}

void Intrinsics::validate() const {
  auto bad = [](const char* field, double v) {
    throw InputError(std::string("intrinsics: ") + field + " = " + std::to_string(v) +
                     " is not valid");
  };
  if (!(std::isfinite(fx) && fx > 0)) bad("fx", fx);
  if (!(std::isfinite(fy) && fy > 0)) bad("fy", fy);
  if (!std::isfinite(cx)) bad("cx", cx);
  if (!std::isfinite(cy)) bad("cy", cy);
  check_image_size(width, height, "intrinsics: the image");
}

Pose Pose::from_tum(double tx, double ty, double tz, double qx, double qy, double qz, double qw) {
  Eigen::Quaterniond q(qw, qx, qy, qz);
  const double n = q.norm();
  if (!std::isfinite(n) || n < 1e-9) {
    throw InputError("pose: quaternion (" + std::to_string(qx) + ", " + std::to_string(qy) + ", " +
                     std::to_string(qz) + ", " + std::to_string(qw) + ") is zero or not finite");
  }
  Pose p;
  p.R = q.normalized().toRotationMatrix();
  p.t = Eigen::Vector3d(tx, ty, tz);
  p.validate();
  return p;
}

void check_unit_quaternion(double qx, double qy, double qz, double qw) {
  const double n = std::sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
  if (!(std::abs(n - 1.0) <= kMaxRotationError)) {
    throw InputError("pose: quaternion (" + std::to_string(qx) + ", " + std::to_string(qy) + ", " +
                     std::to_string(qz) + ", " + std::to_string(qw) + ") has norm " +
                     std::to_string(n) + " (must be 1 within " + std::to_string(kMaxRotationError) +
                     ")");
  }
}

void Pose::validate() const {
  if (!t.allFinite()) throw InputError("pose: translation is not finite");
  if (!R.allFinite()) throw InputError("pose: rotation is not finite");
  if (t.stableNorm() > kMaxTranslationM) {  // stable: the norm of (1e300, 0, 0) is 1e300
    char where[96];
    std::snprintf(where, sizeof where, "(%g, %g, %g) is %g m", t.x(), t.y(), t.z(), t.stableNorm());
    throw InputError(std::string("pose: translation ") + where + " from the origin (at most " +
                     std::to_string(int(kMaxTranslationM)) + " m)");
  }
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (ortho > kMaxRotationError || !(R.determinant() > 0)) {
    throw InputError("pose: rotation is not a proper rotation (|RᵀR − I| = " +
                     std::to_string(ortho) + ", det = " + std::to_string(R.determinant()) + ")");
  }
}

std::optional<PixelProjection> project(const Intrinsics& K, const Pose& pose,
                                       const Eigen::Vector3d& p_world, double min_depth) {
  const Eigen::Vector3d p = pose.to_camera(p_world);
  if (!(p.z() > min_depth)) return std::nullopt;
  return PixelProjection{K.cx + K.fx * p.x() / p.z(), K.cy + K.fy * p.y() / p.z(), p.z()};
}

Pose look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(up);
  if (x.norm() < 1e-9) x = z.unitOrthogonal();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Pose p;
  p.R.col(0) = x;
  p.R.col(1) = y;
  p.R.col(2) = z;
  p.t = eye;
  return p;
}

}  // namespace pom
