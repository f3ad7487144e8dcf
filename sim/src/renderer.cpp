#include "pom/sim/renderer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace pom::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Slab test of a ray against the box [lo, hi] (any frame). Returns the entry distance, or +inf
// when the ray misses or starts inside (the rule of the box ray caster in tests/support).
inline double slab(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Vector3d& o,
                   const Eigen::Vector3d& d) {
  double t0 = 0.0, t1 = kInf;
  bool entered = false;
  for (int i = 0; i < 3; ++i) {
    const double inv = 1.0 / d[i];
    double a = (lo[i] - o[i]) * inv, c = (hi[i] - o[i]) * inv;
    if (a > c) std::swap(a, c);
    if (a > t0) {
      t0 = a;
      entered = true;
    }
    t1 = std::min(t1, c);
    if (t0 > t1) return kInf;
  }
  return entered ? t0 : kInf;
}

// The 8 corners of a box given by centre, rotation and half extents; corner k has bit i set
// when it is on the + side of local axis i.
std::array<Eigen::Vector3d, 8> corners(const Eigen::Vector3d& c, const Eigen::Matrix3d& R,
                                       const Eigen::Vector3d& h) {
  std::array<Eigen::Vector3d, 8> out;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d s((k & 1) ? h.x() : -h.x(), (k & 2) ? h.y() : -h.y(),
                            (k & 4) ? h.z() : -h.z());
    out[k] = c + R * s;
  }
  return out;
}

double frac(double x) { return x - std::floor(x); }

std::uint32_t hash3(std::int64_t a, std::int64_t b, std::int64_t c) {
  std::uint64_t h = std::uint64_t(a) * 0x9E3779B97F4A7C15ull ^
                    std::uint64_t(b) * 0xC2B2AE3D27D4EB4Full ^
                    std::uint64_t(c) * 0x165667B19E3779F9ull;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 32;
  return std::uint32_t(h);
}

struct Point2 {
  double x, y;
};

