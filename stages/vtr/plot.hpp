// A top-down PNG of a teach and its repeats: plants found (green), the teach path (blue), each repeat's
// true path (red shades), the grounded targets (circles), with a 1 m scale bar.
#pragma once

#include "repeat.hpp"

#include <string>
#include <vector>

namespace sgflow::vtr {

/// Writes the plot; returns "" or the reason it could not be written.
std::string plot_runs(const std::string& path, const Map& map, const std::vector<RepeatRun>& runs, const std::vector<int>& targets);

}  // namespace sgflow::vtr
