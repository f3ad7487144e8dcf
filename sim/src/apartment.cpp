#include "pom/sim/apartment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>

#include "pom/sim/rng.hpp"
#include "pom/sim/trajectory.hpp"

namespace pom::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kWallHalf = 0.05;  // walls are 10 cm thick, centred on the grid lines

// ---------------------------------------------------------------------------------------------
// Small geometry helpers

struct Rect {
  Vector2d lo, hi;
  bool overlaps(const Rect& o, double gap = 0) const {
    return lo.x() < o.hi.x() + gap && o.lo.x() < hi.x() + gap && lo.y() < o.hi.y() + gap &&
           o.lo.y() < hi.y() + gap;
  }
  bool inside(const Rect& o, double tol = 1e-6) const {
    return lo.x() >= o.lo.x() - tol && lo.y() >= o.lo.y() - tol && hi.x() <= o.hi.x() + tol &&
           hi.y() <= o.hi.y() + tol;
  }
  Rect grown(double d) const { return {lo.array() - d, hi.array() + d}; }
};

Rect rect_of(const Aabb& b) { return {b.min.head<2>(), b.max.head<2>()}; }

// A furniture frame: s along the piece (across its front), t from its back towards its front,
// z up. `along` and `out` are world axis directions, so local boxes stay axis-aligned.
struct Frame {
  Vector2d origin = Vector2d::Zero(), along = Vector2d::UnitX(), out = Vector2d::UnitY();
  Vector2d point(double s, double t) const { return origin + s * along + t * out; }
  Aabb box(double s0, double s1, double t0, double t1, double z0, double z1) const {
    const Vector2d a = point(s0, t0), b = point(s1, t1);
    return {Vector3d(std::min(a.x(), b.x()), std::min(a.y(), b.y()), z0),
            Vector3d(std::max(a.x(), b.x()), std::max(a.y(), b.y()), z1)};
  }
  Rect rect(double s0, double s1, double t0, double t1) const {
    return rect_of(box(s0, s1, t0, t1, 0, 0));
  }
};

// Frame whose `out` is `out` and whose local rectangle [0, w] x [0, d] has the given centre.
Frame centred_frame(const Vector2d& centre, const Vector2d& out, double w, double d) {
  Frame f;
  f.out = out;
  f.along = Vector2d(out.y(), -out.x());
  f.origin = centre - 0.5 * w * f.along - 0.5 * d * f.out;
  return f;
}

cv::Vec3b hsv(double h_deg, double s, double v) {
  // HSV (h in degrees) to BGR bytes.
  h_deg = std::fmod(std::fmod(h_deg, 360.0) + 360.0, 360.0);
  const double c = v * s, x = c * (1 - std::abs(std::fmod(h_deg / 60.0, 2.0) - 1)), m = v - c;
  double r = 0, g = 0, b = 0;
  if (h_deg < 60) {
    r = c, g = x;
  } else if (h_deg < 120) {
    r = x, g = c;
  } else if (h_deg < 180) {
    g = c, b = x;
  } else if (h_deg < 240) {
    g = x, b = c;
  } else if (h_deg < 300) {
    r = x, b = c;
  } else {
    r = c, b = x;
  }
  auto byte = [](double u) { return cv::saturate_cast<std::uint8_t>(std::round(u * 255.0)); };
  return {byte(b + m), byte(g + m), byte(r + m)};
}

cv::Vec3b scaled(const cv::Vec3b& c, double f) {
  return {cv::saturate_cast<std::uint8_t>(c[0] * f), cv::saturate_cast<std::uint8_t>(c[1] * f),
          cv::saturate_cast<std::uint8_t>(c[2] * f)};
}

Material mat(cv::Vec3b c, Pattern p = Pattern::kPlain, double scale = 0.05,
             cv::Vec3b c2 = {0, 0, 0}) {
  Material m;
  m.colour = c;
  m.colour2 = c2 == cv::Vec3b(0, 0, 0) ? scaled(c, 0.7) : c2;
  m.pattern = p;
  m.scale = scale;
  return m;
}

Material random_wood(Rng& rng) {
  const cv::Vec3b c = hsv(rng.uniform(20, 38), rng.uniform(0.35, 0.7), rng.uniform(0.35, 0.75));
  return mat(c, Pattern::kWood, rng.uniform(0.04, 0.09), scaled(c, 0.7));
}

Material random_paint(Rng& rng, double s_lo, double s_hi, double v_lo, double v_hi) {
  Material m = mat(hsv(rng.uniform(0, 360), rng.uniform(s_lo, s_hi), rng.uniform(v_lo, v_hi)),
                   Pattern::kNoise, 0.12);
  m.contrast = 0.04;  // a painted surface: faint texture
  return m;
}

Eigen::Matrix3d rot_z(double a) {
  Eigen::Matrix3d R;
  R << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return R;
}

// Rotates a primitive about the z axis through the origin by a multiple of 90 degrees
// (pickable objects are built facing -y and turned to face their receptacle's front).
Primitive rotate_quarter(const Primitive& p, int quarters) {
  quarters = ((quarters % 4) + 4) % 4;
  if (quarters == 0) return p;
  // Exact quarter turns: (x, y) -> (-y, x) per turn, no rounding from cos / sin.
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  const int c[4] = {1, 0, -1, 0}, s[4] = {0, 1, 0, -1};
  R << c[quarters], -s[quarters], 0, s[quarters], c[quarters], 0, 0, 0, 1;
  Primitive q = p;
  q.centre = R * p.centre;
  if (p.shape == Shape::kOrientedBox) {
    q.R = R * p.R;
  } else if (quarters % 2 == 1) {
    std::swap(q.half.x(), q.half.y());
  }
  return q;
}

// ---------------------------------------------------------------------------------------------
// Generation state

struct SurfaceSlot {
  int object = 0;   // receptacle id
  int surface = 0;  // index in its surfaces
  std::vector<Rect> taken;
};

struct RoomCtx {
  int index = 0;
  Rect interior;
  std::vector<Rect> occupied;  // furniture footprints
  std::vector<Rect> keepout;   // doorway zones and the space in front of furniture
};

class Generator {
 public:
  Generator(std::uint64_t seed, std::uint64_t attempt) : rng_(hash_seed(seed, attempt, 0xA9A)) {
    apt_.seed = seed;
  }

  bool run() {
    layout();
    for (std::size_t r = 0; r < apt_.rooms.size(); ++r) {
      bool ok = false;
      switch (apt_.rooms[r].type) {
        case RoomType::kKitchen:
          ok = kitchen(ctx_[r]);
          break;
        case RoomType::kLivingRoom:
          ok = living_room(ctx_[r]);
          break;
        case RoomType::kBedroom:
          ok = bedroom(ctx_[r]);
          break;
        case RoomType::kOffice:
          ok = office(ctx_[r]);
          break;
      }
      if (!ok) return false;
    }
    if (!small_objects()) return false;
    name_objects();
    return true;
  }

  Apartment take() { return std::move(apt_); }