// Andrew's monotone chain; returns the hull counter-clockwise without repeating the first point.
std::vector<Point2> convex_hull(std::vector<Point2> p) {
  std::sort(p.begin(), p.end(), [](const Point2& a, const Point2& b) {
    return a.x < b.x || (a.x == b.x && a.y < b.y);
  });
  if (p.size() < 3) return p;
  auto cross = [](const Point2& o, const Point2& a, const Point2& b) {
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
  };
  std::vector<Point2> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

// One primitive prepared for a frame: its image footprint as row spans and its nearest depth.
struct Prepared {
  int index = -1;
  double zmin = 0;
  int v0 = 0, v1 = -1;
  std::vector<std::pair<int, int>> spans;  // [u0, u1] per row v0..v1
};

bool contains_point(const Primitive& p, const Eigen::Vector3d& x) {
  switch (p.shape) {
    case Shape::kBox:
      return (x.array() > (p.centre - p.half).array()).all() &&
             (x.array() < (p.centre + p.half).array()).all();
    case Shape::kOrientedBox: {
      const Eigen::Vector3d q = p.R.transpose() * (x - p.centre);
      return (q.cwiseAbs().array() < p.half.array()).all();
    }
    case Shape::kCylinder: {
      const Eigen::Vector3d q = x - p.centre;
      return q.head<2>().squaredNorm() < p.radius * p.radius && std::abs(q.z()) < p.half.z();
    }
    case Shape::kSphere:
      return (x - p.centre).squaredNorm() < p.radius * p.radius;
  }
  return false;
}

bool prepare(const Primitive& prim, int index, const Intrinsics& K, const Pose& pose,
             double near_plane, bool cull, Prepared& out) {
  out.index = index;
  out.spans.clear();
  if (contains_point(prim, pose.t)) return false;  // the ray starts inside: never a hit
  std::array<Eigen::Vector3d, 8> w;
  if (prim.shape == Shape::kOrientedBox) {
    w = corners(prim.centre, prim.R, prim.half);
  } else {
    const Aabb b = prim.bounds();
    w = corners(b.center(), Eigen::Matrix3d::Identity(), 0.5 * (b.max - b.min));
  }
  std::array<Eigen::Vector3d, 8> c;
  for (int k = 0; k < 8; ++k) c[k] = pose.to_camera(w[k]);
  std::vector<Point2> pts;
  pts.reserve(20);
  double zmin = kInf;
  auto add = [&](const Eigen::Vector3d& q) {
    pts.push_back({K.cx + K.fx * q.x() / q.z(), K.cy + K.fy * q.y() / q.z()});
    zmin = std::min(zmin, q.z());
  };
  for (int k = 0; k < 8; ++k) {
    if (c[k].z() >= near_plane) add(c[k]);
  }
  for (int k = 0; k < 8; ++k) {
    for (int bit = 1; bit < 8; bit <<= 1) {
      if (k & bit) continue;
      const Eigen::Vector3d& a = c[k];
      const Eigen::Vector3d& b = c[k | bit];
      if ((a.z() < near_plane) != (b.z() < near_plane)) {
        const double s = (near_plane - a.z()) / (b.z() - a.z());
        add(a + s * (b - a));
      }
    }
  }
  if (pts.empty()) return false;
  out.zmin = zmin;
  if (!cull) {
    out.zmin = 0;
    out.v0 = 0;
    out.v1 = K.height - 1;
    out.spans.assign(K.height, {0, K.width - 1});
    return true;
  }
  const std::vector<Point2> hull = convex_hull(pts);
  double ymin = kInf, ymax = -kInf, xmin = kInf, xmax = -kInf;
  for (const Point2& p : hull) {
    ymin = std::min(ymin, p.y);
    ymax = std::max(ymax, p.y);
    xmin = std::min(xmin, p.x);
    xmax = std::max(xmax, p.x);
  }
  if (xmax < -1.0 || xmin > K.width || ymax < -1.0 || ymin > K.height) return false;
  out.v0 = std::max(0, int(std::floor(ymin)) - 1);
  out.v1 = std::min(K.height - 1, int(std::ceil(ymax)) + 1);
  if (out.v0 > out.v1) return false;
  out.spans.resize(out.v1 - out.v0 + 1);
  const std::size_t n = hull.size();
  for (int v = out.v0; v <= out.v1; ++v) {
    double lo = kInf, hi = -kInf;
    if (n < 3) {
      lo = xmin;
      hi = xmax;
    } else {
      const double y = std::clamp(double(v), ymin, ymax);
      for (std::size_t i = 0; i < n; ++i) {
        const Point2& a = hull[i];
        const Point2& b = hull[(i + 1) % n];
        if ((a.y <= y && b.y >= y) || (b.y <= y && a.y >= y)) {
          if (std::abs(b.y - a.y) < 1e-12) {
            lo = std::min({lo, a.x, b.x});
            hi = std::max({hi, a.x, b.x});
          } else {
            const double x = a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y);
            lo = std::min(lo, x);
            hi = std::max(hi, x);
          }
        }
      }
      if (lo > hi) {  // numerically at a vertex: fall back to the bounding rectangle
        lo = xmin;
        hi = xmax;
      }
    }
    // Pixel centres are at integer coordinates; one pixel of margin against rounding.
    const int u0 = std::max(0, int(std::floor(lo)) - 1);
    const int u1 = std::min(K.width - 1, int(std::ceil(hi)) + 1);
    out.spans[v - out.v0] = {u0, u1};
  }
  return true;
}

// Texture coordinates (metres) on the surface at p with outward normal n: a along the face,
// b up the face (or along y on horizontal faces), and the height fraction for banded labels.
void surface_coords(const Primitive& p, const Eigen::Vector3d& x, double& a, double& b,
                    double& hfrac, bool& side) {
  switch (p.shape) {
    case Shape::kBox:
    case Shape::kOrientedBox: {
      const Eigen::Vector3d q =
          (p.shape == Shape::kBox ? (x - p.centre)
                                  : Eigen::Vector3d(p.R.transpose() * (x - p.centre))) +
          p.half;
      int k = 0;
      double best = kInf;
      for (int i = 0; i < 3; ++i) {
        const double d = std::min(std::abs(q[i]), std::abs(q[i] - 2 * p.half[i]));
        if (d < best) {
          best = d;
          k = i;
        }
      }
      side = k != 2;
      if (k == 2) {
        a = q.x();
        b = q.y();
      } else {
        a = k == 0 ? q.y() : q.x();
        b = q.z();
      }
      hfrac = p.half.z() > 0 ? q.z() / (2 * p.half.z()) : 0.5;
      return;
    }
    case Shape::kCylinder: {
      const Eigen::Vector3d q = x - p.centre;
      const double rxy = q.head<2>().norm();
      side = std::abs(rxy - p.radius) < std::abs(std::abs(q.z()) - p.half.z());
      if (side) {
        a = std::atan2(q.y(), q.x()) * p.radius;
        b = q.z() + p.half.z();
      } else {
        a = q.x() + p.radius;
        b = q.y() + p.radius;
      }
      hfrac = p.half.z() > 0 ? (q.z() + p.half.z()) / (2 * p.half.z()) : 0.5;
      return;
    }
    case Shape::kSphere: {
      const Eigen::Vector3d q = x - p.centre;
      a = std::atan2(q.y(), q.x()) * p.radius;
      b = q.z() + p.radius;
      hfrac = p.radius > 0 ? b / (2 * p.radius) : 0.5;
      side = true;
      return;
    }
  }
}

