// End-effector motion planning for the simulated arms: OMPL's RRTConnect in a box of R^3, with a validity
// checker the caller supplies (the worlds answer it with Embree point queries), made deterministic for a
// given seed: the planner samples from a seeded generator and searches its trees linearly, and the path is
// shortened by a greedy shortcut instead of OMPL's randomized simplifier.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace sgflow::world {

struct MotionRequest {
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  Eigen::Vector3d goal = Eigen::Vector3d::Zero();
  Eigen::Vector3d lower = Eigen::Vector3d::Constant(-1.0);  // workspace bounds
  Eigen::Vector3d upper = Eigen::Vector3d::Constant(1.0);
  std::function<bool(const Eigen::Vector3d&)> valid;        // true: the end effector (and its load) is collision-free here
  double resolution = 0.005;                                 // metres between checked states along a motion
  double time_limit = 1.0;                                   // seconds
  std::uint64_t max_iterations = 20000;                      // planner iterations (bounds the work deterministically)
  std::uint64_t seed = 1;
};

struct MotionPlan {
  bool solved = false;
  std::vector<Eigen::Vector3d> waypoints;  // start .. goal, every segment collision-free
  std::string failure;                     // why not: "start in collision", "goal in collision", "no path found"
  [[nodiscard]] double length() const;
  /// The point at `fraction` (0..1) of the path length.
  [[nodiscard]] Eigen::Vector3d at(double fraction) const;
};

/// Whether the straight motion a -> b stays valid (checked every `resolution` metres, both ends included).
bool segment_valid(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const std::function<bool(const Eigen::Vector3d&)>& valid,
                   double resolution);

MotionPlan plan_motion(const MotionRequest& request);

}  // namespace sgflow::world
