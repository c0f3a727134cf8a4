// What the generated samples' judge is told of the world: the simulator's final state, described plainly
// (judge/atomic_judge.hpp includes nothing of the world; this header joins the two for the evaluation
// and the tests).
#pragma once

#include "atomic.hpp"
#include "atomic_judge.hpp"

namespace sgflow::atomic {

/// The scene as the judge reads it.
inline generated_judge::FinalState describe(const Scene& s) {
  const SemanticNetwork net = network_of(s);
  generated_judge::FinalState f;
  for (const auto& t : s.things) {
    generated_judge::Thing& j = f.things[t.id];
    j.category = net.attribute(t.id, "category");
    j.color = t.color;
    const auto on = s.support.find(t.id);
    j.on = on == s.support.end() ? "" : on->second;
    j.content = t.content;
    j.clean = t.clean;
  }
  f.holding = s.holding;
  return f;
}

/// The plan executed from `start` in the simulator into `end`: "" when every step was feasible, else
/// "step N <op, obj>: why" of the first that was not.
inline std::string execute(const Scene& start, const std::vector<Action>& plan, Scene& end) {
  end = start;
  for (std::size_t k = 0; k < plan.size(); ++k) {
    const std::string why = apply(end, plan[k]);
    if (!why.empty()) return "step " + std::to_string(k + 1) + " " + text(plan[k]) + ": " + why;
  }
  return "";
}

/// The plan executed from `start` in the simulator, and the judge's unmet predicates of `task` on its
/// final state; an infeasible step is the one entry.
inline std::vector<std::string> judge_plan(const generated_judge::Goals& goals, int task, const Scene& start, const std::vector<Action>& plan) {
  Scene end;
  if (std::string why = execute(start, plan, end); !why.empty()) return {why};
  return generated_judge::unmet(goals, task, describe(end));
}

}  // namespace sgflow::atomic
