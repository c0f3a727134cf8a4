// The functional planner (paper 002's graph-then-plan): goal predicates (language.hpp) become a PDDL
// task derived from the scene graph (functional edges and part-level nodes as static facts, the observed
// state as the initial state) and are solved by the shared PDDL core's search (stages/pddl): functional
// edges act as prerequisites because the actions' preconditions need them (plug-in needs power_by and
// pair_with, a remote needs its device powered, a start button a closed door). Hypotheses the plan needs
// are resolved first by tests and the state-aware update U(G, a, s'). No plan exists: "not possible".
#pragma once

#include "functional.hpp"
#include "language.hpp"

#include <map>
#include <string>
#include <vector>

namespace sgflow::functional {

enum class Probe {
  kHalving,     // engage half the candidates per test (ceil(log2 H) tests in the worst case)
  kOneAtATime,  // engage one
  kGuess,       // no tests, no update: take each hypothesis's first candidate as the edge (an ablation)
};
enum class Front { kLanguage, kKeywords };  // read_instruction, or the keyword baseline

struct PlannerOptions {
  Probe probe = Probe::kHalving;
  Front front = Front::kLanguage;
};

/// The PDDL domain every task is planned in (typed STRIPS with negative preconditions).
const std::string& domain_pddl();

/// A plan over the graph's confirmed functional edges from the observed state, or why there is none.
struct Plan {
  bool found = false;
  std::vector<std::string> steps;  // world steps: "plug_in(plug_2)", "press(button_1)", ...
  std::string reason;              // no plan: why
};
Plan plan(const Graph& g, const std::map<std::string, std::string>& state, const std::vector<GoalPredicate>& goal);

struct Ambiguity {
  std::string what;      // "burner_3 adjust"
  int hypotheses = 0;    // candidates when the tests began
  int interactions = 0;  // tests
};

struct Episode {
  bool understood = false;          // the front end read the instruction
  bool infeasible = false;          // read, but no plan exists over the graph ("not possible")
  bool reached = false;             // the planner's own check: its goal holds in the observed state after the plan
  std::string status;               // "ok", the refusal, "not possible: ...", or what failed
  std::vector<GoalPredicate> goal;  // what the front end read
  std::vector<std::string> steps;   // every step done, tests included
  std::vector<std::string> plan;    // the steps of the final plan (tests and their undoing excluded)
  std::vector<Ambiguity> ambiguities;
};

/// Reads the instruction, resolves the hypotheses its plan needs by tests and updates, plans by search
/// and executes in the kitchen. With `graph` (not empty), planning starts from it and leaves the updated
/// graph there: what one episode learns about the wiring serves the next.
Episode run(Kitchen& k, const std::string& instruction, const PlannerOptions& o = {}, Graph* graph = nullptr);
/// The same from goal predicates (no front end).
Episode run_goal(Kitchen& k, const std::vector<GoalPredicate>& goal, const PlannerOptions& o = {}, Graph* graph = nullptr);

}  // namespace sgflow::functional
