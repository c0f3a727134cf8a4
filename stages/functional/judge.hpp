// The judge of `sgflow eval functional`: decides success from the world's final state against a task's
// goal predicates written as data (tasks/instructions.yaml). It shares no code with the language front
// end or the planner (judge.cpp includes only this header and the standard library; a test reads its
// #include lines), and it never sees what the planner parsed: only states, as "node.attribute" -> value.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace sgflow::functional::judging {

/// One goal predicate of a task: "lamp_1.power" must be "off".
struct Predicate {
  std::string key;    // node.attribute
  std::string value;
};

using State = std::map<std::string, std::string>;

struct Verdict {
  bool pass = false;
  std::string reason;  // "ok", or the first predicate that does not hold / the first side effect
};

/// A task with a goal: every predicate holds in `final`, and no other object's visible state (power,
/// door, running) differs from `initial`; switches and plugs are means and are not compared.
Verdict judge_goal(const State& initial, const State& final, const std::vector<Predicate>& goal);

/// A task whose right answer is a refusal or "not possible": the world's visible state is unchanged
/// (nothing was done in its name), and the asked goal, if any, does not hold (else the data is wrong).
Verdict judge_untouched(const State& initial, const State& final, const std::vector<Predicate>& asked);

/// The name printed beside each figure.
const char* judge_name();

}  // namespace sgflow::functional::judging
