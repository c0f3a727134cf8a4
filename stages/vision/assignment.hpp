// Minimum-cost assignment (the Hungarian method, in its shortest-augmenting-path form): O(n^2 m) for an
// n x m cost matrix. Used by the tracker's data association and by the MOT metrics' matchings.
#pragma once

#include <vector>

namespace sgflow::vision {

/// Rows are assigned to distinct columns minimising the total cost; every row gets a column when
/// rows <= cols, otherwise every column gets a row. `cost` is row-major (rows x cols), finite values.
/// Returns the column of each row, or -1 for rows left out.
std::vector<int> min_cost_assignment(const std::vector<double>& cost, int rows, int cols);

/// The same for a benefit to maximise, keeping only pairs with benefit > threshold (pairs at or below it
/// are never matched; they do not displace better pairs). Returns the column of each row, or -1.
std::vector<int> max_benefit_matching(const std::vector<double>& benefit, int rows, int cols, double threshold);

}  // namespace sgflow::vision
