// What every family's evaluation command shares (header only, no dependency on any family): where the
// project's files are, and the small statistics the tables print.
#pragma once

#include <algorithm>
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

}  // namespace sgflow::evaluation
