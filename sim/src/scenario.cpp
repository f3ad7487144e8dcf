#include "pom/sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <stdexcept>

#include "pom/sim/renderer.hpp"
#include "pom/sim/rng.hpp"

namespace pom::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

std::string words(const std::string& category) {
  std::string s = category;
  std::replace(s.begin(), s.end(), '_', ' ');
  return s;
}

StampNs stamp_of(FrameId f, double hz) { return StampNs(std::llround(double(f) * 1e9 / hz)); }

Vector3d hand_anchor(const SimObject& o, const Pose& camera, const ScriptTiming& timing) {
  return camera.to_world(timing.hand) - Vector3d(0, 0, o.size.z() / 2);
}

// ---------------------------------------------------------------------------------------------
// The script builder: moves the camera, keeps the planned state of the world (where each object
// rests now), and records events and narrations.
class Builder {
 public:
  Builder(const Apartment& apt, const std::string& name, std::uint64_t seed,
          const ScriptTiming& timing)
      : apt_(apt),
        nav_(apt),
        cam_(apt, nav_,
             [&] {
               CameraPathConfig c;
               c.hz = timing.hz;
               return c;
             }()),
        rng_(hash_seed(seed, hash_name(name), 0x5C21)),
        timing_(timing) {
    script_.scenario = name;
    script_.seed = seed;
    script_.timing = timing;
    for (const SimObject& o : apt_.objects) {
      anchor_[o.id] = o.anchor;
      receptacle_[o.id] = o.receptacle;
    }
  }

  const Apartment& apt() const { return apt_; }
  Rng& rng() { return rng_; }
  int frame() const { return cam_.frames(); }
  const SimObject& obj(int id) const { return apt_.object(id); }
  int receptacle_of(int id) const { return receptacle_.at(id); }
  Vector3d anchor_of(int id) const { return anchor_.at(id); }

