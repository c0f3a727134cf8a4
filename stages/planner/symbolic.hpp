// planner.symbolic's core (paper 000 Sec. III-C): instruction -> goal relations through a grammar over the
// tabletop vocabulary; the observed scene -> a PDDL problem over examples/domains/tabletop.pddl; the plan
// as sub-tasks T_m with expected relations R_m (the state progressed through each action's effects) and
// the final goal R*; and the paper's text format.
#pragma once

#include "pddl.hpp"
#include "search.hpp"

#include <compare>
#include <string>
#include <vector>

namespace sgflow::planning {

struct Relation {
  std::string subject, relation, object;
  bool operator==(const Relation&) const = default;
  auto operator<=>(const Relation&) const = default;
};

/// An object as the planner sees it: its name in the plan (class_instance), its class label as the
/// detector reports it (red_block, kiwi), where it is, and observed states ("open").
struct Object {
  std::string name;
  std::string label;
  double x = 0, y = 0, z = 0;
  std::vector<std::string> attributes;
};

/// The relation words of the tabletop: on, in, under, next_to.
const std::vector<std::string>& relation_vocabulary();

struct Goal {
  bool understood = false;
  std::vector<Relation> relations;   // R*, in the objects' names (under relations of a tower included)
  std::vector<std::string> recognised;  // what the grammar recognised, as "word: meaning"
  std::string error;                 // not understood / an object that is not in the scene / ambiguous
};

/// Parses an instruction against the objects of the scene. Objects are named by class ("the kiwi"),
/// colour and class ("the red block"), several at once ("the kiwi and the apple", "the kiwis", "each red
/// block", "all/every/both ..."), and by a relation to another ("the bowl next to the box"). Targets take
/// on / onto / on top of / in / into / inside / to; towers are listed bottom to top ("a tower with the red
/// block at the bottom, then the green block, then the yellow block"; "with red at the bottom and yellow
/// on top"). `observed` supplies the relations that "next to" phrases select by.
Goal parse_instruction(const std::string& text, const std::vector<Object>& objects, const std::vector<Relation>& observed = {});

struct SubTask {
  std::string action;                // the world's action: pick_and_place, open, close
  std::vector<std::string> arguments;
  std::vector<Relation> expected;    // R_m
  std::string pddl;                  // the ground PDDL action it came from
};

enum class PlanStatus { kOk, kAlreadySatisfied, kUnsolvable, kLimit, kBadInput, kBackendError };

struct Plan {
  PlanStatus status = PlanStatus::kBadInput;
  std::string reason;                // why no plan exists (unsolvable, limit, unknown object)
  std::vector<SubTask> subtasks;
  std::vector<Relation> goal;        // R*
  double planning_ms = 0;
  [[nodiscard]] bool feasible() const { return status == PlanStatus::kOk || status == PlanStatus::kAlreadySatisfied; }
};

/// Plans the goal from the observed scene: objects, observed relations (on/in/next_to are taken as the
/// state; under is implied by on), and doors that are open (attribute "open"). `table` is the table.
Plan plan_tabletop(const pddl::Domain& domain, const std::vector<Object>& objects, const std::vector<Relation>& observed,
                   const std::vector<Relation>& goal, const pddl::SearchOptions& options = {});

/// The PDDL problem text for a scene and goal (what plan_tabletop solves; `sgflow plan` reads it too).
std::string tabletop_problem(const std::vector<Object>& objects, const std::vector<Relation>& observed, const std::vector<Relation>& goal);

/// under(A, B) for every B above A along chains of `on` (the table excluded), added to `relations`.
std::vector<Relation> with_derived_under(std::vector<Relation> relations);

/// The paper's text format: robot.pick_and_place("kiwi_1", "microwave_1") and object.in("kiwi_1", "microwave_1").
std::string subtask_text(const SubTask& s);
std::string relation_text(const Relation& r);
/// "kiwi_1 is in microwave_1" (negated: "kiwi_1 is not in microwave_1").
std::string relation_sentence(const Relation& r, bool negated = false);

/// The catalog facts of a class label (red_block -> block): movable, support, container, door.
struct KindFacts {
  bool known = false, movable = false, support = false, container = false, door = false;
};
KindFacts kind_facts(const std::string& label);

}  // namespace sgflow::planning