 private:
  // ----- layout: rooms, doorways, walls, floors, ceiling
  void layout() {
    // Rooms of 3.4-4.6 m: big enough for the furniture, small enough for short walks.
    const double W = rng_.uniform(7.4, 8.6), D = rng_.uniform(7.0, 8.4);
    const double X1 = W * rng_.uniform(0.46, 0.54), Y1 = D * rng_.uniform(0.46, 0.54);
    const double H = apt_.wall_height;
    std::vector<RoomType> types = {RoomType::kKitchen, RoomType::kLivingRoom, RoomType::kBedroom,
                                   RoomType::kOffice};
    rng_.shuffle(types);
    const double xs[3] = {0, X1, W}, ys[3] = {0, Y1, D};
    for (int gy = 0; gy < 2; ++gy) {
      for (int gx = 0; gx < 2; ++gx) {
        Room room;
        room.type = types[gy * 2 + gx];
        room.name = std::string(to_string(room.type));
        room.grid_x = gx;
        room.grid_y = gy;
        room.min = Vector2d(xs[gx] + kWallHalf, ys[gy] + kWallHalf);
        room.max = Vector2d(xs[gx + 1] - kWallHalf, ys[gy + 1] - kWallHalf);
        apt_.rooms.push_back(room);
      }
    }
    auto room_index = [](int gx, int gy) { return gy * 2 + gx; };
    // One doorway in each of the four inner wall segments (the rooms form a loop).
    auto doorway = [&](int axis, double line, double s0, double s1, int a, int b) {
      Doorway d;
      d.wall_axis = axis;
      d.width = rng_.uniform(0.95, 1.1);
      const double margin = 0.45 + d.width / 2;
      const double s = rng_.uniform(s0 + margin, s1 - margin);
      d.centre = axis == 0 ? Vector2d(line, s) : Vector2d(s, line);
      d.room_a = a;
      d.room_b = b;
      apt_.doorways.push_back(d);
    };
    doorway(0, X1, 0, Y1, room_index(0, 0), room_index(1, 0));
    doorway(0, X1, Y1, D, room_index(0, 1), room_index(1, 1));
    doorway(1, Y1, 0, X1, room_index(0, 0), room_index(0, 1));
    doorway(1, Y1, X1, W, room_index(1, 0), room_index(1, 1));

    Material ceiling = mat({232, 236, 238}, Pattern::kNoise, 0.5);
    ceiling.contrast = 0.03;
    apt_.structure.push_back(
        Primitive::box({Vector3d(-0.1, -0.1, H), Vector3d(W + 0.1, D + 0.1, H + 0.1)}, 0, ceiling));
    for (std::size_t r = 0; r < apt_.rooms.size(); ++r) {
      const Room& room = apt_.rooms[r];
      Material floor, wall;
      switch (room.type) {
        case RoomType::kKitchen:
          floor = mat(hsv(rng_.uniform(20, 60), 0.15, rng_.uniform(0.6, 0.85)), Pattern::kTiles,
                      rng_.uniform(0.25, 0.4));
          break;
        case RoomType::kLivingRoom:
        case RoomType::kOffice:
          floor = random_wood(rng_);
          floor.scale = 0.12;
          break;
        case RoomType::kBedroom:
          floor = mat(hsv(rng_.uniform(0, 360), rng_.uniform(0.1, 0.35), rng_.uniform(0.4, 0.7)),
                      Pattern::kNoise, 0.04);
          break;
      }
      wall = random_paint(rng_, 0.05, 0.25, 0.75, 0.92);
      // Floor slab under the room and half the walls around it.
      apt_.structure.push_back(
          Primitive::box({Vector3d(room.min.x() - kWallHalf, room.min.y() - kWallHalf, -0.1),
                          Vector3d(room.max.x() + kWallHalf, room.max.y() + kWallHalf, 0.0)},
                         0, floor));
      // The room's own wall faces: four half-thickness slabs with gaps at its doorways.
      for (int side = 0; side < 4; ++side) {
        const int axis = side < 2 ? 1 : 0;  // sides 0/1: y = const walls; 2/3: x = const
        const double line = side == 0   ? room.min.y() - kWallHalf
                            : side == 1 ? room.max.y()
                            : side == 2 ? room.min.x() - kWallHalf
                                        : room.max.x();
        const double lo = (axis == 1 ? room.min.x() : room.min.y()) - kWallHalf;
        const double hi = (axis == 1 ? room.max.x() : room.max.y()) + kWallHalf;
        std::vector<std::pair<double, double>> gaps;
        for (const Doorway& d : apt_.doorways) {
          if ((d.room_a != int(r) && d.room_b != int(r)) || d.wall_axis != axis) continue;
          const double wall_line = axis == 1 ? d.centre.y() : d.centre.x();
          const double face = side == 0   ? room.min.y()
                              : side == 1 ? room.max.y()
                              : side == 2 ? room.min.x()
                                          : room.max.x();
          if (std::abs(wall_line - face) > 2 * kWallHalf) continue;
          const double c = axis == 1 ? d.centre.x() : d.centre.y();
          gaps.push_back({c - d.width / 2, c + d.width / 2});
        }
        std::sort(gaps.begin(), gaps.end());
        double s = lo;
        auto slab = [&](double a, double b, double z0, double z1) {
          if (b - a < 1e-6) return;
          Aabb box = axis == 1 ? Aabb{Vector3d(a, line, z0), Vector3d(b, line + kWallHalf, z1)}
                               : Aabb{Vector3d(line, a, z0), Vector3d(line + kWallHalf, b, z1)};
          apt_.structure.push_back(Primitive::box(box, 0, wall));
          if (z0 < 0.5) apt_.walls.push_back(box);
        };
        for (const auto& [g0, g1] : gaps) {
          slab(s, g0, 0, H);
          slab(g0, g1, 2.1, H);  // lintel
          s = g1;
        }
        slab(s, hi, 0, H);
      }
      RoomCtx ctx;
      ctx.index = int(r);
      ctx.interior = {room.min, room.max};
      for (const Doorway& d : apt_.doorways) {
        if (d.room_a != int(r) && d.room_b != int(r)) continue;
        const Vector2d half = d.wall_axis == 0 ? Vector2d(0.95, d.width / 2 + 0.2)
                                               : Vector2d(d.width / 2 + 0.2, 0.95);
        ctx.keepout.push_back({d.centre - half, d.centre + half});
      }
      ctx_.push_back(ctx);
    }
    apt_.bounds = {Vector3d(0, 0, 0), Vector3d(W, D, H)};
  }

  // ----- furniture placement helpers
  bool fits(const RoomCtx& ctx, const Rect& footprint, const Rect& clearance) const {
    if (!footprint.inside(ctx.interior, 1e-3)) return false;
    for (const Rect& o : ctx.occupied) {
      if (footprint.overlaps(o, 0.05) || clearance.overlaps(o, 0.02)) return false;
    }
    for (const Rect& k : ctx.keepout) {
      if (footprint.overlaps(k)) return false;
    }
    return true;
  }

  // Frame of a piece of width w, depth d with its back against wall `side` at position s.
  Frame wall_frame(const RoomCtx& ctx, int side, double s) const {
    const Rect& in = ctx.interior;
    Frame f;
    switch (side) {
      case 0:
        f.origin = Vector2d(in.lo.x(), in.lo.y());
        f.along = Vector2d(1, 0);
        f.out = Vector2d(0, 1);
        break;
      case 1:
        f.origin = Vector2d(in.hi.x(), in.hi.y());
        f.along = Vector2d(-1, 0);
        f.out = Vector2d(0, -1);
        break;
      case 2:
        f.origin = Vector2d(in.lo.x(), in.hi.y());
        f.along = Vector2d(0, -1);
        f.out = Vector2d(1, 0);
        break;
      default:
        f.origin = Vector2d(in.hi.x(), in.lo.y());
        f.along = Vector2d(0, 1);
        f.out = Vector2d(-1, 0);
        break;
    }
    f.origin += s * f.along + 0.01 * f.out;
    return f;
  }
  double wall_length(const RoomCtx& ctx, int side) const {
    const Vector2d e = ctx.interior.hi - ctx.interior.lo;
    return side < 2 ? e.x() : e.y();
  }

  std::optional<Frame> against_wall(RoomCtx& ctx, double w, double d, double clearance,
                                    int only_side = -1, int tries = 80) {
    for (int i = 0; i < tries; ++i) {
      const int side = only_side >= 0 ? only_side : rng_.integer(0, 3);
      const double L = wall_length(ctx, side);
      if (L < w + 0.02) continue;
      const Frame f = wall_frame(ctx, side, rng_.uniform(0.0, L - w - 0.02));
      if (fits(ctx, f.rect(0, w, 0, d), f.rect(0, w, d, d + clearance))) {
        claim(ctx, f, w, d, clearance);
        return f;
      }
    }
    return std::nullopt;
  }

