#include "pom/memory/matching.hpp"

#include <algorithm>
#include <limits>
#include <numeric>

namespace pom {
namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// Minimum-cost assignment of every row to a distinct column (rows <= cols), the Hungarian
// method with potentials, O(rows² · cols). cost is row-major rows x cols. Returns the column of
// each row.
std::vector<int> hungarian(int rows, int cols, const std::vector<double>& cost) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(rows + 1, 0.0), v(cols + 1, 0.0);
  std::vector<int> p(cols + 1, 0), way(cols + 1, 0);
  for (int i = 1; i <= rows; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(cols + 1, inf);
    std::vector<char> used(cols + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= cols; ++j) {
        if (used[j]) continue;
        const double cur = cost[(i0 - 1) * cols + (j - 1)] - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= cols; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> col_of_row(rows, -1);
  for (int j = 1; j <= cols; ++j) {
    if (p[j] != 0) col_of_row[p[j] - 1] = j - 1;
  }
  return col_of_row;
}

}  // namespace

std::vector<std::pair<int, int>> max_cardinality_matching(int n_left, int n_right,
                                                          const std::vector<MatchEdge>& edges) {
  std::vector<std::pair<int, int>> result;
  if (edges.empty()) return result;
  // Components over left nodes [0, n_left) and right nodes [n_left, n_left + n_right).
  UnionFind uf(n_left + n_right);
  for (const MatchEdge& e : edges) uf.unite(e.left, n_left + e.right);
  std::vector<std::vector<int>> component_edges(n_left + n_right);
  for (int k = 0; k < int(edges.size()); ++k) component_edges[uf.find(edges[k].left)].push_back(k);

  for (const auto& ce : component_edges) {
    if (ce.empty()) continue;
    std::vector<int> lefts, rights;
    for (int k : ce) {
      lefts.push_back(edges[k].left);
      rights.push_back(edges[k].right);
    }
    std::sort(lefts.begin(), lefts.end());
    lefts.erase(std::unique(lefts.begin(), lefts.end()), lefts.end());
    std::sort(rights.begin(), rights.end());
    rights.erase(std::unique(rights.begin(), rights.end()), rights.end());
    if (ce.size() == 1) {  // the common case: one candidate
      result.emplace_back(edges[ce[0]].left, edges[ce[0]].right);
      continue;
    }
    // Every edge is worth `big` more than any set of weights, so the minimum cost assignment
    // first maximises the number of edges used, then their total weight.
    double total = 0.0;
    for (int k : ce) total += std::abs(edges[k].weight);
    const double big = 1.0 + 2.0 * total;
    const bool transpose = lefts.size() > rights.size();
    const int rows = int(transpose ? rights.size() : lefts.size());
    const int cols = int(transpose ? lefts.size() : rights.size());
    std::vector<double> cost(std::size_t(rows) * cols, 0.0);
    auto index_in = [](const std::vector<int>& v, int x) {
      return int(std::lower_bound(v.begin(), v.end(), x) - v.begin());
    };
    std::vector<char> is_edge(cost.size(), 0);
    for (int k : ce) {
      const int li = index_in(lefts, edges[k].left), ri = index_in(rights, edges[k].right);
      const int r = transpose ? ri : li, c = transpose ? li : ri;
      const double w = -(big + edges[k].weight);
      const std::size_t at = std::size_t(r) * cols + c;
      if (!is_edge[at] || w < cost[at]) cost[at] = w;  // parallel edges: keep the heaviest
      is_edge[at] = 1;
    }
    const std::vector<int> assignment = hungarian(rows, cols, cost);
    for (int r = 0; r < rows; ++r) {
      const int c = assignment[r];
      if (c < 0 || !is_edge[std::size_t(r) * cols + c]) continue;
      const int li = transpose ? c : r, ri = transpose ? r : c;
      result.emplace_back(lefts[li], rights[ri]);
    }
  }
  std::sort(result.begin(), result.end());
  return result;
}

std::vector<std::pair<int, int>> greedy_matching(int n_left, int n_right,
                                                 const std::vector<MatchEdge>& edges) {
  std::vector<int> order(edges.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    if (edges[a].weight != edges[b].weight) return edges[a].weight > edges[b].weight;
    if (edges[a].left != edges[b].left) return edges[a].left < edges[b].left;
    return edges[a].right < edges[b].right;
  });
  std::vector<char> left_used(n_left, 0), right_used(n_right, 0);
  std::vector<std::pair<int, int>> result;
  for (int k : order) {
    const MatchEdge& e = edges[k];
    if (left_used[e.left] || right_used[e.right]) continue;
    left_used[e.left] = right_used[e.right] = 1;
    result.emplace_back(e.left, e.right);
  }
  std::sort(result.begin(), result.end());
  return result;
}

}  // namespace pom
