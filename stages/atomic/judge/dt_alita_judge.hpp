// The judge of `sgflow eval atomic --dataset`: a simulator of DT-Alita's operations on the scene as the
// dataset wrote it (its objects and relation codes, not the semantic network the protocol reads) and goal
// predicates read from a data file, checked on the simulator's final state. It shares no code with the
// protocol (dt_alita_protocol.cpp).
#pragma once

#include "dt_alita.hpp"

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace sgflow::atomic::dt_alita {

struct Goal {
  std::string every;      // a class or a category of the goal file ("" for a hand goal)
  std::string relation;   // "in" or "on"
  std::string object;     // where
  bool hand_empty = false;
};
struct GoalSet {
  std::map<std::string, std::vector<std::string>> categories;
  std::vector<std::pair<std::vector<std::string>, std::vector<Goal>>> tasks;  // instructions, goals
  /// nullptr when no task of the file has this instruction (compared lower-case, spaces collapsed).
  [[nodiscard]] const std::vector<Goal>* goals_for(const std::string& instruction) const;
};
/// Reads the goal file (stages/atomic/judge/data/dt_alita_goals.json); throws std::runtime_error naming the
/// file and the JSON path of what is wrong.
GoalSet load_goals(const std::string& path);

struct Verdict {
  bool feasible = false;  // every step could be executed
  int failed_step = -1;   // the first step that could not, with why
  std::string why;
  bool goal = false;      // feasible and every goal predicate holds at the end
  std::vector<std::string> unmet;
};
/// Executes `actions` (the dataset's operations) from the scene's recorded state and checks the goals of
/// its instruction.
Verdict judge(const SceneRecord& scene, const std::vector<Action>& actions, const GoalSet& goals);

}  // namespace sgflow::atomic::dt_alita