  // ----- queries on the planned state
  std::vector<int> resting_on(int receptacle) const {
    std::vector<int> out;
    for (const auto& [id, r] : receptacle_) {
      if (r == receptacle && obj(id).kind == ObjectKind::kPickable && id != held_)
        out.push_back(id);
    }
    return out;
  }
  bool on_top(int id) const {  // resting on an open surface (not in a fridge / shelf)
    const int r = receptacle_of(id);
    if (r == 0 || obj(id).kind != ObjectKind::kPickable) return false;
    const Surface* s = surface_under(id);
    return s && !s->inside;
  }
  const Surface* surface_under(int id) const {
    const int r = receptacle_of(id);
    if (r == 0) return nullptr;
    const Vector3d a = anchor_of(id);
    for (const Surface& s : obj(r).surfaces) {
      if (std::abs(s.region.min.z() - a.z()) < 1e-6 && a.x() >= s.region.min.x() - 1e-6 &&
          a.x() <= s.region.max.x() + 1e-6 && a.y() >= s.region.min.y() - 1e-6 &&
          a.y() <= s.region.max.y() + 1e-6) {
        return &s;
      }
    }
    return nullptr;
  }
  std::vector<int> furniture_in(int room, bool with_open_surface) const {
    std::vector<int> out;
    for (const SimObject& o : apt_.objects) {
      if (o.room != room ||
          (o.kind != ObjectKind::kReceptacle && o.kind != ObjectKind::kArticulated))
        continue;
      if (with_open_surface) {
        bool any = false;
        for (const Surface& s : o.surfaces) any = any || !s.inside;
        if (!any) continue;
      }
      out.push_back(o.id);
    }
    return out;
  }
  int first_of(int room, const std::string& category) const {
    for (const SimObject& o : apt_.objects) {
      if (o.room == room && o.category == category) return o.id;
    }
    return 0;
  }
  //! Rooms in loop order (the 2 x 2 grid's cycle) starting at `room`.
  std::vector<int> loop_from(int room) const {
    const int order[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    std::vector<int> cyc;
    for (const auto& g : order) {
      for (std::size_t i = 0; i < apt_.rooms.size(); ++i) {
        if (apt_.rooms[i].grid_x == g[0] && apt_.rooms[i].grid_y == g[1]) cyc.push_back(int(i));
      }
    }
    const auto it = std::find(cyc.begin(), cyc.end(), room);
    std::rotate(cyc.begin(), it, cyc.end());
    return cyc;
  }

  // ----- viewpoints
  struct View {
    Vector2d position;
    Vector3d look;
  };
  View view_of(int id) const {
    const SimObject& o = obj(id);
    const Aabb b = object_box(o, Vector3d::Zero(), 0.0);
    const Vector2d c = b.center().head<2>();
    const Vector2d e = 0.5 * (b.max - b.min).head<2>();
    // Far enough to see the whole width, and for shelves and the fridge every level inside
    // (70 x 55 degree field of view at 640 x 480).
    const double half_fov = 0.5 * 70.0 * M_PI / 180.0,
                 half_vfov = std::atan(std::tan(half_fov) * 0.75);
    double d = (o.width / 2 + 0.1) / std::tan(0.8 * half_fov);
    double z0 = 1e9, z1 = -1e9;
    for (const Surface& s : o.surfaces) {
      if (!s.inside) continue;
      z0 = std::min(z0, s.region.min.z());
      z1 = std::max(z1, s.region.max.z());
    }
    if (z1 > z0 && z1 - z0 > 0.6)
      d = std::max(d, (0.5 * (z1 - z0) + 0.05) / std::tan(0.85 * half_vfov));
    d = std::clamp(d, o.kind == ObjectKind::kArticulated ? 1.35 : 1.0, 2.2);
    // Reachable from where the camera is now; from the front, else (free-standing tables) from
    // another side.
    const int here = nav_.component(cam_.position());
    const Vector2d f0 = o.front;
    for (const Vector2d& f :
         {f0, Vector2d(-f0.y(), f0.x()), Vector2d(f0.y(), -f0.x()), Vector2d(-f0)}) {
      const Vector2d across(-f.y(), f.x());
      const Vector2d face = c + f * (std::abs(f.x()) * e.x() + std::abs(f.y()) * e.y());
      for (double dd : {d, d + 0.3, d - 0.2, d + 0.6, d - 0.4, d + 0.9, d + 1.2}) {
        if (dd < 0.7) continue;
        for (double lat : {0.0, 0.3, -0.3, 0.6, -0.6, 0.9, -0.9}) {
          const Vector2d p = face + f * dd + across * lat;
          if (nav_.free(p) && nav_.component(p) == here && apt_.room_at(p) == o.room) {
            return {p, o.look_point};
          }
        }
      }
    }
    throw std::runtime_error("scenario: no reachable place to stand in front of " + o.name);
  }

  // ----- camera actions
  void start_in(int room, int look_at_id) {
    const Room& r = apt_.rooms.at(std::size_t(room));
    const auto p = nav_.nearest_free(r.centre());
    if (!p) throw std::runtime_error("scenario: no free floor in the " + r.name);
    cam_.start(*p, look_at_id ? obj(look_at_id).look_point
                              : Vector3d(r.centre().x() + 1, r.centre().y(), 1.0));
  }
  void look_around(double seconds) { cam_.look_around(seconds); }
  void hold(double seconds, int target = 0) {
    cam_.hold(int(std::lround(seconds * timing_.hz)), target);
  }

  //! Walks to the furniture's viewpoint and looks at it (panning across wide pieces).
  void visit(int id, double dwell_s) {
    const FrameId start = frame();
    const View v = view_of(id);
    cam_.walk_to(v.position, v.look, id);
    const SimObject& o = obj(id);
    if (o.width > 1.3 && dwell_s > 0.5) {
      const Vector2d across(-o.front.y(), o.front.x());
      const Vector3d a = v.look + Vector3d(across.x(), across.y(), 0) * (o.width / 3);
      cam_.pan(a, 0.6, id);
      cam_.pan(v.look - Vector3d(across.x(), across.y(), 0) * (o.width / 3), 1.1, id);
      cam_.pan(v.look, 0.6, id);
      if (dwell_s > 2.3) hold(dwell_s - 2.3, id);
    } else if (dwell_s > 0) {
      hold(dwell_s, id);
    }
    plan("frames " + std::to_string(start) + "-" + std::to_string(frame() - 1) +
         ": walk to and look at " + o.name + " (" + apt_.rooms[std::size_t(o.room)].name + ")");
  }
  void look_at_object(int id, double seconds) {
    const Vector3d c = object_box(obj(id), anchor_of(id), 0.0).center();
    cam_.turn_to(c, seconds, id);
  }

  // ----- events
  void pick(int id) {
    const SimObject& o = obj(id);
    const int r = receptacle_of(id);
    if (held_ != 0) throw std::logic_error("scenario: pick with a full hand");
    look_at_object(id, 0.5);
    const FrameId f = align(frame());
    SimEvent e;
    e.frame = f;
    e.type = "pick";
    e.verb = "pick";
    e.object = id;
    e.receptacle = r;
    e.actor = "camera_wearer";
    e.narration = "#C C picks the " + words(o.category) + " from the " + words(obj(r).category);
    add(e, {id, r});
    receptacle_[id] = 0;
    held_ = id;
    cam_.hold(timing_.transit_frames + 4, r);
  }

  void place(int id, int receptacle, std::optional<Vector3d> preferred = std::nullopt) {
    const SimObject& o = obj(id);
    if (held_ != id) throw std::logic_error("scenario: place of an object not in hand");
    const auto spot = find_spot(id, receptacle, preferred);
    if (!spot)
      throw std::runtime_error("scenario: no free spot for " + o.name + " on " +
                               obj(receptacle).name);
    const Surface& s = obj(receptacle).surfaces[spot->second];
    cam_.turn_to(spot->first + Vector3d(0, 0, o.size.z() / 2), 0.5, receptacle);
    const FrameId f = align(frame() + timing_.transit_frames);
    SimEvent e;
    e.frame = f;
    e.type = "place";
    e.verb = "place";
    e.object = id;
    e.receptacle = receptacle;
    e.actor = "camera_wearer";
    e.anchor = spot->first;
    e.narration = std::string("#C C ") + (s.inside ? "puts the " : "places the ") +
                  words(o.category) + (s.inside ? " in the " : " on the ") +
                  words(obj(receptacle).category);
    add(e, {id, receptacle});
    receptacle_[id] = receptacle;
    anchor_[id] = spot->first;
    held_ = 0;
    cam_.hold(6, receptacle);
  }

  void open(int id) { door(id, true); }
  void close(int id) { door(id, false); }

  //! A second person moves `id` to `receptacle` at a frame in [lo, hi) (already filmed) when
  //! the camera sees the object neither before nor after the move (checked by rendering).
  void move_by_other_during(int id, int receptacle, FrameId lo, FrameId hi) {
    const auto spot = find_spot(id, receptacle, std::nullopt);
    if (!spot) throw std::runtime_error("scenario: no free spot for " + obj(id).name);
    const int margin = 10;
    std::vector<FrameId> cands;
    for (FrameId f = (lo + hi) / 2, k = 0; k < hi - lo; ++k) {
      const FrameId g = f + ((k % 2) ? (k + 1) / 2 : -(k / 2));
      if (g >= lo + margin && g < hi - margin) cands.push_back(g);
    }
    for (FrameId f : cands) {
      bool seen = false;
      for (FrameId g = f - margin; g <= f + margin && !seen; ++g) {
        seen = sees(id, g < f ? anchor_of(id) : spot->first, g);
      }
      if (seen) continue;
      SimEvent e;
      e.frame = f;
      e.type = "move_by_other";
      e.verb = "move";
      e.object = id;
      e.receptacle = receptacle;
      e.actor = "other_person";
      e.anchor = spot->first;
      script_.events.push_back(e);
      plan("frame " + std::to_string(f) + ": another person moves " + obj(id).name + " from " +
           obj(receptacle_of(id)).name + " to " + obj(receptacle).name + " (not narrated)");
      receptacle_[id] = receptacle;
      anchor_[id] = spot->first;
      return;
    }
    throw std::runtime_error("scenario: the camera never looks away from " + obj(id).name);
  }

  //! A free place for `id` on `receptacle` (nearest the front middle of a surface), or nullopt;
  //! `ignore` is an object to leave out (one that will have gone by then).
  std::optional<std::pair<Vector3d, int>> find_spot(int id, int receptacle,
                                                    std::optional<Vector3d> preferred,
                                                    int ignore = 0) const {
    const SimObject& o = obj(id);
    const Aabb local = object_box(o, Vector3d::Zero(), 0.0);
    const SimObject& r = obj(receptacle);
    // Everything the object must not touch (3 cm gap), the swing of doors included.
    std::vector<Aabb> obstacles;
    for (const SimObject& other : apt_.objects) {
      if (other.id == id || other.id == receptacle || other.id == held_ || other.id == ignore)
        continue;
      Aabb ob = other.kind == ObjectKind::kPickable ? object_box(other, anchor_of(other.id), 0.0)
                                                    : object_box(other, Vector3d::Zero(), 0.0);
      if (other.door) {
        const Vector2d f = other.front;
        ob.min.head<2>() = ob.min.head<2>().cwiseMin(ob.min.head<2>() + 0.35 * f);
        ob.max.head<2>() = ob.max.head<2>().cwiseMax(ob.max.head<2>() + 0.35 * f);
      }
      obstacles.push_back(ob.grown(0.03));
    }
    auto valid = [&](const Vector3d& a, const Surface& s) {
      const Aabb b{a + local.min, a + local.max};
      if (b.min.x() < s.region.min.x() - 1e-9 || b.max.x() > s.region.max.x() + 1e-9 ||
          b.min.y() < s.region.min.y() - 1e-9 || b.max.y() > s.region.max.y() + 1e-9 ||
          b.max.z() > s.region.max.z()) {
        return false;
      }
      for (const Aabb& ob : obstacles) {
        // Things below the support (the counter under a microwave's floor) do not count.
        if (ob.intersects(b) && ob.max.z() > b.min.z() + 0.03 + 1e-6) return false;
      }
      return true;
    };
    std::optional<std::pair<Vector3d, int>> best;
    double best_score = 1e18;
    for (std::size_t si = 0; si < r.surfaces.size(); ++si) {
      const Surface& s = r.surfaces[si];
      if (s.region.min.z() + (local.max.z() - local.min.z()) > s.region.max.z()) continue;
      const Vector2d lo = s.region.min.head<2>() - local.min.head<2>();
      const Vector2d hi = s.region.max.head<2>() - local.max.head<2>();
      if ((hi.array() < lo.array()).any()) continue;
      if (preferred && std::abs(preferred->z() - s.region.min.z()) < 1e-6 && valid(*preferred, s)) {
        return std::make_pair(*preferred, int(si));
      }
      // The free place nearest the middle of the surface's front edge (visible, in reach),
      // on a 2 cm grid.
      const Vector2d mid = 0.5 * (s.region.min + s.region.max).head<2>();
      const Vector2d ext = (s.region.max - s.region.min).head<2>();
      const Vector2d front_mid = mid + s.front.cwiseProduct(0.5 * ext);
      const int nx = int((hi.x() - lo.x()) / 0.02) + 1, ny = int((hi.y() - lo.y()) / 0.02) + 1;
      for (int iy = 0; iy < ny; ++iy) {
        for (int ix = 0; ix < nx; ++ix) {
          const Vector3d a(
              nx > 1 ? lo.x() + (hi.x() - lo.x()) * ix / (nx - 1) : 0.5 * (lo.x() + hi.x()),
              ny > 1 ? lo.y() + (hi.y() - lo.y()) * iy / (ny - 1) : 0.5 * (lo.y() + hi.y()),
              s.region.min.z());
          const double score = (a.head<2>() - front_mid).norm() + 0.5 * double(si);
          if (score >= best_score || !valid(a, s)) continue;
          best_score = score;
          best = std::make_pair(a, int(si));
        }
      }
    }
    return best;
  }

  Script finish() {
    script_.camera = cam_.take();
    std::stable_sort(script_.events.begin(), script_.events.end(),
                     [](const SimEvent& a, const SimEvent& b) { return a.frame < b.frame; });
    narrate();
    return std::move(script_);
  }

  void plan(const std::string& line) { script_.plan.push_back(line); }

 private:
  void door(int id, bool open) {
    const SimObject& o = obj(id);
    if (!o.door) throw std::logic_error("scenario: " + o.name + " has no door");
    cam_.turn_to(o.look_point, 0.4, id);
    const FrameId f = align(frame());
    SimEvent e;
    e.frame = f;
    e.type = open ? "open" : "close";
    e.verb = e.type;
    e.object = id;
    e.actor = "camera_wearer";
    e.narration = std::string("#C C ") + (open ? "opens" : "closes") + " the " + words(o.category);
    add(e, {id});
    cam_.hold(timing_.door_frames + 6, id);
  }

  // Holds the camera until the next narration slot at or after `min_frame` (one event per slot).
  FrameId align(FrameId min_frame) {
    const int P = timing_.narration_period;
    FrameId f = std::max<FrameId>(min_frame, last_event_frame_ + 1);
    f = (f + P - 1) / P * P;
    if (f > frame()) cam_.hold(int(f - frame()), last_target());
    last_event_frame_ = f;
    return f;
  }
  int last_target() const { return cam_.samples().empty() ? 0 : cam_.samples().back().target; }

  void add(SimEvent e, const std::vector<int>& ids) {
    script_.events.push_back(e);
    Narration n;
    n.frame = e.frame;
    n.stamp = stamp_of(e.frame, timing_.hz);
    n.text = e.narration;
    n.verb = e.verb;
    for (int id : ids) {
      n.objects.push_back(obj(id).category);
      n.object_ids.push_back(id);
    }
    event_narrations_[e.frame] = n;
    plan("frame " + std::to_string(e.frame) + ": " + e.narration.substr(5) + " (" +
         obj(e.object).name + (e.receptacle ? ", " + obj(e.receptacle).name : std::string()) + ")");
  }

  // Is `id` (at anchor `a`) visible from the camera of frame g? A quarter-resolution render.
  bool sees(int id, const Vector3d& a, FrameId g) {
    if (g < 0 || g >= FrameId(cam_.samples().size())) return false;
    const Intrinsics K = Intrinsics::from_hfov(160, 120, 70.0 * M_PI / 180.0);
    std::vector<Primitive> prims = apt_.structure;
    for (const SimObject& o : apt_.objects) {
      if (o.id == held_) continue;
      append_object_primitives(o, o.id == id ? a : anchor_of(o.id), 0.0, prims);
    }
    const Render r = render_primitives(prims, K, cam_.samples()[std::size_t(g)].pose);
    return cv::countNonZero(r.instance == id) > 0;
  }

  void narrate() {
    const int P = timing_.narration_period;
    const auto& cam = script_.camera;
    for (FrameId f = 0; f < FrameId(cam.size()); f += P) {
      const auto it = event_narrations_.find(f);
      if (it != event_narrations_.end()) {
        script_.narrations.push_back(it->second);
        continue;
      }
      // Filler: what the camera wearer does during the slot.
      const FrameId end = std::min<FrameId>(FrameId(cam.size()), f + P);
      std::map<Activity, int> count;
      std::map<int, int> targets;
      for (FrameId g = f; g < end; ++g) {
        ++count[cam[g].activity];
        if (cam[g].target) ++targets[cam[g].target];
      }
      const Activity main = std::max_element(count.begin(), count.end(), [](auto& a, auto& b) {
                              return a.second < b.second;
                            })->first;
      const int room = cam[end - 1].room >= 0 ? cam[end - 1].room : cam[f].room;
      const std::string room_name = room >= 0 ? apt_.rooms[room].name : "apartment";
      Narration n;
      n.frame = f;
      n.stamp = stamp_of(f, timing_.hz);
      if (main == Activity::kWalk) {
        n.verb = "walk";
        n.text = cam[f].room != cam[end - 1].room ? "#C C walks into the " + room_name
                                                  : "#C C walks in the " + room_name;
      } else if (main == Activity::kLookAround) {
        n.verb = "look";
        n.text = "#C C looks around the " + room_name;
      } else if (!targets.empty()) {
        const int t = std::max_element(targets.begin(), targets.end(), [](auto& a, auto& b) {
                        return a.second < b.second;
                      })->first;
        n.verb = "look";
        n.text = "#C C looks at the " + words(obj(t).category);
        n.objects = {obj(t).category};
        n.object_ids = {t};
      } else {
        n.verb = "look";
        n.text = "#C C turns around in the " + room_name;
      }
      script_.narrations.push_back(n);
    }
  }

  const Apartment& apt_;
  NavGrid nav_;
  CameraPath cam_;
  Rng rng_;
  ScriptTiming timing_;
  Script script_;
  std::map<int, Vector3d> anchor_;
  std::map<int, int> receptacle_;
  int held_ = 0;
  FrameId last_event_frame_ = -1;
  std::map<FrameId, Narration> event_narrations_;
};

// ---------------------------------------------------------------------------------------------
// Helpers shared by the scripts

int require(int id, const std::string& what) {
  if (id == 0) throw std::runtime_error("scenario: the apartment has no " + what);
  return id;
}

// The receptacle one would use first in a room: counter, coffee table, nightstand, desk.
int main_receptacle(const Builder& b, int room) {
  switch (b.apt().rooms[room].type) {
    case RoomType::kKitchen:
      return b.first_of(room, "counter");
    case RoomType::kLivingRoom:
      return b.first_of(room, "table");
    case RoomType::kBedroom: {
      const int n = b.first_of(room, "nightstand");
      return n ? n : b.first_of(room, "cabinet");
    }
    case RoomType::kOffice:
      return b.first_of(room, "desk");
  }
  return 0;
}

// ---------------------------------------------------------------------------------------------
// The scripts

void static_walkthrough(Builder& b) {
  const int kitchen = b.apt().room_of_type(RoomType::kKitchen);
  const std::vector<int> loop = b.loop_from(kitchen);
  const int counter = require(b.first_of(kitchen, "counter"), "counter");
  // The bookshelf holding the most objects (the books) is looked at in its room's turn.
  int shelf = 0;
  std::size_t most = 0;
  for (const SimObject& o : b.apt().objects) {
    if (o.category == "shelf" && b.resting_on(o.id).size() > most) {
      most = b.resting_on(o.id).size();
      shelf = o.id;
    }
  }
  b.start_in(kitchen, counter);
  b.look_around(4.0);
  b.visit(counter, 1.5);
  for (std::size_t i = 1; i < loop.size(); ++i) {
    const int room = loop[i];
    b.visit(require(main_receptacle(b, room), "receptacle in the " + b.apt().rooms[room].name),
            1.0);
    if (shelf && b.obj(shelf).room == room) b.visit(shelf, 1.2);
  }
  b.visit(counter, 1.5);  // back where we started: a revisit
}

void move_one_object(Builder& b) {
  const int kitchen = b.apt().room_of_type(RoomType::kKitchen);
  const int counter = require(b.first_of(kitchen, "counter"), "counter");
  std::vector<int> on_counter;
  for (int id : b.resting_on(counter)) {
    if (b.on_top(id)) on_counter.push_back(id);
  }
  // The mug if there is one on the counter, else any object there.
  int x = 0;
  for (int id : on_counter) {
    if (b.obj(id).category == "mug") x = id;
  }
  if (!x && !on_counter.empty()) x = on_counter[b.rng().index(on_counter)];
  require(x, "object on the counter");
  // Target: the main receptacle of the next room on the loop.
  const std::vector<int> loop = b.loop_from(kitchen);
  int target = 0;
  for (int k : {1, 3, 2}) {
    const int r = main_receptacle(b, loop[k]);
    if (r && b.find_spot(x, r, std::nullopt)) {
      target = r;
      break;
    }
  }
  require(target, "free receptacle for the move");
  b.start_in(kitchen, counter);
  b.look_around(2.5);
  b.visit(counter, 1.5);
  b.look_at_object(x, 0.6);
  b.hold(0.5, x);
  b.pick(x);
  b.visit(target, 0.3);
  b.place(x, target);
  b.hold(1.0, target);
  b.visit(counter, 2.0);  // the place is empty now
  b.visit(target, 2.0);   // and the object is here
}

void swap_same_category(Builder& b) {
  // Two objects of one category on open surfaces of two different receptacles, the pair whose
  // receptacles are closest.
  const Apartment& apt = b.apt();
  int best_a = 0, best_b = 0;
  double best_d = 1e18;
  for (const SimObject& o1 : apt.objects) {
    if (!b.on_top(o1.id)) continue;
    for (const SimObject& o2 : apt.objects) {
      if (o2.id <= o1.id || o2.category != o1.category || !b.on_top(o2.id)) continue;
      const int r1 = b.receptacle_of(o1.id), r2 = b.receptacle_of(o2.id);
      if (r1 == r2 || !b.find_spot(o1.id, r2, std::nullopt) ||
          !b.find_spot(o2.id, r1, std::nullopt, o1.id)) {
        continue;
      }
      // Short walks: receptacles in one room first; mugs make the classic case.
      const double d = (b.obj(r1).look_point - b.obj(r2).look_point).norm() +
                       (b.obj(r1).room != b.obj(r2).room ? 3.0 : 0.0) +
                       (o1.category == "mug" ? -0.5 : 0.0);
      if (d < best_d) {
        best_d = d;
        best_a = o1.id;
        best_b = o2.id;
      }
    }
  }
  require(best_a, "pair of same-category objects on two receptacles");
  const int ra = b.receptacle_of(best_a), rb = b.receptacle_of(best_b);
  const Vector3d anchor_a = b.anchor_of(best_a);
  // See both where they are, then: the first to the second's receptacle, the second to where
  // the first was; look at both results.
  b.start_in(b.obj(rb).room, rb);
  b.visit(rb, 1.5);
  b.visit(ra, 1.5);
  b.look_at_object(best_a, 0.5);
  b.pick(best_a);
  b.visit(rb, 0.3);
  b.place(best_a, rb);
  b.look_at_object(best_b, 0.5);
  b.pick(best_b);
  b.visit(ra, 0.3);
  b.place(best_b, ra, anchor_a);
  b.hold(1.5, ra);
  b.visit(rb, 2.0);
}

void fridge_open_take_close(Builder& b) {
  const int kitchen = b.apt().room_of_type(RoomType::kKitchen);
  const int fridge = require(b.first_of(kitchen, "fridge"), "fridge");
  const int microwave = require(b.first_of(kitchen, "microwave"), "microwave");
  const int counter = require(b.first_of(kitchen, "counter"), "counter");
  // The food to take: in the fridge, fits the microwave; the one nearest the door, mid height.
  int food = 0;
  double best = 1e18;
  for (int id : b.resting_on(fridge)) {
    if (!b.find_spot(id, microwave, std::nullopt)) continue;
    const Vector3d a = b.anchor_of(id);
    const Vector2d front = b.obj(fridge).front;
    const double score = std::abs(a.z() - 0.9) - 0.5 * a.head<2>().dot(front);
    if (score < best) {
      best = score;
      food = id;
    }
  }
  require(food, "food in the fridge that fits the microwave");
  b.start_in(kitchen, counter);
  b.visit(counter, 1.5);
  b.visit(fridge, 0.8);
  b.open(fridge);
  b.look_at_object(food, 0.6);
  b.hold(0.6, food);
  b.pick(food);
  b.close(fridge);
  b.visit(microwave, 0.3);
  b.open(microwave);
  b.place(food, microwave);
  b.close(microwave);
  b.visit(require(b.first_of(kitchen, "table"), "dining table"), 1.5);
  b.visit(fridge, 1.5);
}

void moved_while_away(Builder& b) {
  // An object on an open surface in the living room or the office, moved to another piece of
  // furniture of the same room while the camera is in the next room.
  for (RoomType t :
       {RoomType::kLivingRoom, RoomType::kOffice, RoomType::kBedroom, RoomType::kKitchen}) {
    const int room = b.apt().room_of_type(t);
    const int a = main_receptacle(b, room);
    if (!a) continue;
    std::vector<int> xs;
    for (int id : b.resting_on(a)) {
      if (b.on_top(id)) xs.push_back(id);
    }
    if (xs.empty()) continue;
    const int x = xs[b.rng().index(xs)];
    std::vector<int> targets = b.furniture_in(room, true);
    int target = 0;
    for (int r : targets) {
      if (r != a && b.obj(r).kind == ObjectKind::kReceptacle && b.find_spot(x, r, std::nullopt)) {
        target = r;
        break;
      }
    }
    if (!target) continue;
    const std::vector<int> loop = b.loop_from(room);
    const int away = loop[1];
    const int away_main = require(main_receptacle(b, away), "receptacle in the next room");
    b.start_in(room, a);
    b.visit(a, 1.5);
    b.visit(target, 1.5);
    b.visit(away_main, 0.0);
    const FrameId lo = b.frame();
    b.hold(3.0, away_main);
    const FrameId hi = b.frame();
    b.move_by_other_during(x, target, lo, hi);
    b.visit(a, 2.0);       // it is gone
    b.visit(target, 2.0);  // it is here
    return;
  }
  throw std::runtime_error("scenario: no object to move while away");
}

void long_revisit_noisy_pose(Builder& b) {
  const int kitchen = b.apt().room_of_type(RoomType::kKitchen);
  const std::vector<int> loop = b.loop_from(kitchen);
  const int counter = require(b.first_of(kitchen, "counter"), "counter");
  const int r1 = require(main_receptacle(b, loop[1]), "receptacle");
  const int r3 = require(main_receptacle(b, loop[3]), "receptacle");
  // Something from the kitchen (the counter first) is carried two rooms on and left on the
  // main receptacle there (or other furniture of that room with room for it).
  std::vector<int> targets = b.furniture_in(loop[2], true);
  const int main2 = main_receptacle(b, loop[2]);
  std::stable_partition(targets.begin(), targets.end(), [&](int r) { return r == main2; });
  int x = 0, r2 = 0;
  for (int target : targets) {
    for (int from : {counter, b.first_of(kitchen, "table")}) {
      for (int id : from ? b.resting_on(from) : std::vector<int>{}) {
        if (!x && b.on_top(id) && b.find_spot(id, target, std::nullopt)) {
          x = id;
          r2 = target;
        }
      }
    }
  }
  require(x, "object in the kitchen to carry");
  b.start_in(kitchen, counter);
  b.look_around(3.0);
  b.visit(b.receptacle_of(x), 1.0);
  b.look_at_object(x, 0.4);
  b.pick(x);
  b.visit(r1, 1.0);
  b.visit(r2, 0.3);
  b.place(x, r2);
  b.visit(r3, 1.0);
  // On round the loop (the four rooms form a cycle): the kitchen and the next room again,
  // where a drifting pose estimate has to close the loop.
  b.visit(counter, 0.8);
  b.look_around(2.0);
  b.visit(r1, 1.0);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
const std::vector<ScenarioInfo>& scenarios() {
  static const std::vector<ScenarioInfo> list = {
      {"static_walkthrough", 11, "none",
       "a walk through all four rooms, looking around the kitchen, at the main furniture of each "
       "room and at the bookshelf, back to the kitchen counter; nothing moves"},
      {"move_one_object", 12, "none",
       "the camera wearer picks the mug (or another object) from the kitchen counter, carries it "
       "to the next room, places it there, then looks at the counter and the new place again"},
      {"swap_same_category", 13, "none",
       "two objects of one category (usually two mugs) on two receptacles change places"},
      {"fridge_open_take_close", 14, "none",
       "open the fridge, take a food item, close it, put the item in the microwave (open, place, "
       "close), look at the table and the fridge again"},
      {"moved_while_away", 15, "none",
       "an object is seen on a table, the camera goes to the next room, another person moves it to "
       "other furniture of the first room (not narrated), the camera comes back"},
      {"long_revisit_noisy_pose", 16, "realistic",
       "a loop through all four rooms and round again to the kitchen and the next room, with pose "
       "drift (the realistic noise preset by default); an object from the kitchen counter is "
       "carried two rooms on and left there"},
  };
  return list;
}

const ScenarioInfo* find_scenario(std::string_view name) {
  for (const ScenarioInfo& s : scenarios()) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

Script build_script(const Apartment& apt, const std::string& scenario, std::uint64_t seed,
                    const ScriptTiming& timing) {
  if (!find_scenario(scenario)) throw std::invalid_argument("unknown scenario '" + scenario + "'");
  Builder b(apt, scenario, seed, timing);
  if (scenario == "static_walkthrough") {
    static_walkthrough(b);
  } else if (scenario == "move_one_object") {
    move_one_object(b);
  } else if (scenario == "swap_same_category") {
    swap_same_category(b);
  } else if (scenario == "fridge_open_take_close") {
    fridge_open_take_close(b);
  } else if (scenario == "moved_while_away") {
    moved_while_away(b);
  } else {
    long_revisit_noisy_pose(b);
  }
  return b.finish();
}

// ---------------------------------------------------------------------------------------------
World::World(const Apartment& apt, const Script& script)
    : apt_(apt), script_(script), by_object_(apt.objects.size() + 1) {
  for (const SimEvent& e : script_.events) {
    if (e.object > 0 && e.object < int(by_object_.size())) by_object_[e.object].push_back(&e);
  }
}

ObjectPlacement World::at(int id, FrameId frame) const {
  const SimObject& o = apt_.object(id);
  const ScriptTiming& tm = script_.timing;
  const FrameId last = std::max<FrameId>(0, script_.frames() - 1);
  const FrameId f = std::clamp<FrameId>(frame, 0, last);
  auto hand = [&](FrameId g) {
    return hand_anchor(o, script_.camera.at(std::size_t(std::clamp<FrameId>(g, 0, last))).pose, tm);
  };
  ObjectPlacement p;
  p.anchor = o.anchor;
  p.receptacle = o.receptacle;
  if (o.kind == ObjectKind::kArticulated) p.state = ObjectState::kClose;
  for (const SimEvent* e : by_object_[id]) {
    if (e->type == "pick") {
      if (f < e->frame) break;
      const Vector3d rest = p.anchor;
      const double s = smoothstep(double(f - e->frame + 1) / tm.transit_frames);
      p.anchor = rest + (hand(f) - rest) * s;
      p.state = ObjectState::kInHand;
      p.resting = false;
      p.receptacle = 0;
    } else if (e->type == "place") {
      if (f < e->frame - tm.transit_frames) break;
      if (f < e->frame) {
        const double s =
            smoothstep(double(f - (e->frame - tm.transit_frames) + 1) / (tm.transit_frames + 1));
        p.anchor = hand(f) + (e->anchor - hand(f)) * s;
      } else {
        p.anchor = e->anchor;
        p.state = ObjectState::kNormal;
        p.resting = true;
        p.receptacle = e->receptacle;
      }
    } else if (e->type == "move_by_other") {
      if (f < e->frame) break;
      p.anchor = e->anchor;
      p.receptacle = e->receptacle;
      p.resting = true;
    } else if (e->type == "open" || e->type == "close") {
      if (f < e->frame) break;
      const double target = e->type == "open" && o.door ? o.door->max_angle : 0.0;
      const double s = smoothstep(double(f - e->frame + 1) / tm.door_frames);
      p.door_angle = p.door_angle + (target - p.door_angle) * s;
      p.state = e->type == "open" ? ObjectState::kOpen : ObjectState::kClose;
    }
  }
  return p;
}

void World::primitives(FrameId frame, std::vector<Primitive>& out) const {
  out = apt_.structure;
  for (const SimObject& o : apt_.objects) {
    const ObjectPlacement p = at(o.id, frame);
    append_object_primitives(o, p.anchor, p.door_angle, out);
  }
}

Aabb World::box(int id, FrameId frame) const {
  const ObjectPlacement p = at(id, frame);
  return object_box(apt_.object(id), p.anchor, p.door_angle);
}

}  // namespace pom::sim
