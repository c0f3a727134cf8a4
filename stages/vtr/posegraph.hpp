// The robot layer's pose graph: planar poses with odometry and loop-closure constraints, optimized by
// Gauss-Newton whose normal equations are solved with SuiteSparse CHOLMOD (supernodal Cholesky). The
// robot drives on the ground, so the SE(3) odometry of a ground robot reduces to SE(2) (x, y, yaw).
#pragma once

#include "farm.hpp"

#include <string>
#include <vector>

namespace sgflow::vtr {

struct Constraint {
  int from = 0, to = 0;
  Pose2 relative;  // pose of `to` in the frame of `from`
  double info_xy = 100, info_theta = 400;
  bool loop_closure = false;
};

struct OptimizeReport {
  int iterations = 0;
  double initial_error = 0, final_error = 0;  // sum of squared weighted residuals
  double solve_ms = 0;
  bool ok = true;
  std::string error;
};

/// Optimizes `poses` in place (the first is held fixed).
OptimizeReport optimize(std::vector<Pose2>& poses, const std::vector<Constraint>& constraints, int max_iterations = 20);

}  // namespace sgflow::vtr