  void claim(RoomCtx& ctx, const Frame& f, double w, double d, double clearance) {
    ctx.occupied.push_back(f.rect(0, w, 0, d));
    if (clearance > 0) ctx.keepout.push_back(f.rect(0, w, d, d + clearance));
  }

  int wall_side_of(const Frame& f) const {
    if (f.out.y() > 0.5) return 0;
    if (f.out.y() < -0.5) return 1;
    if (f.out.x() > 0.5) return 2;
    return 3;
  }

  // Where along its wall a frame starts (inverse of wall_frame).
  double wall_s(const RoomCtx& ctx, const Frame& f) const {
    const Frame base = wall_frame(ctx, wall_side_of(f), 0.0);
    return (f.origin - base.origin).dot(f.along);
  }

  SimObject& add_object(const std::string& category, ObjectKind kind, int room) {
    SimObject o;
    o.id = int(apt_.objects.size()) + 1;
    o.category = category;
    o.kind = kind;
    o.room = room;
    apt_.objects.push_back(std::move(o));
    return apt_.objects.back();
  }

  void add_surface(SimObject& o, const Aabb& region, bool inside, const std::string& tag,
                   const Vector2d& front) {
    Surface s;
    s.region = region;
    s.inside = inside;
    s.tag = tag;
    s.front = front;
    o.surfaces.push_back(s);
    slots_.push_back({o.id, int(o.surfaces.size()) - 1, {}});
  }

  SurfaceSlot* slot(int object, int surface) {
    for (SurfaceSlot& s : slots_) {
      if (s.object == object && s.surface == surface) return &s;
    }
    return nullptr;
  }

  void finish_furniture(SimObject& o, const Frame& f, double w, double d, double look_z) {
    o.front = f.out;
    o.width = w;
    o.look_point = Vector3d(f.point(w / 2, d / 2).x(), f.point(w / 2, d / 2).y(), look_z);
  }

  // ----- furniture
  int table(const RoomCtx& ctx, const Frame& f, double w, double d, double h,
            const std::string& category, const std::string& tag, const Material& top,
            const Material& legs) {
    SimObject& o = add_object(category, ObjectKind::kReceptacle, ctx.index);
    o.parts.push_back(Primitive::box(f.box(0, w, 0, d, h - 0.04, h), o.id, top));
    const double l = 0.05, in = 0.04;
    for (const auto& [s, t] : std::vector<std::pair<double, double>>{
             {in, in}, {w - in - l, in}, {in, d - in - l}, {w - in - l, d - in - l}}) {
      o.parts.push_back(Primitive::box(f.box(s, s + l, t, t + l, 0, h - 0.04), o.id, legs));
    }
    add_surface(o, f.box(0.05, w - 0.05, 0.05, d - 0.05, h, h + 0.6), false, tag, f.out);
    finish_furniture(o, f, w, d, h);
    return o.id;
  }

  int chair(const RoomCtx& ctx, const Vector2d& centre, const Vector2d& facing, const Material& m) {
    SimObject& o = add_object("chair", ObjectKind::kFixed, ctx.index);
    const double w = 0.42;
    const Frame f = centred_frame(centre, facing, w, w);
    o.parts.push_back(Primitive::box(f.box(0, w, 0, w, 0.43, 0.47), o.id, m));
    for (const auto& [s, t] : std::vector<std::pair<double, double>>{
             {0.01, 0.01}, {w - 0.05, 0.01}, {0.01, w - 0.05}, {w - 0.05, w - 0.05}}) {
      o.parts.push_back(Primitive::box(f.box(s, s + 0.04, t, t + 0.04, 0, 0.43), o.id, m));
    }
    o.parts.push_back(Primitive::box(f.box(0, w, 0, 0.04, 0.47, 0.92), o.id, m));
    finish_furniture(o, f, w, w, 0.5);
    return o.id;
  }

  int box_furniture(const RoomCtx& ctx, const Frame& f, double w, double d, double h,
                    const std::string& category, const std::string& tag, const Material& body,
                    const Material& top, double surface_t0 = 0.04) {
    SimObject& o = add_object(category, ObjectKind::kReceptacle, ctx.index);
    o.parts.push_back(Primitive::box(f.box(0, w, 0, d - 0.02, 0, h - 0.03), o.id, body));
    o.parts.push_back(Primitive::box(f.box(0, w, 0, d, h - 0.03, h), o.id, top));
    add_surface(o, f.box(0.04, w - 0.04, surface_t0, d - 0.04, h, h + 0.6), false, tag, f.out);
    finish_furniture(o, f, w, d, h);
    return o.id;
  }

  int bookshelf(const RoomCtx& ctx, const Frame& f, double w, double d, double h) {
    SimObject& o = add_object("shelf", ObjectKind::kReceptacle, ctx.index);
    const Material m =
        rng_.chance(0.5) ? random_wood(rng_) : random_paint(rng_, 0.0, 0.2, 0.3, 0.9);
    o.parts.push_back(Primitive::box(f.box(0, 0.02, 0, d, 0, h), o.id, m));
    o.parts.push_back(Primitive::box(f.box(w - 0.02, w, 0, d, 0, h), o.id, m));
    o.parts.push_back(
        Primitive::box(f.box(0.02, w - 0.02, 0, 0.02, 0, h), o.id, scaled_mat(m, 0.8)));
    const std::vector<double> boards = {0.0, 0.42, 0.84, 1.26, h - 0.02};
    for (std::size_t i = 0; i < boards.size(); ++i) {
      const double z0 = boards[i], z1 = i == 0 ? 0.05 : boards[i] + 0.02;
      o.parts.push_back(Primitive::box(f.box(0.02, w - 0.02, 0.02, d, z0, z1), o.id, m));
      if (i + 1 < boards.size()) {
        add_surface(o, f.box(0.04, w - 0.04, 0.04, d - 0.02, z1, boards[i + 1] - 0.01), true,
                    "shelf", f.out);
      }
    }
    add_surface(o, f.box(0.04, w - 0.04, 0.04, d - 0.04, h, h + 0.45), false, "shelf_top", f.out);
    finish_furniture(o, f, w, d, 0.85);
    return o.id;
  }

  static Material scaled_mat(Material m, double f) {
    m.colour = scaled(m.colour, f);
    m.colour2 = scaled(m.colour2, f);
    return m;
  }

