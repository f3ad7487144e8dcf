#pragma once
// CPU ray caster of the apartment simulator: axis-aligned boxes, oriented boxes (rotating
// doors, a tilted laptop screen), vertical cylinders and spheres, with libmemory's camera model
// (pom::Intrinsics, camera-to-world pom::Pose, optical frame x right / y down / z forward,
// planar depth). Output: shaded and textured BGR image, metric depth, instance ids.
//
// Speed: no pixel is tested against every primitive. Each primitive's corners are moved into
// the camera frame, clipped against the near plane and projected; the convex hull of those
// points bounds its image exactly (primitives are convex), and only the pixels inside that
// hull, row span by row span, are ray-tested, front to back with a z-buffer (a pixel whose
// current depth is already nearer than the primitive's nearest point is skipped).

#include <opencv2/core.hpp>
#include <vector>

#include "pom/memory/aabb.hpp"
#include "pom/memory/camera.hpp"

namespace pom::sim {

//! One rendered view.
struct Render {
  cv::Mat rgb;       //!< CV_8UC3 BGR
  cv::Mat depth;     //!< CV_32FC1 metres (planar), 0 where nothing is hit
  cv::Mat instance;  //!< CV_32SC1, instance id of the visible surface (0 = background)
};

enum class Shape { kBox, kOrientedBox, kCylinder, kSphere };

//! Surface patterns, evaluated in the primitive's own coordinates (they move with it).
enum class Pattern {
  kPlain,
  kStripes,  //!< stripes of period `scale` along the face's first axis
  kChecker,  //!< checkerboard of cell `scale`
  kTiles,    //!< tiles of size `scale` with grout lines in colour2
  kWood,     //!< wavy grain of period `scale`
  kDots,     //!< dots of colour2 on a grid of `scale`
  kBand,     //!< colour2 on the middle third of the height (labels of cans, book spines)
  kNoise,    //!< per-cell brightness noise of cell `scale`
};

struct Material {
  cv::Vec3b colour{128, 128, 128};  //!< BGR base colour
  cv::Vec3b colour2{64, 64, 64};    //!< BGR second colour of the pattern
  Pattern pattern = Pattern::kPlain;
  double scale = 0.05;     //!< pattern period, metres
  double contrast = 0.15;  //!< kNoise: brightness varies by +- this
};

//! One convex primitive. Instance 0 is background geometry (walls, floor); > 0 are objects.
struct Primitive {
  Shape shape = Shape::kBox;
  int instance = 0;
  Material material;
  //! kBox: min/max corners. kOrientedBox: centre, rotation R (local to world) and half extents.
  //! kCylinder: axis along world z, centre of the axis, radius, half.z() = half height.
  //! kSphere: centre and radius.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  double radius = 0;

  static Primitive box(const Aabb& b, int instance, const Material& m);
  static Primitive oriented_box(const Eigen::Vector3d& centre, const Eigen::Matrix3d& R,
                                const Eigen::Vector3d& half, int instance, const Material& m);
  //! Vertical cylinder standing on `base` (centre of its bottom disc).
  static Primitive cylinder(const Eigen::Vector3d& base, double radius, double height, int instance,
                            const Material& m);
  static Primitive sphere(const Eigen::Vector3d& centre, double radius, int instance,
                          const Material& m);

  //! World axis-aligned bounds (exact for boxes, cylinders and spheres; the AABB of the 8
  //! corners for oriented boxes).
  Aabb bounds() const;
  Primitive translated(const Eigen::Vector3d& d) const;
  //! Ray (origin o, direction d) entry distance in units of d, or +inf. A ray starting inside
  //! the primitive does not hit it (as the box ray caster of the test fixtures does).
  double intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const;
  //! Outward unit normal at a surface point.
  Eigen::Vector3d normal_at(const Eigen::Vector3d& p) const;
};

struct RenderOptions {
  bool cull = true;          //!< false: test every pixel against every primitive (tests)
  double near_plane = 1e-3;  //!< metres; geometry nearer than this is clipped
  cv::Vec3b background{40, 40, 40};
  Eigen::Vector3d light = Eigen::Vector3d(0.3, 0.5, 1.0);  //!< direction to the light (world)
};

struct RenderStats {
  int primitives_drawn = 0;  //!< primitives with a non-empty image footprint
  long long ray_tests = 0;   //!< ray-primitive intersection tests
};

//! Renders `prims` seen from `pose`. Depth is planar (camera z), 0 where nothing is hit.
Render render_primitives(const std::vector<Primitive>& prims, const Intrinsics& K, const Pose& pose,
                         const RenderOptions& options = {}, RenderStats* stats = nullptr);

}  // namespace pom::sim
