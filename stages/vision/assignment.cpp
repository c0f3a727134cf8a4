#include "assignment.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

namespace sgflow::vision {

namespace {

// Square or wide problem (n <= m): potentials u (rows), v (columns), shortest augmenting paths.
std::vector<int> solve_wide(const std::vector<double>& a, int n, int m) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(static_cast<std::size_t>(n) + 1, 0.0), v(static_cast<std::size_t>(m) + 1, 0.0);
  std::vector<int> p(static_cast<std::size_t>(m) + 1, 0), way(static_cast<std::size_t>(m) + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(static_cast<std::size_t>(m) + 1, inf);
    std::vector<char> used(static_cast<std::size_t>(m) + 1, 0);
    do {
      used[static_cast<std::size_t>(j0)] = 1;
      const int i0 = p[static_cast<std::size_t>(j0)];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[static_cast<std::size_t>(j)]) continue;
        const double cur = a[static_cast<std::size_t>(i0 - 1) * static_cast<std::size_t>(m) + static_cast<std::size_t>(j - 1)] -
                           u[static_cast<std::size_t>(i0)] - v[static_cast<std::size_t>(j)];
        if (cur < minv[static_cast<std::size_t>(j)]) {
          minv[static_cast<std::size_t>(j)] = cur;
          way[static_cast<std::size_t>(j)] = j0;
        }
        if (minv[static_cast<std::size_t>(j)] < delta) {
          delta = minv[static_cast<std::size_t>(j)];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[static_cast<std::size_t>(j)]) {
          u[static_cast<std::size_t>(p[static_cast<std::size_t>(j)])] += delta;
          v[static_cast<std::size_t>(j)] -= delta;
        } else {
          minv[static_cast<std::size_t>(j)] -= delta;
        }
      }
      j0 = j1;
    } while (p[static_cast<std::size_t>(j0)] != 0);
    do {
      const int j1 = way[static_cast<std::size_t>(j0)];
      p[static_cast<std::size_t>(j0)] = p[static_cast<std::size_t>(j1)];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> row_to_col(static_cast<std::size_t>(n), -1);
  for (int j = 1; j <= m; ++j) {
    if (p[static_cast<std::size_t>(j)] != 0) row_to_col[static_cast<std::size_t>(p[static_cast<std::size_t>(j)] - 1)] = j - 1;
  }
  return row_to_col;
}

}  // namespace

std::vector<int> min_cost_assignment(const std::vector<double>& cost, int rows, int cols) {
  if (rows < 0 || cols < 0 || cost.size() != static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols)) {
    throw std::invalid_argument("min_cost_assignment: cost has " + std::to_string(cost.size()) + " entries, not " +
                                std::to_string(rows) + " x " + std::to_string(cols));
  }
  if (rows == 0 || cols == 0) return std::vector<int>(static_cast<std::size_t>(rows), -1);
  if (rows <= cols) return solve_wide(cost, rows, cols);
  std::vector<double> t(cost.size());
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      t[static_cast<std::size_t>(j) * static_cast<std::size_t>(rows) + static_cast<std::size_t>(i)] =
          cost[static_cast<std::size_t>(i) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(j)];
    }
  }
  const std::vector<int> col_to_row = solve_wide(t, cols, rows);
  std::vector<int> out(static_cast<std::size_t>(rows), -1);
  for (int j = 0; j < cols; ++j) {
    if (col_to_row[static_cast<std::size_t>(j)] >= 0) out[static_cast<std::size_t>(col_to_row[static_cast<std::size_t>(j)])] = j;
  }
  return out;
}

std::vector<int> max_benefit_matching(const std::vector<double>& benefit, int rows, int cols, double threshold) {
  // Pairs at or below the threshold cost as much as leaving both ends unmatched (0), so they never
  // displace a better pair; they are dropped afterwards.
  std::vector<double> cost(benefit.size());
  for (std::size_t k = 0; k < benefit.size(); ++k) cost[k] = benefit[k] > threshold ? -benefit[k] : 0.0;
  std::vector<int> out = min_cost_assignment(cost, rows, cols);
  for (int i = 0; i < rows; ++i) {
    const int j = out[static_cast<std::size_t>(i)];
    if (j >= 0 && !(benefit[static_cast<std::size_t>(i) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(j)] > threshold)) {
      out[static_cast<std::size_t>(i)] = -1;
    }
  }
  return out;
}

}  // namespace sgflow::vision
