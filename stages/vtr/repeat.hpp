// Repeat (paper 004 Sec. IV-B and V): the forward-only search on the teach graph from the robot's
// vertex to the grounded keyframes, and the drive along the taught path: the robot localizes against
// the teach keyframes at each step (ORB matching and the planar relative pose, choosing the experience
// that matches best), tracks the path in the frame of the vertex it is at with pure pursuit, and stops
// safely when localization is lost. Further teach experiences are recorded by repeating the route in
// another condition.
#pragma once

#include "teach.hpp"

#include <string>
#include <vector>

namespace sgflow::vtr {

struct ForwardRoute {
  bool found = false;
  std::vector<int> keyframes;  // the vertices to drive through, from the current one
  std::string status = "ok";
};

/// Searches forward along the teach graph (temporal edges in driving order, and loop closures between
/// places driven in the same direction) from `current` through each target in turn.
ForwardRoute forward_route(const Map& map, int current, const std::vector<int>& targets);

struct RepeatOptions {
  Condition condition = Condition::kSunnyMidday;
  double speed = 0.5;          // m/s
  std::uint64_t seed = 1;
  double odometry_noise = 1.0;
  int min_inliers = 20;
  double lost_after_s = 3.0;   // without a localization: stop
  double lookahead = 0.6;
  double start_offset_m = 0.05;  // how far off the taught start the robot is placed (lateral)
};

struct RepeatRun {
  bool success = false;
  std::string status = "ok";
  std::vector<Pose2> estimated, truth;  // per control step, map frame
  std::vector<int> targets_reached;
  double rmse = 0, max_error = 0;       // true path against the true teach path
  double final_error = 0;               // true position against the true teach pose of the last target
  int localizations = 0, failed_localizations = 0;
  std::vector<int> per_experience;      // successful localizations per experience
  double seconds = 0;                   // simulated time driven
};

/// Drives `route` (its first vertex is where the robot starts) in the farm.
RepeatRun repeat(const Farm& farm, const Map& map, const ForwardRoute& route, const std::vector<int>& targets, const RepeatOptions& options);

/// Repeats the whole privileged route in `condition` and keeps a keyframe at every vertex passed, as a
/// new experience; returns the run (an experience is kept only for the vertices it localized at).
RepeatRun add_experience(Map& map, const Farm& farm, Condition condition, std::uint64_t seed);

}  // namespace sgflow::vtr
