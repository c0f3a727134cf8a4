#include "repeat.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

namespace sgflow::vtr {

ForwardRoute forward_route(const Map& map, int current, const std::vector<int>& targets) {
  ForwardRoute r;
  const int n = map.privileged;
  if (current < 0 || current >= n) {
    r.status = "the robot's vertex " + std::to_string(current) + " is not on the teach graph";
    return r;
  }
  // Forward successors: the next vertex in driving order; a loop closure joins two passes of one place
  // driven the same way, so either pass continues along the other.
  std::vector<std::vector<int>> next(n);
  for (int i = 0; i + 1 < n; ++i) next[i].push_back(i + 1);
  for (const auto& c : map.constraints) {
    if (!c.loop_closure || c.from >= n || c.to >= n || std::abs(c.relative.theta) > 0.6) continue;
    if (c.to + 1 < n) next[c.from].push_back(c.to + 1);
    if (c.from + 1 < n) next[c.to].push_back(c.from + 1);
  }
  r.keyframes.push_back(current);
  int at = current;
  for (int target : targets) {
    if (target < 0 || target >= n) {
      r = ForwardRoute{};
      r.status = "Keyframe " + std::to_string(target) + " is not a teach keyframe (0 to " + std::to_string(n - 1) + ")";
      return r;
    }
    if (target == at) continue;
    std::vector<int> parent(n, -1);
    std::deque<int> queue{at};
    parent[at] = at;
    while (!queue.empty() && parent[target] < 0) {
      const int v = queue.front();
      queue.pop_front();
      for (int w : next[v]) {
        if (parent[w] < 0) {
          parent[w] = v;
          queue.push_back(w);
        }
      }
    }
    if (parent[target] < 0) {
      r = ForwardRoute{};
      r.status = "no forward path from Keyframe " + std::to_string(at) + " to Keyframe " + std::to_string(target) +
                 ": it lies behind the robot on the taught route, and the robot only drives forward where it was taught";
      return r;
    }
    std::vector<int> leg;
    for (int v = target; v != at; v = parent[v]) leg.push_back(v);
    r.keyframes.insert(r.keyframes.end(), leg.rbegin(), leg.rend());
    at = target;
  }
  r.found = true;
  return r;
}

namespace {

double distance_to_path(const std::vector<Pose2>& path, const Pose2& p) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    const Eigen::Vector2d a(path[i].x, path[i].y), b(path[i + 1].x, path[i + 1].y), q(p.x, p.y);
    const Eigen::Vector2d ab = b - a;
    const double t = std::clamp((q - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
    best = std::min(best, (a + t * ab - q).norm());
  }
  return best;
}

struct Driver {
  const Map& map;
  const RepeatOptions& o;
  // The keyframes of each privileged vertex, across experiences.
  std::vector<std::vector<int>> refs;

  Driver(const Map& m, const RepeatOptions& options) : map(m), o(options), refs(m.privileged) {
    for (const auto& k : m.keyframes) {
      if (k.vertex >= 0 && k.vertex < m.privileged) refs[k.vertex].push_back(k.id);
    }
  }