  // A box with an open front and a door hinged on one side (fridge, microwave). Seen from the
  // front, s = 0 is on the right: a control panel of width `panel` sits there and the door
  // covers the rest, hinged on the left (s = w) when `hinge_left`, else next to the panel.
  int cabinet_with_door(const RoomCtx& ctx, const Frame& f, double w, double d, double h,
                        double z_base, double wall, const std::string& category, bool hinge_left,
                        double panel, const std::vector<double>& shelves, const Material& outside,
                        const Material& inside, const Material& door_mat, const std::string& tag) {
    SimObject& o = add_object(category, ObjectKind::kArticulated, ctx.index);
    const double z = z_base;
    o.parts.push_back(Primitive::box(f.box(0, w, 0, wall, z, z + h), o.id, inside));  // back
    o.parts.push_back(Primitive::box(f.box(0, wall, 0, d, z, z + h), o.id, outside));
    o.parts.push_back(Primitive::box(f.box(w - wall, w, 0, d, z, z + h), o.id, outside));
    const double base = shelves.empty() ? wall : shelves.front();
    o.parts.push_back(Primitive::box(f.box(wall, w - wall, wall, d, z, z + base), o.id, inside));
    o.parts.push_back(
        Primitive::box(f.box(wall, w - wall, wall, d, z + h - wall, z + h), o.id, outside));
    const double s0 = std::max(wall, panel);  // the open inside is [s0, w - wall]
    if (panel > 0) {
      o.parts.push_back(Primitive::box(f.box(wall, panel, wall, d, z + wall, z + h - wall), o.id,
                                       mat({50, 50, 50}, Pattern::kDots, 0.03, {90, 160, 90})));
    }
    std::vector<double> levels = shelves.empty() ? std::vector<double>{wall} : shelves;
    for (std::size_t i = 1; i < levels.size(); ++i) {
      o.parts.push_back(Primitive::box(
          f.box(s0, w - wall, wall, d - 0.03, z + levels[i] - 0.02, z + levels[i]), o.id, inside));
    }
    for (std::size_t i = 0; i < levels.size(); ++i) {
      const double z0 = z + levels[i];
      const double z1 = (i + 1 < levels.size() ? z + levels[i + 1] - 0.02 : z + h - wall) - 0.01;
      add_surface(o, f.box(s0 + 0.02, w - wall - 0.02, wall + 0.03, d - 0.03, z0, z1), true, tag,
                  f.out);
    }
    Door door;
    const double th = std::max(0.025, wall);
    door.hinge = hinge_left ? f.point(w, d) : f.point(panel, d);
    door.along = hinge_left ? Vector2d(-f.along) : f.along;
    door.outward = f.out;
    door.z0 = z + 0.005;
    door.size = Vector3d(w - panel, th, h - 0.01);
    door.material = door_mat;
    door.handle = mat({170, 170, 175});
    door.max_angle = 95.0 * M_PI / 180.0;
    o.door = door;
    finish_furniture(o, f, w, d + th, z + h / 2);
    return o.id;
  }

  // ----- rooms
  bool kitchen(RoomCtx& ctx) {
    const double cw = rng_.uniform(1.8, 2.6), cd = 0.6, ch = 0.9;
    auto cf = against_wall(ctx, cw, cd, 1.0);
    if (!cf) return false;
    const Material cab =
        rng_.chance(0.5) ? random_wood(rng_) : random_paint(rng_, 0.1, 0.5, 0.4, 0.9);
    Material cab_doors = cab;
    cab_doors.pattern = Pattern::kStripes;
    cab_doors.scale = cw / 6;
    const Material granite =
        mat(hsv(rng_.uniform(0, 360), rng_.uniform(0, 0.2), rng_.uniform(0.2, 0.8)),
            Pattern::kNoise, 0.02);
    const int counter =
        box_furniture(ctx, *cf, cw, cd, ch, "counter", "counter", cab_doors, granite);
    // Fridge next to the counter on the same wall if it fits, else anywhere.
    const double fw = 0.7, fd = 0.7, fh = 1.8, door_th = 0.05;
    std::optional<Frame> ff;
    const int side = wall_side_of(*cf);
    const double s_counter = wall_s(ctx, *cf);
    const bool right_first = rng_.chance(0.5);
    for (int k = 0; k < 2 && !ff; ++k) {
      const bool right = (k == 0) == right_first;
      const double s = right ? s_counter + cw + 0.03 : s_counter - fw - 0.03;
      if (s < 0 || s + fw > wall_length(ctx, side)) continue;
      const Frame f = wall_frame(ctx, side, s);
      // Next to the counter (1 cm gap allowed); its own clearance is claimed below.
      const Rect fp = f.rect(0, fw, 0, fd + door_th);
      bool ok = fp.inside(ctx.interior, 1e-3);
      for (const Rect& o : ctx.occupied) ok = ok && !fp.overlaps(o, 0.01);
      for (const Rect& kz : ctx.keepout) ok = ok && !fp.overlaps(kz);
      if (ok) {
        ff = f;
        fridge_hinge_left_ = right;  // the hinge on the far side from the counter (s = w)
      }
    }
    if (!ff) {
      ff = against_wall(ctx, fw, fd + door_th, 1.2);
      fridge_hinge_left_ = rng_.chance(0.5);
      if (!ff) return false;
    } else {
      claim(ctx, *ff, fw, fd + door_th, 1.2);
    }
    const Material white = mat({235, 238, 240}, Pattern::kPlain);
    const Material inner = mat({215, 225, 228}, Pattern::kPlain);
    Material fdoor =
        mat(rng_.chance(0.7) ? cv::Vec3b{228, 230, 232} : hsv(rng_.uniform(0, 360), 0.3, 0.8),
            Pattern::kNoise, 0.2);
    fdoor.contrast = 0.04;
    cabinet_with_door(ctx, *ff, fw, fd, fh, 0.0, 0.04, "fridge", fridge_hinge_left_, 0.0,
                      {0.10, 0.62, 1.17}, white, inner, fdoor, "fridge");
    // Microwave on the counter, at the end away from the fridge.
    {
      const double mw = 0.5, md = 0.36, mh = 0.3;
      const bool fridge_right = wall_s(ctx, *ff) > s_counter;
      const double s0 = fridge_right ? 0.08 : cw - mw - 0.08;
      Frame mf = *cf;
      mf.origin = cf->point(s0, 0.06);
      const int mid =
          cabinet_with_door(ctx, mf, mw, md, mh, ch, 0.02, "microwave", true, 0.12, {},
                            mat({60, 60, 60}), mat({200, 200, 200}),
                            mat({35, 35, 35}, Pattern::kChecker, 0.01, {20, 20, 20}), "microwave");
      // Nothing goes in front of the microwave's door: its strip of the counter is taken.
      slot(counter, 0)->taken.push_back(cf->rect(s0 - 0.03, s0 + mw + 0.03, 0.0, cd));
      SimObject& m = apt_.objects[mid - 1];
      m.receptacle = counter;
    }
    // Dining table with two chairs, free-standing; in a crowded kitchen against a wall with
    // one chair.
    const Material top = random_wood(rng_);
    const Material cm = rng_.chance(0.5) ? top : random_paint(rng_, 0.2, 0.7, 0.3, 0.8);
    for (int i = 0; i < 150; ++i) {
      const double tw = rng_.uniform(0.9, 1.25), td = rng_.uniform(0.7, 0.82);
      const bool along_x = rng_.chance(0.5);
      const Vector2d ext = along_x ? Vector2d(tw, td) : Vector2d(td, tw);
      const double m = 0.55;
      const Rect& in = ctx.interior;
      if (in.hi.x() - in.lo.x() < ext.x() + 2 * m || in.hi.y() - in.lo.y() < ext.y() + 2 * m)
        continue;
      const Vector2d c(rng_.uniform(in.lo.x() + m + ext.x() / 2, in.hi.x() - m - ext.x() / 2),
                       rng_.uniform(in.lo.y() + m + ext.y() / 2, in.hi.y() - m - ext.y() / 2));
      const Rect fp{c - ext / 2, c + ext / 2};
      bool ok = true;
      for (const Rect& o : ctx.occupied) ok = ok && !fp.grown(0.6).overlaps(o);
      // The chairs stand within 0.5 m of the table: keep them out of doorways and fronts.
      for (const Rect& k : ctx.keepout) ok = ok && !fp.grown(0.45).overlaps(k);
      if (!ok) continue;
      // `out` across the short side, towards the room centre's free half.
      Vector2d out = along_x ? Vector2d(0, 1) : Vector2d(1, 0);
      const Vector2d room_c = 0.5 * (in.lo + in.hi);
      if ((room_c - c).dot(out) < 0) out = -out;
      const Frame f = centred_frame(c, out, tw, td);
      table(ctx, f, tw, td, 0.75, "table", "dining_table", top, top);
      ctx.occupied.push_back(fp);
      ctx.keepout.push_back(fp.grown(0.6));
      // Chairs on both long sides (along `along`), facing the table.
      for (double sgn : {-1.0, 1.0}) {
        const Vector2d chair_c =
            c + sgn * out * (td / 2 + 0.08 + 0.21) + f.along * rng_.uniform(-tw / 4, tw / 4);
        chair(ctx, chair_c, -sgn * out, cm);
      }
      return true;
    }
    const double tw = rng_.uniform(0.9, 1.1), td = 0.7;
    auto f = against_wall(ctx, tw, td, 0.9);
    if (!f) return false;
    table(ctx, *f, tw, td, 0.75, "table", "dining_table", top, top);
    chair(ctx, f->point(tw / 2, td + 0.29), -f->out, cm);
    return true;
  }

