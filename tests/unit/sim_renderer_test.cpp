// The simulator's ray caster is geometrically consistent: back-projecting its depth with the
// camera model and pose puts every pixel on the surface it came from (within 1 cm) for a box,
// a vertical cylinder and a rotated door; culling by projected hulls changes nothing; boxes
// render as the original box-scene ray caster renders them.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "box_scene.hpp"
#include "pom/sim/apartment.hpp"
#include "pom/sim/renderer.hpp"
#include "pom/sim/scenario.hpp"

namespace pom::sim {
namespace {

const Intrinsics kK = Intrinsics::from_hfov(640, 480, 70.0 * M_PI / 180.0);

std::vector<Eigen::Vector3d> points_of(const Render& r, const Pose& pose, int instance) {
  std::vector<Eigen::Vector3d> pts;
  for (int v = 0; v < r.depth.rows; ++v) {
    for (int u = 0; u < r.depth.cols; ++u) {
      if (r.instance.at<int>(v, u) != instance) continue;
      const float z = r.depth.at<float>(v, u);
      pts.push_back(pose.to_world(back_project(kK, u, v, z)));
    }
  }
  return pts;
}

// Distance from p to the surface of the box [lo, hi].
double box_surface_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& lo,
                            const Eigen::Vector3d& hi) {
  const Eigen::Vector3d outside = (lo - p).cwiseMax(p - hi).cwiseMax(0.0);
  if (outside.norm() > 0) return outside.norm();
  return std::min((p - lo).minCoeff(), (hi - p).minCoeff());
}

std::vector<Primitive> floor_and_walls() {
  std::vector<Primitive> s;
  Material m;
  m.colour = {150, 160, 170};
  m.pattern = Pattern::kChecker;
  m.scale = 0.25;
  s.push_back(Primitive::box({Eigen::Vector3d(-4, -4, -0.1), Eigen::Vector3d(4, 4, 0)}, 0, m));
  s.push_back(Primitive::box({Eigen::Vector3d(4, -4, 0), Eigen::Vector3d(4.1, 4, 2.6)}, 0, m));
  s.push_back(Primitive::box({Eigen::Vector3d(-4, 4, 0), Eigen::Vector3d(4, 4.1, 2.6)}, 0, m));
  return s;
}

TEST(SimRenderer, BoxBackProjectsOntoItsSurface) {
  const Eigen::Vector3d lo(1.0, -0.3, 0.0), hi(1.5, 0.3, 0.6);
  auto scene = floor_and_walls();
  scene.push_back(Primitive::box({lo, hi}, 1, Material{}));
  const Pose pose = look_at(Eigen::Vector3d(-0.4, -0.9, 1.4), Eigen::Vector3d(1.25, 0, 0.3));
  const Render r = render_primitives(scene, kK, pose);
  const auto pts = points_of(r, pose, 1);
  ASSERT_GT(pts.size(), 2000u);
  Eigen::Vector3d mn = pts[0], mx = pts[0];
  double worst = 0;
  for (const auto& p : pts) {
    worst = std::max(worst, box_surface_distance(p, lo, hi));
    mn = mn.cwiseMin(p);
    mx = mx.cwiseMax(p);
  }
  EXPECT_LT(worst, 0.01);
  // The camera sees the front (x = 1.0), the left side (y = -0.3) and the top (z = 0.6): the
  // visible points span the whole box.
  EXPECT_NEAR(mn.x(), lo.x(), 0.01);
  EXPECT_NEAR(mx.x(), hi.x(), 0.01);
  EXPECT_NEAR(mn.y(), lo.y(), 0.01);
  EXPECT_NEAR(mx.y(), hi.y(), 0.01);
  EXPECT_NEAR(mx.z(), hi.z(), 0.01);
  EXPECT_NEAR(mn.z(), lo.z(), 0.01);
}

TEST(SimRenderer, CylinderBackProjectsOntoItsSurface) {
  const Eigen::Vector3d base(1.2, 0.2, 0.0);
  const double radius = 0.15, height = 0.5;
  auto scene = floor_and_walls();
  scene.push_back(Primitive::cylinder(base, radius, height, 2, Material{}));
  const Pose pose = look_at(Eigen::Vector3d(-0.2, -0.5, 1.3), Eigen::Vector3d(1.2, 0.2, 0.25));
  const Render r = render_primitives(scene, kK, pose);
  const auto pts = points_of(r, pose, 2);
  ASSERT_GT(pts.size(), 2000u);
  // Side points: at the radius from the axis; top points: on the top disc.
  int side = 0, top = 0;
  double worst = 0;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (const auto& p : pts) {
    const double rxy = (p - base).head<2>().norm();
    const double d_side =
        std::abs(rxy - radius) + std::max(0.0, p.z() - height) + std::max(0.0, -p.z());
    const double d_top = std::abs(p.z() - height) + std::max(0.0, rxy - radius);
    worst = std::max(worst, std::min(d_side, d_top));
    if (d_side < d_top) {
      ++side;
      // Algebraic circle fit x^2 + y^2 + D x + E y + F = 0.
      const Eigen::Vector3d row(p.x(), p.y(), 1.0);
      A += row * row.transpose();
      rhs += row * -(p.x() * p.x() + p.y() * p.y());
    } else {
      ++top;
    }
  }
  EXPECT_LT(worst, 0.01);
  EXPECT_GT(side, 500);
  EXPECT_GT(top, 500);
  const Eigen::Vector3d sol = A.ldlt().solve(rhs);
  const Eigen::Vector2d centre(-sol(0) / 2, -sol(1) / 2);
  const double r_fit = std::sqrt(centre.squaredNorm() - sol(2));
  EXPECT_LT((centre - base.head<2>()).norm(), 0.01);
  EXPECT_NEAR(r_fit, radius, 0.01);
}

TEST(SimRenderer, RotatedDoorBackProjectsOntoItsSurface) {
  // A fridge-like door hinged at the origin, opened 40 degrees.
  SimObject cab;
  cab.id = 3;
  cab.kind = ObjectKind::kArticulated;
  Door door;
  door.hinge = Eigen::Vector2d(1.0, 0.0);
  door.z0 = 0.0;
  door.size = Eigen::Vector3d(0.7, 0.05, 1.6);
  door.along = Eigen::Vector2d(0, 1);     // closed, the door runs along +y from the hinge
  door.outward = Eigen::Vector2d(-1, 0);  // and its outside faces -x
  cab.door = door;
  const double angle = 40.0 * M_PI / 180.0;
  std::vector<Primitive> parts;
  append_object_primitives(cab, Eigen::Vector3d::Zero(), angle, parts);
  ASSERT_FALSE(parts.empty());
  const Primitive slab = parts.front();
  ASSERT_EQ(slab.shape, Shape::kOrientedBox);
  // The door opened outward: its free edge moved towards -x.
  const Eigen::Vector3d ex = slab.R.col(0);
  EXPECT_LT(ex.x(), -0.5);
  EXPECT_NEAR(std::acos(std::clamp(ex.dot(Eigen::Vector3d(0, 1, 0)), -1.0, 1.0)), angle, 1e-9);

  auto scene = floor_and_walls();
  scene.insert(scene.end(), parts.begin(), parts.end());
  const Pose pose = look_at(Eigen::Vector3d(-1.2, 0.1, 1.5), Eigen::Vector3d(0.7, 0.3, 0.8));
  const Render r = render_primitives(scene, kK, pose);
  const auto pts = points_of(r, pose, 3);
  ASSERT_GT(pts.size(), 3000u);
  double worst = 0;
  std::vector<Eigen::Vector3d> face;  // points on the large outer face
  for (const auto& p : pts) {
    const Eigen::Vector3d q = slab.R.transpose() * (p - slab.centre);
    double d = box_surface_distance(q, -slab.half, slab.half);
    // The handle is part of the door too.
    for (std::size_t k = 1; k < parts.size(); ++k) {
      const Eigen::Vector3d qh = parts[k].R.transpose() * (p - parts[k].centre);
      d = std::min(d, box_surface_distance(qh, -parts[k].half, parts[k].half));
    }
    worst = std::max(worst, d);
    if (std::abs(std::abs(q.y()) - slab.half.y()) < 1e-3) face.push_back(p);
  }
  EXPECT_LT(worst, 0.01);
  ASSERT_GT(face.size(), 1000u);
  // The door's plane from the points: its normal is the door's thickness axis (within 1 deg),
  // and its points span the door's width from the hinge (within 1 cm).
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : face) mean += p;
  mean /= double(face.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : face) C += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  const Eigen::Vector3d normal = es.eigenvectors().col(0);
  EXPECT_GT(std::abs(normal.dot(slab.R.col(1))), std::cos(1.0 * M_PI / 180.0));
  const Eigen::Vector3d hinge(door.hinge.x(), door.hinge.y(), 0);
  double s_min = 1e9, s_max = -1e9;
  for (const auto& p : face) {
    const double s = (p - hinge).dot(ex);
    s_min = std::min(s_min, s);
    s_max = std::max(s_max, s);
  }
  EXPECT_NEAR(s_min, 0.0, 0.01);
  EXPECT_NEAR(s_max, door.size.x(), 0.01);
}

