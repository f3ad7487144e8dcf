#include "pom/memory/matching.hpp"

#include <gtest/gtest.h>

#include <random>

namespace pom {
namespace {

double total(const std::vector<std::pair<int, int>>& m, const std::vector<MatchEdge>& edges) {
  double t = 0;
  for (const auto& [l, r] : m) {
    for (const auto& e : edges) {
      if (e.left == l && e.right == r) t += e.weight;
    }
  }
  return t;
}

TEST(Matching, MaxCardinalityBeatsGreedyOnACraftedCase) {
  // Greedy takes the heavy edge (0,0) and then nothing else fits; the max-cardinality matching
  // pairs (0,1) and (1,0): two pairs instead of one.
  const std::vector<MatchEdge> edges = {{0, 0, 0.9}, {0, 1, 0.3}, {1, 0, 0.2}};
  const auto greedy = greedy_matching(2, 2, edges);
  const auto exact = max_cardinality_matching(2, 2, edges);
  EXPECT_EQ(greedy.size(), 1u);
  ASSERT_EQ(exact.size(), 2u);
  EXPECT_EQ(exact[0], std::make_pair(0, 1));
  EXPECT_EQ(exact[1], std::make_pair(1, 0));
}

TEST(Matching, AmongMaximumMatchingsTakesTheHeaviest) {
  // Both perfect matchings have two pairs; {(0,0),(1,1)} weighs 1.1, {(0,1),(1,0)} 1.5.
  const std::vector<MatchEdge> edges = {{0, 0, 0.6}, {1, 1, 0.5}, {0, 1, 0.7}, {1, 0, 0.8}};
  const auto m = max_cardinality_matching(2, 2, edges);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_NEAR(total(m, edges), 1.5, 1e-12);
}

TEST(Matching, RectangularAndEmpty) {
  EXPECT_TRUE(max_cardinality_matching(3, 0, {}).empty());
  const std::vector<MatchEdge> edges = {{0, 0, 1}, {1, 0, 2}, {2, 0, 3}};
  const auto m = max_cardinality_matching(3, 1, edges);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0], std::make_pair(2, 0));
}

// Brute force over all matchings, for small random graphs.
void brute(int l, int n_left, int n_right, const std::vector<std::vector<double>>& w,
           std::vector<char>& used, int card, double weight, int& best_card, double& best_w) {
  if (l == n_left) {
    if (card > best_card || (card == best_card && weight > best_w + 1e-12)) {
      best_card = card;
      best_w = weight;
    }
    return;
  }
  brute(l + 1, n_left, n_right, w, used, card, weight, best_card, best_w);
  for (int r = 0; r < n_right; ++r) {
    if (used[r] || w[l][r] <= 0) continue;
    used[r] = 1;
    brute(l + 1, n_left, n_right, w, used, card + 1, weight + w[l][r], best_card, best_w);
    used[r] = 0;
  }
}

TEST(Matching, EqualsBruteForceOnRandomGraphs) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(0, 1);
  for (int trial = 0; trial < 300; ++trial) {
    const int nl = 1 + trial % 6, nr = 1 + (trial / 6) % 6;
    std::vector<std::vector<double>> w(nl, std::vector<double>(nr, 0));
    std::vector<MatchEdge> edges;
    for (int l = 0; l < nl; ++l)
      for (int r = 0; r < nr; ++r)
        if (uni(rng) < 0.4) {
          w[l][r] = 0.01 + uni(rng);
          edges.push_back({l, r, w[l][r]});
        }
    int best_card = 0;
    double best_w = 0;
    std::vector<char> used(nr, 0);
    brute(0, nl, nr, w, used, 0, 0, best_card, best_w);
    const auto m = max_cardinality_matching(nl, nr, edges);
    ASSERT_EQ(int(m.size()), best_card) << "trial " << trial;
    EXPECT_NEAR(total(m, edges), best_w, 1e-9) << "trial " << trial;
    EXPECT_EQ(m, max_cardinality_matching(nl, nr, edges));  // deterministic
  }
}

}  // namespace
}  // namespace pom