  bool living_room(RoomCtx& ctx) {
    const double sw = rng_.uniform(1.8, 2.2), sd = 0.85;
    auto sf = against_wall(ctx, sw, sd, 1.6);
    if (!sf) return false;
    {
      SimObject& o = add_object("sofa", ObjectKind::kReceptacle, ctx.index);
      const Material fabric =
          mat(hsv(rng_.uniform(0, 360), rng_.uniform(0.2, 0.6), rng_.uniform(0.3, 0.7)),
              Pattern::kNoise, 0.03);
      o.parts.push_back(Primitive::box(sf->box(0.15, sw - 0.15, 0.2, sd, 0, 0.42), o.id, fabric));
      o.parts.push_back(
          Primitive::box(sf->box(0, sw, 0, 0.2, 0, 0.85), o.id, scaled_mat(fabric, 0.85)));
      o.parts.push_back(
          Primitive::box(sf->box(0, 0.15, 0.2, sd, 0, 0.6), o.id, scaled_mat(fabric, 0.9)));
      o.parts.push_back(
          Primitive::box(sf->box(sw - 0.15, sw, 0.2, sd, 0, 0.6), o.id, scaled_mat(fabric, 0.9)));
      finish_furniture(o, *sf, sw, sd, 0.42);
    }
    {
      const double tw = rng_.uniform(0.9, 1.2), td = 0.55, t0 = sd + 0.42;
      Frame tf = *sf;
      tf.origin = sf->point((sw - tw) / 2, t0);
      const Material top = random_wood(rng_);
      table(ctx, tf, tw, td, 0.42, "table", "coffee_table", top, scaled_mat(top, 0.8));
      ctx.occupied.push_back(tf.rect(0, tw, 0, td));
    }
    const int sofa_side = wall_side_of(*sf);
    const int opposite = sofa_side ^ 1;
    {
      const double w = rng_.uniform(1.2, 1.5), d = 0.45, h = 0.5;
      auto f = against_wall(ctx, w, d, 1.2, opposite, 60);
      if (!f) f = against_wall(ctx, w, d, 1.2);
      if (f) {
        const int stand =
            box_furniture(ctx, *f, w, d, h, "cabinet", "tv_stand",
                          mat(hsv(0, 0, rng_.uniform(0.15, 0.4)), Pattern::kStripes, w / 3),
                          random_wood(rng_), 0.16);
        SimObject& tv = add_object("tv", ObjectKind::kFixed, ctx.index);
        const double tw = std::min(w - 0.1, rng_.uniform(0.9, 1.1)), th = rng_.uniform(0.5, 0.62);
        tv.parts.push_back(Primitive::box(f->box((w - tw) / 2, (w + tw) / 2, 0.05, 0.11, h, h + th),
                                          tv.id, mat({25, 25, 25}, Pattern::kPlain)));
        finish_furniture(tv, *f, w, d, h + th / 2);
        tv.receptacle = stand;
      }
    }
    {
      const double w = rng_.uniform(0.8, 1.0), d = 0.35, h = rng_.uniform(1.65, 1.8);
      auto f = against_wall(ctx, w, d, 1.0);
      if (!f) return false;
      bookshelf(ctx, *f, w, d, h);
    }
    lamp(ctx);
    return true;
  }

  void lamp(RoomCtx& ctx) {
    const Rect& in = ctx.interior;
    std::vector<Vector2d> corners = {{in.lo.x() + 0.3, in.lo.y() + 0.3},
                                     {in.hi.x() - 0.3, in.lo.y() + 0.3},
                                     {in.lo.x() + 0.3, in.hi.y() - 0.3},
                                     {in.hi.x() - 0.3, in.hi.y() - 0.3}};
    rng_.shuffle(corners);
    for (const Vector2d& c : corners) {
      const Rect fp{c - Vector2d(0.2, 0.2), c + Vector2d(0.2, 0.2)};
      bool ok = true;
      for (const Rect& o : ctx.occupied) ok = ok && !fp.overlaps(o, 0.05);
      for (const Rect& k : ctx.keepout) ok = ok && !fp.overlaps(k);
      if (!ok) continue;
      SimObject& o = add_object("lamp", ObjectKind::kFixed, ctx.index);
      const Material metal = mat(hsv(0, 0, rng_.uniform(0.2, 0.7)));
      const Material shade =
          mat(hsv(rng_.uniform(20, 60), rng_.uniform(0.1, 0.5), 0.9), Pattern::kNoise, 0.05);
      o.parts.push_back(Primitive::cylinder(Vector3d(c.x(), c.y(), 0), 0.15, 0.03, o.id, metal));
      o.parts.push_back(Primitive::cylinder(Vector3d(c.x(), c.y(), 0.03), 0.015, 1.3, o.id, metal));
      o.parts.push_back(Primitive::cylinder(Vector3d(c.x(), c.y(), 1.3), 0.18, 0.28, o.id, shade));
      Frame f = centred_frame(c, (0.5 * (in.lo + in.hi) - c).normalized(), 0.36, 0.36);
      finish_furniture(o, f, 0.36, 0.36, 1.0);
      o.front = (0.5 * (in.lo + in.hi) - c).normalized();
      ctx.occupied.push_back(fp);
      return;
    }
  }

  bool bedroom(RoomCtx& ctx) {
    const double bw = rng_.uniform(1.4, 1.6), bl = 2.0;
    auto bf = against_wall(ctx, bw, bl, 0.8);
    if (!bf) return false;
    {
      SimObject& o = add_object("bed", ObjectKind::kReceptacle, ctx.index);
      const Material frame = random_wood(rng_);
      const Material sheet =
          mat(hsv(rng_.uniform(0, 360), rng_.uniform(0.1, 0.5), rng_.uniform(0.6, 0.95)),
              rng_.chance(0.5) ? Pattern::kChecker : Pattern::kStripes, 0.15);
      o.parts.push_back(Primitive::box(bf->box(0, bw, 0, bl, 0, 0.3), o.id, frame));
      o.parts.push_back(
          Primitive::box(bf->box(0.03, bw - 0.03, 0.03, bl - 0.03, 0.3, 0.5), o.id, sheet));
      add_surface(o, bf->box(0.2, bw - 0.2, 0.5, bl - 0.3, 0.5, 0.9), false, "bed", bf->out);
      finish_furniture(o, *bf, bw, bl, 0.5);
    }
    // Nightstand beside the head of the bed.
    {
      const int side = wall_side_of(*bf);
      const double s_bed = wall_s(ctx, *bf);
      const double nw = 0.45, nd = 0.4, nh = 0.55;
      std::vector<double> cands = {s_bed + bw + 0.06, s_bed - nw - 0.06};
      if (rng_.chance(0.5)) std::swap(cands[0], cands[1]);
      for (double s : cands) {
        if (s < 0 || s + nw > wall_length(ctx, side)) continue;
        const Frame f = wall_frame(ctx, side, s);
        const Rect fp = f.rect(0, nw, 0, nd);
        bool ok = fp.inside(ctx.interior, 1e-3);
        for (const Rect& o : ctx.occupied) ok = ok && !fp.overlaps(o, 0.02);
        for (const Rect& k : ctx.keepout) ok = ok && !fp.overlaps(k);
        if (!ok) continue;
        claim(ctx, f, nw, nd, 0.5);
        box_furniture(ctx, f, nw, nd, nh, "nightstand", "nightstand", random_wood(rng_),
                      random_wood(rng_));
        break;
      }
    }
    {
      const double w = rng_.uniform(1.0, 1.2), d = 0.5, h = 0.8;
      auto f = against_wall(ctx, w, d, 1.0);
      if (!f) return false;
      Material body = random_paint(rng_, 0.1, 0.5, 0.4, 0.9);
      body.pattern = Pattern::kStripes;
      body.scale = 0.2;
      box_furniture(ctx, *f, w, d, h, "cabinet", "dresser", body, random_wood(rng_));
    }
    if (rng_.chance(0.5)) {
      const double w = rng_.uniform(0.7, 0.9), d = 0.32, h = rng_.uniform(1.6, 1.75);
      auto f = against_wall(ctx, w, d, 0.9);
      if (f) bookshelf(ctx, *f, w, d, h);
    }
    lamp(ctx);
    return true;
  }

