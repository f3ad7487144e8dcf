#pragma once
// Bipartite matching for re-ID (Algorithms 2 and 3 as in the authors' implementation;
// docs/algorithms.md, C.4): among the matchings with the most pairs, the one with the highest
// total weight (networkx max_weight_matching(maxcardinality=True) on a bipartite graph). Exact,
// by the Hungarian method on each connected component.

#include <utility>
#include <vector>

namespace pom {

struct MatchEdge {
  int left = 0;
  int right = 0;
  double weight = 0.0;  //!< > 0
};

//! Returns (left, right) pairs sorted by left. Exact maximum-cardinality maximum-weight matching.
//! Deterministic: for equal input the output is equal; among equally good matchings the
//! Hungarian method's order (lefts by index, rights by index) decides.
std::vector<std::pair<int, int>> max_cardinality_matching(int n_left, int n_right,
                                                          const std::vector<MatchEdge>& edges);

//! Greedy matching by descending weight (ties: smaller left, then smaller right). Only for
//! comparison: it neither maximises cardinality nor weight.
std::vector<std::pair<int, int>> greedy_matching(int n_left, int n_right,
                                                 const std::vector<MatchEdge>& edges);

}  // namespace pom
