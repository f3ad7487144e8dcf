#pragma once
// Object re-identification (Appendix C; Algorithms 2 and 3 as in the authors' implementation,
// docs/algorithms.md, C.4).

#include <optional>
#include <vector>

#include "pom/memory/object_entry.hpp"
#include "pom/memory/observation.hpp"
#include "pom/memory/visual.hpp"

namespace pom {

struct StaticReidConfig {
  double iou_gate = 0.2;  //!< Alg. 2 (the authors' implementation): IoU > 0.2, or
  double ios_gate = 0.2;  //!< MaxIoS > 0.2 with the same category
  //! Ours: swap veto. A static match whose visual score is below the dynamic gate is undone
  //! when another object known in that category, of a similar size (VolSim gate), scores at
  //! least the dynamic gate and `swap_margin` more: the object here is that other one (two
  //! same-category objects exchanged places). The object that was here is marked moved, and the
  //! observation goes to dynamic re-ID with the other object among the candidates.
  bool swap_veto = true;
  double swap_margin = 0.2;
  //! Only objects seen this often have features stable enough to veto with.
  int swap_min_observations = 3;
};

struct DynamicReidConfig {
  //! Alg. 3: Visual >= 0.45 (non-strict, as in the authors' implementation).
  double visual_gate = 0.45;
  double volsim_gate = 0.7;  //!< Alg. 3: VolSim >= 0.7
  //! Ours (not in Alg. 3): the observation's category must be one the object was detected as
  //! at least once (its category votes), so a moved mug cannot become a book of the same size.
  //! The built-in features make this matter: objects of different categories and similar colour
  //! can pass the visual gate (docs/algorithms.md, C.1).
  bool require_known_category = true;
  VisualConfig visual;  //!< C.1 weights
};

//! Algorithm 2 edge: max(0, IoU − g) + [same category] · max(0, MaxIoS − g), or nullopt when
//! the gate (IoU > g_iou, or MaxIoS > g_ios with the same category) fails.
std::optional<double> static_edge_weight(const Aabb& obs_box, const std::string& obs_category,
                                         const Aabb& mem_box, const std::string& mem_category,
                                         const StaticReidConfig& config = {});

//! Algorithm 3 edge: Visual + VolSim when Visual >= 0.45 and VolSim >= 0.7 (and the category
//! is known to the object, when required), else nullopt.
std::optional<double> dynamic_edge_weight(const Observation& obs, const ObjectEntry& mem,
                                          const DynamicReidConfig& config = {});

struct ReidMatch {
  int observation = -1;  //!< index into the observation list
  ObjectId object = -1;
  double weight = 0.0;
};

//! Matches the observations listed in `pending` to `candidates` (static objects) with the exact
//! maximum-cardinality maximum-weight matching. Sorted by observation.
std::vector<ReidMatch> static_reid(const std::vector<Observation>& observations,
                                   const std::vector<int>& pending,
                                   const std::vector<const ObjectEntry*>& candidates,
                                   const StaticReidConfig& config = {});

//! The same for the dynamic list D with Algorithm 3's gate and weight.
std::vector<ReidMatch> dynamic_reid(const std::vector<Observation>& observations,
                                    const std::vector<int>& pending,
                                    const std::vector<const ObjectEntry*>& candidates,
                                    const DynamicReidConfig& config = {});

}  // namespace pom
