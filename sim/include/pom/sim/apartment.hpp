#pragma once
// Procedural apartments for the simulator (the HSSD apartments of the paper's Habitat
// experiments, in miniature): four rooms (kitchen, living room, bedroom, office) on a 2 x 2
// grid with walls, floors, a ceiling and a doorway in each inner wall; furniture placed against
// the walls by function (counter, fridge, microwave, dining table and chairs; sofa, coffee
// table, bookshelf, TV stand and TV; bed, nightstand, dresser; desk, monitor, chair,
// bookshelf); and 20-60 small objects of 26 categories placed where they belong (food in the
// fridge, mugs on the counter, books in the shelves), each with its own colour and pattern.
//
// World frame: metres, z up (libmemory's default up axis), the floor at z = 0. Everything is
// a function of the seed.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pom/memory/aabb.hpp"
#include "pom/sim/renderer.hpp"

namespace pom::sim {

enum class RoomType { kKitchen, kLivingRoom, kBedroom, kOffice };
//! "kitchen", "living room", "bedroom", "office" (narration words).
std::string_view to_string(RoomType t);

struct Room {
  RoomType type = RoomType::kKitchen;
  std::string name;
  int grid_x = 0, grid_y = 0;  //!< cell of the 2 x 2 grid
  Eigen::Vector2d min = Eigen::Vector2d::Zero(), max = Eigen::Vector2d::Zero();  //!< interior
  Eigen::Vector2d centre() const { return 0.5 * (min + max); }
  bool contains(const Eigen::Vector2d& p, double margin = 0) const {
    return p.x() > min.x() + margin && p.x() < max.x() - margin && p.y() > min.y() + margin &&
           p.y() < max.y() - margin;
  }
};

struct Doorway {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  //!< on the wall's centre line, floor level
  int wall_axis = 0;   //!< 0: the wall is x = const (crossed along x); 1: y = const
  double width = 1.0;  //!< metres
  int room_a = -1, room_b = -1;
};

enum class ObjectKind { kPickable, kReceptacle, kArticulated, kFixed };
//! "pickable", "receptacle", "articulated", "fixed" (ground_truth.hpp's `kind`).
std::string_view to_string(ObjectKind k);

//! A place where small objects rest.
struct Surface {
  Aabb region;          //!< footprint in x, y; min.z = support height; max.z = highest top allowed
  bool inside = false;  //!< inside the receptacle (fridge shelf, bookshelf compartment)
  std::string tag;  //!< what it is for ("counter", "fridge", "shelf", ...): placement by function
  Eigen::Vector2d front = Eigen::Vector2d::UnitX();  //!< the side one reaches in from
};

//! A door turning about a vertical hinge (fridge, microwave).
struct Door {
  Eigen::Vector2d hinge = Eigen::Vector2d::Zero();   //!< x, y of the hinge axis
  double z0 = 0;                                     //!< bottom of the door
  Eigen::Vector3d size = Eigen::Vector3d::Zero();    //!< width (from the hinge), thickness, height
  Eigen::Vector2d along = Eigen::Vector2d::UnitX();  //!< hinge to free edge, closed
  Eigen::Vector2d outward = Eigen::Vector2d::UnitY();  //!< the door's outside, closed
  double max_angle = 1.65;                             //!< radians when fully open
  Material material;
  Material handle;
  //! +1 when opening turns the door counter-clockwise seen from above (it swings outward).
  double open_sign() const;
};

struct SimObject {
  int id = 0;        //!< GT id = instance id in the renders, objects[id - 1]
  std::string name;  //!< category_k, k counting per category from 1 (the authors' names)
  std::string category;
  ObjectKind kind = ObjectKind::kPickable;
  int room = -1;
  //! Pickable objects: relative to the anchor (bottom centre). The others: world coordinates.
  std::vector<Primitive> parts;
  std::optional<Door> door;
  std::vector<Surface> surfaces;
  //! Furniture: the direction it faces (where one stands to use it) and the point to look at.
  Eigen::Vector2d front = Eigen::Vector2d::UnitX();
  Eigen::Vector3d look_point = Eigen::Vector3d::Zero();
  double width = 0;  //!< furniture: extent across `front`
  //! Pickable: footprint x, y and height. Initial placement: anchor, receptacle id, surface.
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();
  int receptacle = 0;
  int surface = -1;
};

struct Apartment {
  std::uint64_t seed = 0;
  double wall_height = 2.6;
  std::vector<Room> rooms;
  std::vector<Doorway> doorways;
  std::vector<Primitive> structure;  //!< walls, floors, ceiling (instance 0)
  std::vector<Aabb> walls;           //!< wall slabs, for navigation
  std::vector<SimObject> objects;    //!< objects[i].id == i + 1
  Aabb bounds;

  const SimObject& object(int id) const { return objects.at(std::size_t(id - 1)); }
  //! Index of the room whose interior holds p, or -1.
  int room_at(const Eigen::Vector2d& p) const;
  int room_of_type(RoomType t) const;
  //! Ids of the objects whose category is `category` (any kind).
  std::vector<int> of_category(const std::string& category) const;
  //! Every category present, sorted.
  std::vector<std::string> categories() const;
};

//! The geometry of an object at a placement: pickable objects with their anchor (bottom centre)
//! at `anchor`, articulated ones with the door opened by `door_angle` radians.
void append_object_primitives(const SimObject& o, const Eigen::Vector3d& anchor, double door_angle,
                              std::vector<Primitive>& out);
//! The world AABB of the object at that placement (all parts, the door included).
Aabb object_box(const SimObject& o, const Eigen::Vector3d& anchor, double door_angle);

//! The apartment of a seed. Deterministic; never fails (an unlucky layout is re-drawn from a
//! derived seed).
Apartment generate_apartment(std::uint64_t seed);

}  // namespace pom::sim
