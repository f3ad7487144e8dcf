#pragma once
// A small CPU ray caster of box scenes: metric depth, a shaded and textured colour image and an
// instance-id image, with libmemory's camera model. Used by the tests, the benchmark and the
// built-in demo scene; it is the seed of the apartment simulator.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pom/memory/aabb.hpp"
#include "pom/memory/camera.hpp"

namespace pom::test {

enum class Texture { kPlain, kStripes, kChecker };

struct SceneBox {
  int instance = 0;      //!< > 0 for objects that get detections; 0 = background geometry
  std::string category;  //!< for detections
  Aabb box;
  cv::Vec3b colour{128, 128, 128};  //!< BGR
  Texture texture = Texture::kPlain;
};

struct Render {
  cv::Mat rgb;       //!< CV_8UC3 BGR
  cv::Mat depth;     //!< CV_32FC1 metres, 0 where nothing is hit
  cv::Mat instance;  //!< CV_32SC1, SceneBox::instance of the visible surface (0 = background)
};

//! Renders the scene. Depth is planar (camera z). Pixels hitting nothing get depth 0.
Render render(const std::vector<SceneBox>& scene, const Intrinsics& K, const Pose& pose);

//! Room shell: a floor slab below z = 0 and four walls around [x0, x1] x [y0, y1].
std::vector<SceneBox> room(double x0, double y0, double x1, double y1, double height = 2.6);

}  // namespace pom::test