cv::Vec3b mix(const cv::Vec3b& a, const cv::Vec3b& b, double w) {
  cv::Vec3b out;
  for (int c = 0; c < 3; ++c) out[c] = cv::saturate_cast<std::uint8_t>(a[c] * (1 - w) + b[c] * w);
  return out;
}

cv::Vec3b pattern_colour(const Primitive& p, const Eigen::Vector3d& x) {
  const Material& m = p.material;
  if (m.pattern == Pattern::kPlain) return m.colour;
  double a = 0, b = 0, hfrac = 0.5;
  bool side = false;
  surface_coords(p, x, a, b, hfrac, side);
  const double s = m.scale > 1e-6 ? m.scale : 0.05;
  switch (m.pattern) {
    case Pattern::kPlain:
      return m.colour;
    case Pattern::kStripes:
      return (std::int64_t(std::floor(a / s)) % 2 == 0) ? m.colour : m.colour2;
    case Pattern::kChecker:
      return ((std::int64_t(std::floor(a / s)) + std::int64_t(std::floor(b / s))) % 2 == 0)
                 ? m.colour
                 : m.colour2;
    case Pattern::kTiles:
      return (frac(a / s) < 0.05 || frac(b / s) < 0.05) ? m.colour2 : m.colour;
    case Pattern::kWood: {
      const double w = 0.5 + 0.5 * std::sin(2 * M_PI * (a + 0.015 * std::sin(b * 23.0)) / s);
      return mix(m.colour, m.colour2, 0.6 * w);
    }
    case Pattern::kDots: {
      const double fa = frac(a / s) - 0.5, fb = frac(b / s) - 0.5;
      return fa * fa + fb * fb < 0.09 ? m.colour2 : m.colour;
    }
    case Pattern::kBand:
      return (side && hfrac > 0.3 && hfrac < 0.7) ? m.colour2 : m.colour;
    case Pattern::kNoise: {
      const std::uint32_t h =
          hash3(std::int64_t(std::floor(a / s)), std::int64_t(std::floor(b / s)), side ? 1 : 2);
      const double g = 1.0 + m.contrast * (2.0 * double(h & 0xFFFF) / 65535.0 - 1.0);
      cv::Vec3b out;
      for (int c = 0; c < 3; ++c) out[c] = cv::saturate_cast<std::uint8_t>(m.colour[c] * g);
      return out;
    }
  }
  return m.colour;
}

}  // namespace

Primitive Primitive::box(const Aabb& b, int instance, const Material& m) {
  Primitive p;
  p.shape = Shape::kBox;
  p.instance = instance;
  p.material = m;
  p.centre = b.center();
  p.half = 0.5 * (b.max - b.min);
  return p;
}

Primitive Primitive::oriented_box(const Eigen::Vector3d& centre, const Eigen::Matrix3d& R,
                                  const Eigen::Vector3d& half, int instance, const Material& m) {
  Primitive p;
  p.shape = Shape::kOrientedBox;
  p.instance = instance;
  p.material = m;
  p.centre = centre;
  p.R = R;
  p.half = half;
  return p;
}

