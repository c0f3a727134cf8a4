// The judge of `sgflow eval atomic`'s generated samples: the goal predicates of each task, read from a
// data file (judge/data/atomic_goals.json), checked on a plain description of the simulator's final
// state. It includes nothing of the planner, the annotator or the simulator (the evaluation describes
// the final state to it), so a plan is judged by what the world ends as, not by the planner's parse.
#pragma once

#include <map>
#include <set>
#include <string>
#include <vector>

namespace sgflow::atomic::generated_judge {

struct Thing {
  std::string category;  // fruit, container, surface, tool, lid
  std::string color;
  std::string on;        // what it stands on or is in ("" while held)
  std::string content;   // "water" or ""
  bool clean = false;
};
struct FinalState {
  std::map<std::string, Thing> things;  // by id
  std::string holding;                  // the gripper's
};

struct Predicate {
  std::string subject;  // one thing, or "gripper"
  std::string every;    // or every thing of a category ("fruit") or colour and category ("green fruit")
  std::string property, value;
  bool negated = false;              // holds when the value differs
  bool unchanged = false;            // every property of `subject` as in the start state
  std::set<std::string> except;      // with `every`: things left out
};
struct Goals {
  std::map<int, std::vector<Predicate>> tasks;
  std::vector<Predicate> always;
};
/// Throws std::runtime_error naming the file and the JSON path of what is wrong.
Goals load(const std::string& path);

/// The predicates of `task` (and the ones for every task) that do not hold in `s`, each as a sentence;
/// empty when the goal is met. A task the file does not define is one unmet predicate saying so.
std::vector<std::string> unmet(const Goals& g, int task, const FinalState& s);

/// One predicate as the instruction sets write it (stages/atomic/tasks/instructions.yaml): "banana on
/// plate", "banana not on plate", "every fruit on plate except apple lime", "every green fruit clean",
/// "bowl dirty", "cup content water", "cup content empty", "lime unchanged", "hand empty". Throws
/// std::invalid_argument saying what it cannot read.
Predicate parse_predicate(const std::string& text);

/// The predicates that do not hold in `end`, each as a sentence; `start` is the state planned from
/// (for "unchanged"). A predicate about a thing not in the scene is unmet.
std::vector<std::string> unmet(const std::vector<Predicate>& predicates, const FinalState& start, const FinalState& end);

}  // namespace sgflow::atomic::generated_judge