TEST(SimRenderer, CullingChangesNothing) {
  // Frames of a real apartment walk, rendered with projected-hull culling and by testing every
  // pixel against every primitive.
  const Apartment apt = generate_apartment(5);
  const Script script = build_script(apt, "static_walkthrough", 5);
  const World world(apt, script);
  const Intrinsics K = Intrinsics::from_hfov(120, 90, 70.0 * M_PI / 180.0);
  RenderOptions brute;
  brute.cull = false;
  std::vector<Primitive> prims;
  for (int f = 0; f < script.frames(); f += script.frames() / 6) {
    world.primitives(f, prims);
    RenderStats fast_stats, brute_stats;
    const Render a = render_primitives(prims, K, script.camera[f].pose, {}, &fast_stats);
    const Render b = render_primitives(prims, K, script.camera[f].pose, brute, &brute_stats);
    EXPECT_EQ(cv::norm(a.instance, b.instance, cv::NORM_INF), 0.0) << "frame " << f;
    EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.0) << "frame " << f;
    EXPECT_EQ(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0.0) << "frame " << f;
    EXPECT_LT(fast_stats.ray_tests * 10, brute_stats.ray_tests) << "frame " << f;
  }
}

TEST(SimRenderer, BoxesRenderAsTheBoxSceneRayCaster) {
  auto boxes = test::room(-2, -2, 3, 2);
  test::SceneBox table;
  table.instance = 1;
  table.box = {Eigen::Vector3d(0.5, -0.4, 0), Eigen::Vector3d(1.6, 0.4, 0.75)};
  boxes.push_back(table);
  test::SceneBox mug;
  mug.instance = 2;
  mug.box = {Eigen::Vector3d(1.0, 0, 0.75), Eigen::Vector3d(1.09, 0.09, 0.86)};
  boxes.push_back(mug);
  std::vector<Primitive> prims;
  for (const test::SceneBox& b : boxes)
    prims.push_back(Primitive::box(b.box, b.instance, Material{}));
  const Intrinsics K = Intrinsics::from_hfov(160, 120, 70.0 * M_PI / 180.0);
  const Pose pose = look_at(Eigen::Vector3d(-0.5, -0.3, 1.5), Eigen::Vector3d(1.05, 0, 0.8));
  const test::Render a = test::render(boxes, K, pose);
  const Render b = render_primitives(prims, K, pose);
  EXPECT_EQ(cv::norm(a.instance, b.instance, cv::NORM_INF), 0.0);
  EXPECT_LT(cv::norm(a.depth, b.depth, cv::NORM_INF), 1e-5);
}

}  // namespace
}  // namespace pom::sim