  // Localizes the current features against the keyframes of the vertices given, every experience of
  // each, with matching guided by the estimate `prior` (the robot in `frame`'s frame); the best match
  // gives the robot's pose in `frame`'s frame.
  bool localize(const Features& f, const std::vector<int>& vertices, int frame, const Pose2& prior, double radius, Pose2& out,
                int& experience) const {
    int best = -1;
    Pose2 best_pose;
    for (int v : vertices) {
      for (int id : refs[v]) {
        const auto& kf = map.keyframes[id];
        const Pose2 kf_in_frame = compose(between(map.keyframes[frame].pose, map.keyframes[v].pose), kf.in_vertex);
        const Alignment a = align_guided(kf.features, f, between(kf_in_frame, prior), radius, o.min_inliers);
        if (!a.ok || a.inliers <= best) continue;
        best = a.inliers;
        best_pose = compose(kf_in_frame, a.relative);
        experience = kf.experience;
      }
    }
    if (best < 0) return false;
    out = best_pose;
    return true;
  }
};

}  // namespace

// The drive itself; with `record`, a keyframe is kept there at every vertex localized at (an experience).
static RepeatRun drive(const Farm& farm, const Map& map, const ForwardRoute& route, const std::vector<int>& targets, const RepeatOptions& o,
                std::vector<KeyframeData>* record, int experience_id) {
  RepeatRun run;
  run.per_experience.assign(static_cast<std::size_t>(map.experiences), 0);
  if (!route.found || route.keyframes.empty()) {
    run.status = route.status;
    return run;
  }
  const Driver driver(map, o);
  const auto& path = route.keyframes;
  const auto& kfs = map.keyframes;
  // The robot starts near the first vertex, a little off the taught path.
  const Pose2 start = compose(kfs[path[0]].truth, Pose2{0, o.start_offset_m, 0.03});
  Robot robot(start, o.seed * 7919 + 13, o.odometry_noise);
  std::size_t at = 0;  // index in path of the vertex whose frame the estimate is in
  Pose2 local;         // the robot in that vertex's frame
  const double dt = 0.1;
  std::uint64_t frame = 0;
  int exp = 0;
  {
    const View v = farm.render(robot.truth(), o.condition, o.seed * 1000003 + 777 + frame++);
    const Features f = extract(v);
    if (!driver.localize(f, {path[0]}, path[0], Pose2{}, 0.6, local, exp)) {
      run.status = "lost: no localization against Keyframe " + std::to_string(path[0]) + " at the start; the robot did not move";
      return run;
    }
    ++run.localizations;
    ++run.per_experience[exp];
  }
  std::size_t next_target = 0;
  const int max_misses = static_cast<int>(o.lost_after_s / dt);
  int misses = 0;
  std::size_t last_recorded = static_cast<std::size_t>(-1);
  auto record_keyframe = [&](const Features& f) {
    if (record == nullptr || at == last_recorded) return;
    KeyframeData k;
    k.id = static_cast<int>(map.keyframes.size() + record->size());
    k.experience = experience_id;
    k.vertex = path[at];
    k.in_vertex = local;
    k.pose = compose(kfs[path[at]].pose, local);
    k.odometry = k.pose;
    k.truth = robot.truth();
    k.condition = o.condition;
    k.features = f;
    record->push_back(std::move(k));
    last_recorded = at;
  };
  for (int step = 0; step < 20000; ++step) {
    // Pass the vertices the robot has driven beyond.
    while (at + 1 < path.size()) {
      const Pose2 in_next = compose(between(kfs[path[at + 1]].pose, kfs[path[at]].pose), local);
      if (in_next.x < 0) break;
      local = in_next;
      ++at;
    }
    while (next_target < targets.size() && std::find(path.begin(), path.begin() + static_cast<long>(at) + 1, targets[next_target]) != path.begin() + static_cast<long>(at) + 1) {
      run.targets_reached.push_back(targets[next_target]);
      ++next_target;
    }
    run.estimated.push_back(compose(kfs[path[at]].pose, local));
    run.truth.push_back(robot.truth());
    if (at + 1 == path.size() || (next_target == targets.size() && !targets.empty())) break;
    // The path ahead, in the current vertex's frame, densified for pure pursuit.
    std::vector<Pose2> ahead;
    for (std::size_t j = at; j < std::min(path.size(), at + 10); ++j) {
      const Pose2 p = between(kfs[path[at]].pose, kfs[path[j]].pose);
      if (!ahead.empty()) {
        const Pose2 q = ahead.back();
        for (int s = 1; s < 10; ++s) ahead.push_back(Pose2{q.x + (p.x - q.x) * s / 10.0, q.y + (p.y - q.y) * s / 10.0, p.theta});
      }
      ahead.push_back(p);
    }
    std::size_t index = 0;
    const double kappa = pure_pursuit(local, ahead, index, o.lookahead);
    const Pose2 to_end = between(local, between(kfs[path[at]].pose, kfs[path.back()].pose));
    const double remaining = std::hypot(to_end.x, to_end.y);
    const double v = remaining < 0.6 ? std::max(0.15, o.speed * remaining / 0.6) : o.speed;
    const Pose2 inc = robot.drive(v, std::clamp(v * kappa, -1.2, 1.2), dt);
    run.seconds += dt;
    local = compose(local, inc);
    const View view = farm.render(robot.truth(), o.condition, o.seed * 1000003 + 777 + frame++);
    const Features f = extract(view);
    std::vector<int> candidates{path[at]};
    if (at + 1 < path.size()) candidates.push_back(path[at + 1]);
    Pose2 measured;
    if (driver.localize(f, candidates, path[at], local, misses > 0 ? 0.6 : 0.35, measured, exp)) {
      local = measured;
      ++run.localizations;
      ++run.per_experience[exp];
      misses = 0;
      record_keyframe(f);
    } else {
      ++run.failed_localizations;
      if (++misses > max_misses) {
        run.status = "lost: no localization for " + std::to_string(o.lost_after_s) + " s near Keyframe " + std::to_string(path[at]) +
                     "; the robot stopped";
        break;
      }
    }
  }
  // Against the truth: the distance of every true pose from the true teach path.
  double sum = 0;
  for (const auto& p : run.truth) {
    const double d = distance_to_path(map.truth_path, p);
    sum += d * d;
    run.max_error = std::max(run.max_error, d);
  }
  run.rmse = run.truth.empty() ? 0 : std::sqrt(sum / static_cast<double>(run.truth.size()));
  const int last = targets.empty() ? path.back() : targets.back();
  run.final_error = std::hypot(run.truth.back().x - kfs[last].truth.x, run.truth.back().y - kfs[last].truth.y);
  if (run.status == "ok") {
    if (next_target < targets.size()) {
      run.status = "stopped before Keyframe " + std::to_string(targets[next_target]);
    } else if (run.final_error > 0.3) {
      run.status = "ended " + std::to_string(run.final_error) + " m from the target";
    } else {
      run.success = true;
    }
  }
  return run;
}

RepeatRun repeat(const Farm& farm, const Map& map, const ForwardRoute& route, const std::vector<int>& targets, const RepeatOptions& options) {
  return drive(farm, map, route, targets, options, nullptr, 0);
}

RepeatRun add_experience(Map& map, const Farm& farm, Condition condition, std::uint64_t seed) {
  std::vector<int> all(static_cast<std::size_t>(map.privileged));
  for (int i = 0; i < map.privileged; ++i) all[i] = i;
  ForwardRoute route;
  route.found = true;
  route.keyframes = all;
  RepeatOptions o;
  o.condition = condition;
  o.seed = seed;
  // Localization reads the map as it was; the new keyframes join it after the drive.
  std::vector<KeyframeData> recorded;
  RepeatRun run = drive(farm, map, route, {map.privileged - 1}, o, &recorded, map.experiences);
  for (auto& k : recorded) map.keyframes.push_back(std::move(k));
  ++map.experiences;
  return run;
}

}  // namespace sgflow::vtr