  bool office(RoomCtx& ctx) {
    const double dw = rng_.uniform(1.2, 1.6), dd = 0.7, dh = 0.75;
    auto df = against_wall(ctx, dw, dd, 1.2);
    if (!df) return false;
    {
      SimObject& o = add_object("desk", ObjectKind::kReceptacle, ctx.index);
      const Material top =
          rng_.chance(0.6) ? random_wood(rng_) : random_paint(rng_, 0.0, 0.2, 0.6, 0.95);
      const Material side = scaled_mat(top, 0.85);
      o.parts.push_back(Primitive::box(df->box(0, dw, 0, dd, dh - 0.03, dh), o.id, top));
      o.parts.push_back(Primitive::box(df->box(0, 0.03, 0, dd, 0, dh - 0.03), o.id, side));
      o.parts.push_back(Primitive::box(df->box(dw - 0.03, dw, 0, dd, 0, dh - 0.03), o.id, side));
      o.parts.push_back(
          Primitive::box(df->box(0.03, dw - 0.03, 0.02, 0.04, 0.35, dh - 0.03), o.id, side));
      add_surface(o, df->box(0.05, dw - 0.05, 0.05, dd - 0.05, dh, dh + 0.5), false, "desk",
                  df->out);
      finish_furniture(o, *df, dw, dd, dh);
      const int desk = o.id;
      // Monitor at the back of the desk.
      SimObject& mon = add_object("monitor", ObjectKind::kFixed, ctx.index);
      const double cx = dw * rng_.uniform(0.35, 0.65);
      const Material black = mat({30, 30, 32});
      mon.parts.push_back(
          Primitive::box(df->box(cx - 0.1, cx + 0.1, 0.08, 0.24, dh, dh + 0.02), mon.id, black));
      mon.parts.push_back(Primitive::box(
          df->box(cx - 0.02, cx + 0.02, 0.12, 0.15, dh + 0.02, dh + 0.14), mon.id, black));
      mon.parts.push_back(
          Primitive::box(df->box(cx - 0.28, cx + 0.28, 0.10, 0.13, dh + 0.12, dh + 0.45), mon.id,
                         mat({20, 20, 22}, Pattern::kPlain)));
      finish_furniture(mon, *df, dw, dd, dh + 0.28);
      mon.receptacle = desk;
      slot(desk, 0)->taken.push_back(df->rect(cx - 0.3, cx + 0.3, 0.0, 0.27));
      chair(ctx, df->point(dw * rng_.uniform(0.35, 0.65), dd + 0.35), -df->out,
            random_paint(rng_, 0.2, 0.8, 0.2, 0.6));
    }
    {
      const double w = rng_.uniform(0.8, 1.0), d = 0.35, h = rng_.uniform(1.65, 1.8);
      auto f = against_wall(ctx, w, d, 1.0);
      if (!f) return false;
      bookshelf(ctx, *f, w, d, h);
    }
    if (rng_.chance(0.6)) {
      const double w = rng_.uniform(0.6, 0.9), d = 0.45, h = 0.7;
      auto f = against_wall(ctx, w, d, 0.9);
      if (f) {
        box_furniture(ctx, *f, w, d, h, "cabinet", "dresser",
                      random_paint(rng_, 0.0, 0.3, 0.3, 0.9), random_wood(rng_));
      }
    }
    return true;
  }

  // ----- small objects
  struct Built {
    std::vector<Primitive> parts;  // canonical: facing -y, anchor at the origin
  };

  // Colour of a category's object: its own hue (random where the category allows any).
  Material object_material(const std::string& cat) {
    auto any = [&](double s0, double s1, double v0, double v1) {
      return hsv(rng_.uniform(0, 360), rng_.uniform(s0, s1), rng_.uniform(v0, v1));
    };
    cv::Vec3b c;
    if (cat == "apple") {
      c = rng_.chance(0.6) ? hsv(rng_.uniform(355, 365), 0.85, 0.75)
                           : hsv(rng_.uniform(75, 95), 0.7, 0.7);
    } else if (cat == "orange") {
      c = hsv(rng_.uniform(25, 35), 0.9, 0.95);
    } else if (cat == "banana") {
      c = hsv(rng_.uniform(50, 58), 0.8, 0.95);
    } else if (cat == "milk") {
      c = hsv(0, 0, 0.95);
    } else if (cat == "cheese") {
      c = hsv(rng_.uniform(45, 55), 0.7, 0.95);
    } else if (cat == "plant") {
      c = hsv(rng_.uniform(20, 35), 0.6, 0.6);  // the pot; foliage is set separately
    } else if (cat == "plate" || cat == "bowl") {
      c = rng_.chance(0.5) ? hsv(0, 0, rng_.uniform(0.85, 0.98)) : any(0.3, 0.7, 0.5, 0.9);
    } else if (cat == "laptop" || cat == "keyboard" || cat == "remote" || cat == "phone") {
      c = hsv(rng_.uniform(0, 360), rng_.uniform(0, 0.15), rng_.uniform(0.1, 0.6));
    } else {
      c = any(0.45, 0.9, 0.45, 0.95);
    }
    static const Pattern kPatterns[] = {Pattern::kPlain, Pattern::kStripes, Pattern::kDots,
                                        Pattern::kBand, Pattern::kChecker};
    Pattern p = kPatterns[rng_.integer(0, 4)];
    if (cat == "apple" || cat == "orange" || cat == "banana" || cat == "cheese")
      p = Pattern::kNoise;
    if (cat == "book") p = rng_.chance(0.5) ? Pattern::kBand : Pattern::kStripes;
    if (cat == "soda_can" || cat == "milk" || cat == "juice" || cat == "bottle") p = Pattern::kBand;
    const cv::Vec3b c2 = p == Pattern::kNoise ? scaled(c, 0.8) : any(0.3, 0.9, 0.2, 0.9);
    return mat(c, p, rng_.uniform(0.01, 0.03), c2);
  }

