// What every family's evaluation command shares (header only, no dependency on any family): where the
// project's files are, and the small statistics the tables print.
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

namespace sgflow::evaluation {

/// A file of the project: relative to the working directory when it exists there, else to the source
/// tree the command was built from.
inline std::string project_file(const std::string& relative) {
  std::error_code ec;
  if (std::filesystem::exists(relative, ec)) return relative;
  return (std::filesystem::path(SGFLOW_SOURCE_DIR) / relative).lexically_normal().string();
}

inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// Mean and sample standard deviation (0 for fewer than two values): what every "mean ± sd over seeds"
/// column prints.
struct Spread {
  double mean = 0, sd = 0;
};
inline Spread spread(const std::vector<double>& v) {
  Spread s;
  if (v.empty()) return s;
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  return s;
}

}  // namespace sgflow::evaluation