Primitive Primitive::cylinder(const Eigen::Vector3d& base, double radius, double height,
                              int instance, const Material& m) {
  Primitive p;
  p.shape = Shape::kCylinder;
  p.instance = instance;
  p.material = m;
  p.centre = base + Eigen::Vector3d(0, 0, height / 2);
  p.radius = radius;
  p.half = Eigen::Vector3d(radius, radius, height / 2);
  return p;
}

Primitive Primitive::sphere(const Eigen::Vector3d& centre, double radius, int instance,
                            const Material& m) {
  Primitive p;
  p.shape = Shape::kSphere;
  p.instance = instance;
  p.material = m;
  p.centre = centre;
  p.radius = radius;
  p.half = Eigen::Vector3d::Constant(radius);
  return p;
}

Aabb Primitive::bounds() const {
  if (shape == Shape::kOrientedBox) {
    const Eigen::Vector3d e = R.cwiseAbs() * half;
    return {centre - e, centre + e};
  }
  return {centre - half, centre + half};
}

Primitive Primitive::translated(const Eigen::Vector3d& d) const {
  Primitive p = *this;
  p.centre += d;
  return p;
}

double Primitive::intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
  switch (shape) {
    case Shape::kBox:
      return slab(centre - half, centre + half, o, d);
    case Shape::kOrientedBox: {
      const Eigen::Vector3d ol = R.transpose() * (o - centre);
      const Eigen::Vector3d dl = R.transpose() * d;
      return slab(-half, half, ol, dl);
    }
    case Shape::kCylinder: {
      const double ox = o.x() - centre.x(), oy = o.y() - centre.y();
      const double z0 = centre.z() - half.z(), z1 = centre.z() + half.z();
      const double c = ox * ox + oy * oy - radius * radius;
      if (c < 0 && o.z() > z0 && o.z() < z1) return kInf;  // inside
      double best = kInf;
      const double a = d.x() * d.x() + d.y() * d.y();
      if (a > 1e-18) {
        const double b = ox * d.x() + oy * d.y();
        const double disc = b * b - a * c;
        if (disc >= 0) {
          const double t = (-b - std::sqrt(disc)) / a;
          if (t > 0) {
            const double z = o.z() + t * d.z();
            if (z >= z0 && z <= z1) best = t;
          }
        }
      }
      if (d.z() != 0) {
        const double zc =
            o.z() >= z1 ? z1 : (o.z() <= z0 ? z0 : std::numeric_limits<double>::quiet_NaN());
        if (!std::isnan(zc)) {
          const double t = (zc - o.z()) / d.z();
          if (t > 0 && t < best) {
            const double x = ox + t * d.x(), y = oy + t * d.y();
            if (x * x + y * y <= radius * radius) best = t;
          }
        }
      }
      return best;
    }
    case Shape::kSphere: {
      const Eigen::Vector3d oc = o - centre;
      const double c = oc.squaredNorm() - radius * radius;
      if (c < 0) return kInf;
      const double a = d.squaredNorm(), b = oc.dot(d);
      const double disc = b * b - a * c;
      if (disc < 0) return kInf;
      const double t = (-b - std::sqrt(disc)) / a;
      return t > 0 ? t : kInf;
    }
  }
  return kInf;
}

Eigen::Vector3d Primitive::normal_at(const Eigen::Vector3d& x) const {
  switch (shape) {
    case Shape::kBox:
    case Shape::kOrientedBox: {
      const Eigen::Vector3d q = shape == Shape::kBox
                                    ? Eigen::Vector3d(x - centre)
                                    : Eigen::Vector3d(R.transpose() * (x - centre));
      int k = 0;
      double best = kInf;
      for (int i = 0; i < 3; ++i) {
        const double dist = std::abs(std::abs(q[i]) - half[i]);
        if (dist < best) {
          best = dist;
          k = i;
        }
      }
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[k] = q[k] >= 0 ? 1.0 : -1.0;
      return shape == Shape::kBox ? n : Eigen::Vector3d(R * n);
    }
    case Shape::kCylinder: {
      const Eigen::Vector3d q = x - centre;
      const double rxy = q.head<2>().norm();
      if (std::abs(rxy - radius) < std::abs(std::abs(q.z()) - half.z()) && rxy > 0) {
        return Eigen::Vector3d(q.x() / rxy, q.y() / rxy, 0);
      }
      return Eigen::Vector3d(0, 0, q.z() >= 0 ? 1.0 : -1.0);
    }
    case Shape::kSphere:
      return (x - centre).normalized();
  }
  return Eigen::Vector3d::UnitZ();
}