  // Builds an object of `cat` in its canonical frame; `standing` for books in shelves.
  Built build(const std::string& cat, bool standing) {
    Built b;
    const Material m = object_material(cat);
    auto cyl = [&](double r, double h, double z0 = 0, const Material* mm = nullptr) {
      b.parts.push_back(Primitive::cylinder(Vector3d(0, 0, z0), r, h, 0, mm ? *mm : m));
    };
    auto box = [&](double sx, double sy, double sz, Vector3d c = Vector3d::Zero(),
                   const Material* mm = nullptr) {
      b.parts.push_back(Primitive::box(
          {c + Vector3d(-sx / 2, -sy / 2, 0), c + Vector3d(sx / 2, sy / 2, sz)}, 0, mm ? *mm : m));
    };
    if (cat == "mug") {
      const double r = rng_.uniform(0.038, 0.046), h = rng_.uniform(0.09, 0.11);
      cyl(r, h);
      box(0.02, 0.012, h * 0.6, Vector3d(r + 0.008, 0, h * 0.2));
    } else if (cat == "cup") {
      cyl(rng_.uniform(0.032, 0.038), rng_.uniform(0.07, 0.09));
    } else if (cat == "bowl") {
      cyl(rng_.uniform(0.065, 0.085), rng_.uniform(0.05, 0.065));
    } else if (cat == "plate") {
      cyl(rng_.uniform(0.1, 0.125), 0.02);
    } else if (cat == "bottle") {
      const double r = rng_.uniform(0.03, 0.038), h = rng_.uniform(0.2, 0.26);
      cyl(r, h * 0.7);
      cyl(r * 0.4, h * 0.3, h * 0.7);
    } else if (cat == "book") {
      const double th = rng_.uniform(0.03, 0.05), dp = rng_.uniform(0.15, 0.2),
                   ht = rng_.uniform(0.21, 0.27);
      if (standing) {
        box(th, dp, ht);
      } else {
        box(dp, ht, th);
      }
    } else if (cat == "vase") {
      cyl(rng_.uniform(0.045, 0.065), rng_.uniform(0.18, 0.28));
    } else if (cat == "plant") {
      const double r = rng_.uniform(0.055, 0.07), h = rng_.uniform(0.09, 0.12);
      cyl(r, h);
      Material leaf =
          mat(hsv(rng_.uniform(90, 140), rng_.uniform(0.5, 0.8), rng_.uniform(0.35, 0.6)),
              Pattern::kNoise, 0.015);
      const double fr = rng_.uniform(0.08, 0.11);
      b.parts.push_back(Primitive::sphere(Vector3d(0, 0, h + fr * 0.8), fr, 0, leaf));
    } else if (cat == "apple" || cat == "orange") {
      const double r = rng_.uniform(0.036, 0.045);
      b.parts.push_back(Primitive::sphere(Vector3d(0, 0, r), r, 0, m));
    } else if (cat == "banana") {
      box(rng_.uniform(0.16, 0.2), 0.045, 0.04);
    } else if (cat == "milk") {
      box(0.075, 0.075, rng_.uniform(0.19, 0.23));
    } else if (cat == "juice") {
      box(0.065, 0.095, rng_.uniform(0.18, 0.21));
    } else if (cat == "cheese") {
      box(rng_.uniform(0.09, 0.12), rng_.uniform(0.07, 0.09), rng_.uniform(0.04, 0.06));
    } else if (cat == "yogurt") {
      cyl(0.036, rng_.uniform(0.06, 0.08));
    } else if (cat == "soda_can") {
      cyl(0.033, 0.12);
    } else if (cat == "cereal_box") {
      box(rng_.uniform(0.18, 0.21), 0.07, rng_.uniform(0.26, 0.3));
    } else if (cat == "jar") {
      const double r = rng_.uniform(0.04, 0.05), h = rng_.uniform(0.1, 0.13);
      cyl(r, h);
      Material lid = mat(hsv(rng_.uniform(0, 360), 0.6, 0.6));
      cyl(r + 0.003, 0.02, h, &lid);
    } else if (cat == "teapot") {
      const double r = rng_.uniform(0.065, 0.08), h = rng_.uniform(0.11, 0.14);
      cyl(r, h);
      box(0.06, 0.02, 0.02, Vector3d(r + 0.025, 0, h * 0.55));
      box(0.02, 0.02, h * 0.6, Vector3d(-r - 0.01, 0, h * 0.2));
      cyl(r * 0.4, 0.03, h);
    } else if (cat == "remote") {
      box(0.05, rng_.uniform(0.16, 0.2), 0.022);
    } else if (cat == "laptop") {
      const double w = rng_.uniform(0.3, 0.36), d = rng_.uniform(0.21, 0.25), h = d * 0.95;
      box(w, d, 0.02);
      // The screen, opened 105 degrees: tilted back about the hinge at the back edge.
      const double tilt = 15.0 * M_PI / 180.0;
      Eigen::Matrix3d R;
      R << 1, 0, 0, 0, std::cos(tilt), std::sin(tilt), 0, -std::sin(tilt), std::cos(tilt);
      const Vector3d hinge(0, d / 2, 0.02);
      const Vector3d centre = hinge + R * Vector3d(0, -0.005, h / 2);
      Material screen = mat({40, 40, 40}, Pattern::kPlain);
      screen.colour = scaled(m.colour, 0.6);
      b.parts.push_back(
          Primitive::oriented_box(centre, R, Vector3d(w / 2, 0.005, h / 2), 0, screen));
    } else if (cat == "keyboard") {
      Material k = m;
      k.pattern = Pattern::kChecker;
      k.scale = 0.018;
      box(rng_.uniform(0.4, 0.45), 0.14, 0.025, Vector3d::Zero(), &k);
    } else if (cat == "phone") {
      box(0.072, 0.15, 0.01);
    } else if (cat == "clock") {
      Material face = m;
      face.pattern = Pattern::kDots;
      face.scale = 0.04;
      box(rng_.uniform(0.1, 0.14), 0.06, rng_.uniform(0.1, 0.14), Vector3d::Zero(), &face);
    } else if (cat == "candle") {
      cyl(rng_.uniform(0.028, 0.04), rng_.uniform(0.08, 0.15));
    } else if (cat == "tissue_box") {
      box(0.24, 0.12, rng_.uniform(0.08, 0.1));
    } else {
      throw std::logic_error("apartment: no shape for category " + cat);
    }
    return b;
  }

  // Tries to place an object of `cat` on a surface with one of `tags`; returns its id or 0.
  int place_small(const std::string& cat, const std::vector<std::string>& tags) {
    std::vector<std::size_t> cands;
    for (std::size_t i = 0; i < slots_.size(); ++i) {
      const Surface& s = apt_.object(slots_[i].object).surfaces[slots_[i].surface];
      if (std::find(tags.begin(), tags.end(), s.tag) != tags.end()) cands.push_back(i);
    }
    rng_.shuffle(cands);
    for (std::size_t k = 0; k < cands.size() && k < 4; ++k) {
      SurfaceSlot& sl = slots_[cands[k]];
      const Surface& s = apt_.object(sl.object).surfaces[sl.surface];
      const bool standing = s.tag == "shelf";
      Built b = build(cat, standing);
      // Turn the object (built facing -y) to face the surface's front.
      int quarters = 0;
      if (s.front.x() > 0.5) {
        quarters = 1;
      } else if (s.front.y() > 0.5) {
        quarters = 2;
      } else if (s.front.x() < -0.5) {
        quarters = 3;
      }
      if (cat == "book" && !standing) quarters += rng_.integer(0, 1);
      for (Primitive& p : b.parts) p = rotate_quarter(p, quarters);
      SimObject probe;
      probe.kind = ObjectKind::kPickable;
      probe.parts = b.parts;
      const Aabb local = object_box(probe, Vector3d::Zero(), 0);
      const Vector3d ext = local.max - local.min;
      if (s.region.min.z() + ext.z() > s.region.max.z()) continue;
      for (int t = 0; t < 40; ++t) {
        const double x0 = s.region.min.x() - local.min.x(), x1 = s.region.max.x() - local.max.x();
        const double y0 = s.region.min.y() - local.min.y(), y1 = s.region.max.y() - local.max.y();
        if (x1 < x0 || y1 < y0) break;
        const Vector3d anchor(rng_.uniform(x0, x1), rng_.uniform(y0, y1), s.region.min.z());
        const Rect fp{(anchor + local.min).head<2>(), (anchor + local.max).head<2>()};
        bool free = true;
        for (const Rect& r : sl.taken) free = free && !fp.overlaps(r, 0.03);
        if (!free) continue;
        SimObject& o = add_object(cat, ObjectKind::kPickable, apt_.object(sl.object).room);
        o.parts = b.parts;
        for (Primitive& p : o.parts) p.instance = o.id;
        o.size = ext;
        o.anchor = anchor;
        o.receptacle = sl.object;
        o.surface = sl.surface;
        sl.taken.push_back(fp);
        return o.id;
      }
    }
    return 0;
  }

