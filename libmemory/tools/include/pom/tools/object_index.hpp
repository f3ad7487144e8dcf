#pragma once
// A flat view of the memory for the retrieval tools: the objects they may name in id order, with
// categories and feature models as small integers and box centres side by side. Made once per
// change of the memory (ToolSources::generation), not once per call: at 10,000 objects a pass
// over the memory's map costs more than the scoring itself.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "pom/memory/memory.hpp"

namespace pom::tools {

struct ObjectIndex {
  static constexpr std::int32_t kNone = -1;

  std::vector<const ObjectEntry*> entries;  //!< listed objects, ascending id
  std::vector<std::int32_t> category;       //!< per entry: index into `categories`
  std::vector<Eigen::Vector3d> centre;      //!< per entry: the box centre
  std::vector<bool> present;                //!< per entry: not absent
  std::vector<std::int32_t> obj_model;      //!< per entry: index into `models`, kNone if empty
  std::vector<std::int32_t> ctx_model;
  //! Per entry, the categories of its related objects other than its own: related_category[
  //! related_begin[i] .. related_begin[i + 1]).
  std::vector<std::uint32_t> related_begin;
  std::vector<std::int32_t> related_category;

  std::vector<std::string> categories;  //!< of listed objects and of the objects they relate to
  std::vector<bool> category_listed;    //!< per category: some listed object has it
  std::vector<std::string> models;      //!< feature model names

  //! The entry index of `id`, kNone when it is not listed.
  std::int32_t slot(ObjectId id) const;
  //! The index of model `name` in `models`, kNone when no entry has it.
  std::int32_t model_index(const std::string& name) const;

  static std::shared_ptr<const ObjectIndex> build(const Memory& memory, bool include_tentative);

 private:
  std::vector<std::int32_t> dense_slot_;  // by id when ids are dense (the owner counts them up)
  std::unordered_map<ObjectId, std::int32_t> sparse_slot_;
  std::unordered_map<std::string, std::int32_t> model_of_;
};

//! Nearest of a set of points (3D distance) to a query point within a radius, from a grid over
//! x, y whose cell holds about one point: a query visits the rings of cells around it until no
//! nearer point can lie farther out. Exact, like a scan of all points.
class NearestGrid {
 public:
  NearestGrid(std::vector<Eigen::Vector3d> points, double radius);
  //! The squared distance to the nearest point within the radius, or +inf.
  double nearest_squared(const Eigen::Vector3d& p) const;

 private:
  std::vector<Eigen::Vector3d> points_;  // sorted by cell
  std::vector<std::uint32_t> cell_begin_;
  double radius_ = 0, cell_ = 1, x0_ = 0, y0_ = 0;
  std::int64_t nx_ = 0, ny_ = 0;
};

}  // namespace pom::tools