Render render_primitives(const std::vector<Primitive>& prims, const Intrinsics& K, const Pose& pose,
                         const RenderOptions& options, RenderStats* stats) {
  Render r;
  r.rgb = cv::Mat(K.height, K.width, CV_8UC3,
                  cv::Scalar(options.background[0], options.background[1], options.background[2]));
  r.depth = cv::Mat::zeros(K.height, K.width, CV_32FC1);
  r.instance = cv::Mat::zeros(K.height, K.width, CV_32SC1);
  const int npix = K.width * K.height;
  // Reused from frame to frame: allocating 3.7 MB per 640 x 480 frame cost a fifth of the time
  // in page faults.
  thread_local std::vector<double> zbuf;
  thread_local std::vector<int> owner;
  zbuf.assign(std::size_t(npix), kInf);
  owner.assign(std::size_t(npix), -1);

  std::vector<Prepared> prepared;
  prepared.reserve(prims.size());
  Prepared tmp;
  for (int i = 0; i < int(prims.size()); ++i) {
    if (prepare(prims[i], i, K, pose, options.near_plane, options.cull, tmp)) {
      prepared.push_back(std::move(tmp));
      tmp = Prepared();
    }
  }
  std::stable_sort(prepared.begin(), prepared.end(),
                   [](const Prepared& a, const Prepared& b) { return a.zmin < b.zmin; });

  // Ray of pixel (u, v): d = c0 + u cu + v cv, camera z of d = 1, so t is the planar depth.
  const Eigen::Vector3d c0 = pose.R * Eigen::Vector3d(-K.cx / K.fx, -K.cy / K.fy, 1.0);
  const Eigen::Vector3d cu = pose.R.col(0) / K.fx;
  const Eigen::Vector3d cv = pose.R.col(1) / K.fy;
  const Eigen::Vector3d& o = pose.t;
  long long tests = 0;
  for (const Prepared& pp : prepared) {
    const Primitive& prim = prims[pp.index];
    for (int v = pp.v0; v <= pp.v1; ++v) {
      const auto [u0, u1] = pp.spans[v - pp.v0];
      const Eigen::Vector3d row = c0 + double(v) * cv;
      double* zrow = zbuf.data() + std::size_t(v) * K.width;
      int* orow = owner.data() + std::size_t(v) * K.width;
      for (int u = u0; u <= u1; ++u) {
        if (zrow[u] <= pp.zmin) continue;
        const Eigen::Vector3d d = row + double(u) * cu;
        ++tests;
        const double t = prim.intersect(o, d);
        // Ties (touching parts) go to the lower index, so the drawing order never matters.
        if (t < zrow[u] || (t == zrow[u] && t < kInf && pp.index < orow[u])) {
          zrow[u] = t;
          orow[u] = pp.index;
        }
      }
    }
  }
  if (stats) {
    stats->primitives_drawn = int(prepared.size());
    stats->ray_tests = tests;
  }

  const Eigen::Vector3d light = options.light.normalized();
  for (int v = 0; v < K.height; ++v) {
    float* drow = r.depth.ptr<float>(v);
    int* irow = r.instance.ptr<int>(v);
    cv::Vec3b* crow = r.rgb.ptr<cv::Vec3b>(v);
    for (int u = 0; u < K.width; ++u) {
      const int idx = owner[std::size_t(v) * K.width + u];
      if (idx < 0) continue;
      const double t = zbuf[std::size_t(v) * K.width + u];
      const Primitive& prim = prims[idx];
      const Eigen::Vector3d d = c0 + double(u) * cu + double(v) * cv;
      const Eigen::Vector3d x = o + t * d;
      drow[u] = float(t);
      irow[u] = prim.instance;
      const Eigen::Vector3d n = prim.normal_at(x);
      const double shade = 0.55 + 0.45 * std::abs(n.dot(light));
      const cv::Vec3b base = pattern_colour(prim, x);
      cv::Vec3b& px = crow[u];
      for (int c = 0; c < 3; ++c) px[c] = cv::saturate_cast<std::uint8_t>(base[c] * shade);
    }
  }
  return r;
}

}  // namespace pom::sim