  bool small_objects() {
    // Where each category belongs (placement by function).
    const std::map<std::string, std::vector<std::string>> places = {
        {"mug", {"counter", "dining_table", "desk", "coffee_table", "nightstand"}},
        {"cup", {"counter", "dining_table", "desk", "nightstand"}},
        {"bowl", {"counter", "dining_table", "coffee_table"}},
        {"plate", {"counter", "dining_table"}},
        {"bottle", {"counter", "fridge", "dining_table", "desk"}},
        {"book", {"shelf", "coffee_table", "nightstand", "desk", "bed"}},
        {"vase", {"shelf_top", "coffee_table", "dining_table", "dresser", "tv_stand", "shelf"}},
        {"plant", {"shelf_top", "desk", "tv_stand", "dresser", "coffee_table"}},
        {"apple", {"fridge", "dining_table", "counter"}},
        {"orange", {"fridge", "dining_table", "counter"}},
        {"banana", {"dining_table", "counter"}},
        {"milk", {"fridge"}},
        {"juice", {"fridge"}},
        {"cheese", {"fridge"}},
        {"yogurt", {"fridge"}},
        {"soda_can", {"fridge", "desk", "coffee_table"}},
        {"cereal_box", {"counter", "shelf"}},
        {"jar", {"counter", "fridge", "shelf"}},
        {"teapot", {"counter", "dining_table"}},
        {"remote", {"coffee_table", "tv_stand"}},
        {"laptop", {"desk", "coffee_table", "bed"}},
        {"keyboard", {"desk"}},
        {"phone", {"desk", "nightstand", "coffee_table", "bed"}},
        {"clock", {"nightstand", "shelf", "dresser", "tv_stand", "shelf_top"}},
        {"candle", {"dining_table", "coffee_table", "dresser", "shelf", "nightstand"}},
        {"tissue_box", {"nightstand", "coffee_table", "dresser", "desk"}},
    };
    // Several objects of one category in every apartment, so re-identification is not trivial.
    const std::vector<std::pair<std::string, std::vector<std::string>>> required = {
        {"mug", {"counter"}},
        {"mug", {"dining_table", "desk", "coffee_table"}},
        {"book", {"shelf"}},
        {"book", {"shelf"}},
        {"book", {"shelf", "coffee_table", "nightstand"}},
        {"milk", {"fridge"}},
        {"cheese", {"fridge"}},
        {"juice", {"fridge"}},
        {"bowl", {"counter", "dining_table"}},
    };
    for (const auto& [cat, tags] : required) {
      if (place_small(cat, tags) == 0) return false;
    }
    std::vector<std::string> cats;
    for (const auto& [c, _] : places) cats.push_back(c);
    const int target = rng_.integer(26, 44);
    int placed = int(required.size());
    for (int attempt = 0; attempt < 400 && placed < target; ++attempt) {
      const std::string& cat = cats[rng_.index(cats)];
      if (place_small(cat, places.at(cat)) != 0) ++placed;
    }
    return placed >= 20;
  }

  void name_objects() {
    std::map<std::string, int> count;
    for (SimObject& o : apt_.objects)
      o.name = o.category + "_" + std::to_string(++count[o.category]);
  }

  Rng rng_;
  Apartment apt_;
  std::vector<RoomCtx> ctx_;
  std::vector<SurfaceSlot> slots_;
  bool fridge_hinge_left_ = true;
};

}  // namespace

std::string_view to_string(RoomType t) {
  switch (t) {
    case RoomType::kKitchen:
      return "kitchen";
    case RoomType::kLivingRoom:
      return "living room";
    case RoomType::kBedroom:
      return "bedroom";
    case RoomType::kOffice:
      return "office";
  }
  return "room";
}

std::string_view to_string(ObjectKind k) {
  switch (k) {
    case ObjectKind::kPickable:
      return "pickable";
    case ObjectKind::kReceptacle:
      return "receptacle";
    case ObjectKind::kArticulated:
      return "articulated";
    case ObjectKind::kFixed:
      return "fixed";
  }
  return "fixed";
}

double Door::open_sign() const {
  // The free edge moves along z x along when the angle grows; it must move outward.
  const Vector2d perp(-along.y(), along.x());
  return perp.dot(outward) >= 0 ? 1.0 : -1.0;
}

int Apartment::room_at(const Eigen::Vector2d& p) const {
  for (std::size_t i = 0; i < rooms.size(); ++i) {
    if (rooms[i].contains(p)) return int(i);
  }
  return -1;
}

int Apartment::room_of_type(RoomType t) const {
  for (std::size_t i = 0; i < rooms.size(); ++i) {
    if (rooms[i].type == t) return int(i);
  }
  return -1;
}

std::vector<int> Apartment::of_category(const std::string& category) const {
  std::vector<int> out;
  for (const SimObject& o : objects) {
    if (o.category == category) out.push_back(o.id);
  }
  return out;
}

std::vector<std::string> Apartment::categories() const {
  std::set<std::string> s;
  for (const SimObject& o : objects) s.insert(o.category);
  return {s.begin(), s.end()};
}

void append_object_primitives(const SimObject& o, const Eigen::Vector3d& anchor, double door_angle,
                              std::vector<Primitive>& out) {
  if (o.kind == ObjectKind::kPickable) {
    for (const Primitive& p : o.parts) out.push_back(p.translated(anchor));
  } else {
    out.insert(out.end(), o.parts.begin(), o.parts.end());
  }
  if (o.door) {
    const Door& d = *o.door;
    const double phi = d.open_sign() * door_angle;
    const Eigen::Matrix3d Rz = rot_z(phi);
    const Vector3d ex = Rz * Vector3d(d.along.x(), d.along.y(), 0);
    const Vector3d ey = Rz * Vector3d(d.outward.x(), d.outward.y(), 0);
    Eigen::Matrix3d R;
    R.col(0) = ex;
    R.col(1) = ey;
    R.col(2) = ex.cross(ey);
    const Vector3d hinge(d.hinge.x(), d.hinge.y(), d.z0);
    const Vector3d up = Vector3d::UnitZ();
    const Vector3d c =
        hinge + ex * (d.size.x() / 2) + ey * (d.size.y() / 2) + up * (d.size.z() / 2);
    out.push_back(Primitive::oriented_box(c, R, d.size / 2, o.id, d.material));
    const double hh = std::min(0.4, 0.35 * d.size.z());
    const Vector3d hc =
        hinge + ex * (d.size.x() - 0.05) + ey * (d.size.y() + 0.015) + up * (d.size.z() * 0.55);
    out.push_back(Primitive::oriented_box(hc, R, Vector3d(0.012, 0.015, hh / 2), o.id, d.handle));
  }
}

Aabb object_box(const SimObject& o, const Eigen::Vector3d& anchor, double door_angle) {
  std::vector<Primitive> prims;
  append_object_primitives(o, anchor, door_angle, prims);
  Aabb box{Vector3d::Constant(std::numeric_limits<double>::infinity()),
           Vector3d::Constant(-std::numeric_limits<double>::infinity())};
  for (const Primitive& p : prims) {
    const Aabb b = p.bounds();
    box.min = box.min.cwiseMin(b.min);
    box.max = box.max.cwiseMax(b.max);
  }
  return box;
}

Apartment generate_apartment(std::uint64_t seed) {
  for (std::uint64_t attempt = 0; attempt < 200; ++attempt) {
    Generator g(seed, attempt);
    if (!g.run()) continue;
    Apartment apt = g.take();
    // Every room must be reachable from every other one: furniture must not cut the floor.
    const NavGrid nav(apt);
    int comp = -2;
    bool connected = true;
    for (const Room& r : apt.rooms) {
      const auto p = nav.nearest_free(r.centre());
      const int c = p ? nav.component(*p) : -1;
      if (c < 0 || (comp != -2 && c != comp)) connected = false;
      comp = c;
    }
    if (connected) return apt;
  }
  throw std::logic_error("apartment: no layout found for seed " + std::to_string(seed));
}

}  // namespace pom::sim
