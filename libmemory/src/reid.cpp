#include "pom/memory/reid.hpp"

#include <algorithm>

#include "pom/memory/matching.hpp"
#include "pom/memory/spatial.hpp"

namespace pom {

std::optional<double> static_edge_weight(const Aabb& obs_box, const std::string& obs_category,
                                         const Aabb& mem_box, const std::string& mem_category,
                                         const StaticReidConfig& config) {
  const double i = iou(obs_box, mem_box);
  const bool same = obs_category == mem_category;
  const double s = same ? max_ios(obs_box, mem_box) : 0.0;
  if (!(i > config.iou_gate || (same && s > config.ios_gate))) return std::nullopt;
  return std::max(0.0, i - config.iou_gate) + (same ? std::max(0.0, s - config.ios_gate) : 0.0);
}

std::optional<double> dynamic_edge_weight(const Observation& obs, const ObjectEntry& mem,
                                          const DynamicReidConfig& config) {
  if (config.require_known_category && !mem.category_votes.count(obs.category)) {
    return std::nullopt;
  }
  const double vs = vol_sim(obs.box, mem.box);
  if (!(vs >= config.volsim_gate)) return std::nullopt;
  const double visual =
      visual_similarity(obs.obj_feat, obs.dino_feat, mem.obj_feat, mem.dino_feat, config.visual);
  if (!(visual >= config.visual_gate)) return std::nullopt;
  return visual + vs;
}

namespace {

template <typename WeightFn>
std::vector<ReidMatch> match(const std::vector<int>& pending,
                             const std::vector<const ObjectEntry*>& candidates, WeightFn weight) {
  std::vector<MatchEdge> edges;
  for (int l = 0; l < int(pending.size()); ++l) {
    for (int r = 0; r < int(candidates.size()); ++r) {
      if (const auto w = weight(pending[l], *candidates[r])) edges.push_back({l, r, *w});
    }
  }
  std::vector<ReidMatch> out;
  for (const auto& [l, r] :
       max_cardinality_matching(int(pending.size()), int(candidates.size()), edges)) {
    double w = 0;
    for (const MatchEdge& e : edges) {
      if (e.left == l && e.right == r) w = std::max(w, e.weight);
    }
    out.push_back({pending[l], candidates[r]->id, w});
  }
  std::sort(out.begin(), out.end(),
            [](const ReidMatch& a, const ReidMatch& b) { return a.observation < b.observation; });
  return out;
}

}  // namespace

std::vector<ReidMatch> static_reid(const std::vector<Observation>& observations,
                                   const std::vector<int>& pending,
                                   const std::vector<const ObjectEntry*>& candidates,
                                   const StaticReidConfig& config) {
  return match(pending, candidates, [&](int o, const ObjectEntry& m) {
    return static_edge_weight(observations[o].box, observations[o].category, m.box, m.category,
                              config);
  });
}

std::vector<ReidMatch> dynamic_reid(const std::vector<Observation>& observations,
                                    const std::vector<int>& pending,
                                    const std::vector<const ObjectEntry*>& candidates,
                                    const DynamicReidConfig& config) {
  return match(pending, candidates, [&](int o, const ObjectEntry& m) {
    return dynamic_edge_weight(observations[o], m, config);
  });
}

}  // namespace pom
