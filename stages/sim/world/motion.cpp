#include "motion.hpp"

#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/datastructures/NearestNeighborsLinear.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

namespace sgflow::world {

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

// Uniform sampling from a seeded std::mt19937_64 instead of OMPL's process-wide generator, so that one
// plan depends only on its request.
class SeededSampler : public ob::StateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint64_t seed) : ob::StateSampler(space), gen_(seed) {}
  void sampleUniform(ob::State* state) override {
    const auto& b = space_->as<ob::RealVectorStateSpace>()->getBounds();
    auto* s = state->as<ob::RealVectorStateSpace::StateType>();
    for (std::size_t i = 0; i < b.low.size(); ++i) s->values[i] = std::uniform_real_distribution<double>(b.low[i], b.high[i])(gen_);
  }
  void sampleUniformNear(ob::State* state, const ob::State* near, double distance) override {
    const auto& b = space_->as<ob::RealVectorStateSpace>()->getBounds();
    auto* s = state->as<ob::RealVectorStateSpace::StateType>();
    const auto* c = near->as<ob::RealVectorStateSpace::StateType>();
    for (std::size_t i = 0; i < b.low.size(); ++i) {
      s->values[i] = std::clamp(c->values[i] + std::uniform_real_distribution<double>(-distance, distance)(gen_), b.low[i], b.high[i]);
    }
  }
  void sampleGaussian(ob::State* state, const ob::State* mean, double stddev) override {
    const auto& b = space_->as<ob::RealVectorStateSpace>()->getBounds();
    auto* s = state->as<ob::RealVectorStateSpace::StateType>();
    const auto* c = mean->as<ob::RealVectorStateSpace::StateType>();
    for (std::size_t i = 0; i < b.low.size(); ++i) {
      s->values[i] = std::clamp(c->values[i] + std::normal_distribution<double>(0.0, stddev)(gen_), b.low[i], b.high[i]);
    }
  }

 private:
  std::mt19937_64 gen_;
};

Eigen::Vector3d to_vec(const ob::State* s) {
  const auto* r = s->as<ob::RealVectorStateSpace::StateType>();
  return {r->values[0], r->values[1], r->values[2]};
}

}  // namespace

double MotionPlan::length() const {
  double l = 0;
  for (std::size_t i = 1; i < waypoints.size(); ++i) l += (waypoints[i] - waypoints[i - 1]).norm();
  return l;
}

Eigen::Vector3d MotionPlan::at(double fraction) const {
  if (waypoints.empty()) return Eigen::Vector3d::Zero();
  double left = std::clamp(fraction, 0.0, 1.0) * length();
  for (std::size_t i = 1; i < waypoints.size(); ++i) {
    const double seg = (waypoints[i] - waypoints[i - 1]).norm();
    if (left <= seg && seg > 0) return waypoints[i - 1] + (waypoints[i] - waypoints[i - 1]) * (left / seg);
    left -= seg;
  }
  return waypoints.back();
}

bool segment_valid(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const std::function<bool(const Eigen::Vector3d&)>& valid,
                   double resolution) {
  const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / resolution)));
  for (int i = 0; i <= steps; ++i) {
    if (!valid(a + (b - a) * (static_cast<double>(i) / steps))) return false;
  }
  return true;
}

MotionPlan plan_motion(const MotionRequest& request) {
  MotionPlan plan;
  if (!request.valid(request.start)) {
    plan.failure = "start in collision";
    return plan;
  }
  if (!request.valid(request.goal)) {
    plan.failure = "goal in collision";
    return plan;
  }
  if (segment_valid(request.start, request.goal, request.valid, request.resolution)) {
    plan.solved = true;
    plan.waypoints = {request.start, request.goal};
    return plan;
  }

  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
  auto space = std::make_shared<ob::RealVectorStateSpace>(3);
  ob::RealVectorBounds bounds(3);
  for (int i = 0; i < 3; ++i) {
    bounds.setLow(i, std::min(request.lower[i], std::min(request.start[i], request.goal[i])));
    bounds.setHigh(i, std::max(request.upper[i], std::max(request.start[i], request.goal[i])));
  }
  space->setBounds(bounds);
  const std::uint64_t seed = request.seed;
  space->setStateSamplerAllocator([seed](const ob::StateSpace* s) { return std::make_shared<SeededSampler>(s, seed); });
  const double extent = space->getMaximumExtent();
  og::SimpleSetup setup(space);
  setup.setStateValidityChecker([&request](const ob::State* s) { return request.valid(to_vec(s)); });
  setup.getSpaceInformation()->setStateValidityCheckingResolution(request.resolution / extent);
  auto planner = std::make_shared<og::RRTConnect>(setup.getSpaceInformation());
  planner->setNearestNeighbors<ompl::NearestNeighborsLinear>();
  planner->setRange(0.08);
  setup.setPlanner(planner);
  ob::ScopedState<> start(space), goal(space);
  for (int i = 0; i < 3; ++i) {
    start[i] = request.start[i];
    goal[i] = request.goal[i];
  }
  setup.setStartAndGoalStates(start, goal);
  setup.setup();
  const ob::PlannerTerminationCondition stop = ob::plannerOrTerminationCondition(
      ob::timedPlannerTerminationCondition(request.time_limit),
      ob::IterationTerminationCondition(static_cast<unsigned>(request.max_iterations)));
  const ob::PlannerStatus status = setup.getPlanner()->solve(stop);
  if (status != ob::PlannerStatus::EXACT_SOLUTION) {
    plan.failure = "no path found";
    return plan;
  }
  const auto path = setup.getProblemDefinition()->getSolutionPath()->as<og::PathGeometric>();
  std::vector<Eigen::Vector3d> raw;
  for (std::size_t i = 0; i < path->getStateCount(); ++i) raw.push_back(to_vec(path->getState(i)));
  // Greedy shortcut: from each kept waypoint jump to the farthest one reachable in a straight line.
  plan.waypoints.push_back(raw.front());
  std::size_t i = 0;
  while (i + 1 < raw.size()) {
    std::size_t j = raw.size() - 1;
    while (j > i + 1 && !segment_valid(raw[i], raw[j], request.valid, request.resolution)) --j;
    plan.waypoints.push_back(raw[j]);
    i = j;
  }
  plan.solved = true;
  return plan;
}

}  // namespace sgflow::world
