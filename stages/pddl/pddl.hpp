// The PDDL core of planner.symbolic and `sgflow plan`: a parser for typed STRIPS with negative
// preconditions (and `=`), grounding by relaxed reachability, and a plan validator that simulates a plan
// on the lifted task, independent of the grounding.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace sgflow::pddl {

/// A parse or semantic error, located: "FILE:LINE:COL: message".
class PddlError : public std::runtime_error {
 public:
  PddlError(const std::string& file, int line, int col, const std::string& message);
  [[nodiscard]] const std::string& file() const { return file_; }
  [[nodiscard]] int line() const { return line_; }

 private:
  std::string file_;
  int line_;
};

/// A term of a lifted atom: a parameter (index into the action's parameters) or a constant/object.
struct Term {
  bool variable = false;
  int index = 0;  // parameter index, or object index
};

struct Literal {
  int predicate = -1;  // index into Domain::predicates; -1 with equality = true
  bool negated = false;
  bool equality = false;  // (= a b)
  std::vector<Term> args;
};

struct Predicate {
  std::string name;
  std::vector<int> types;  // parameter types
};

struct Action {
  std::string name;
  std::vector<std::string> parameters;  // names without '?'
  std::vector<int> parameter_types;
  std::vector<Literal> precondition;
  std::vector<Literal> effect;
  int line = 0;
};

struct Type {
  std::string name;
  int parent = -1;  // -1: object (the root)
};

struct Domain {
  std::string file;
  std::string name;
  std::vector<std::string> requirements;
  std::vector<Type> types;        // types[0] is "object"
  std::vector<Predicate> predicates;
  std::vector<Action> actions;
  std::vector<std::string> constants;
  std::vector<int> constant_types;

  [[nodiscard]] int type_index(const std::string& name) const;
  [[nodiscard]] int predicate_index(const std::string& name) const;
  [[nodiscard]] bool subtype(int type, int of) const;
};

/// A ground atom over object indices (domain constants first, then the problem's objects).
struct Atom {
  int predicate = 0;
  std::vector<int> args;
  bool operator==(const Atom&) const = default;
  auto operator<=>(const Atom&) const = default;
};

struct GoalLiteral {
  Atom atom;
  bool negated = false;
};

struct Problem {
  std::string file;
  std::string name;
  std::vector<std::string> objects;  // constants of the domain first
  std::vector<int> object_types;
  std::vector<Atom> init;
  std::vector<GoalLiteral> goal;

  [[nodiscard]] int object_index(const std::string& name) const;
  [[nodiscard]] std::string atom_text(const Domain& d, const Atom& a) const;
};

/// Lists nested deeper than this are refused with a PddlError (the reader recurses once per level).
constexpr int kMaxPddlNesting = 256;

Domain parse_domain(const std::string& text, const std::string& file);
Domain load_domain(const std::string& path);
Problem parse_problem(const Domain& domain, const std::string& text, const std::string& file);
Problem load_problem(const Domain& domain, const std::string& path);

/// One step of a plan: the action's name and its arguments (object names).
struct Step {
  std::string action;
  std::vector<std::string> arguments;
};
std::string step_text(const Step& s);  // "(action arg ...)"
/// Parses a plan file: one "(action arg ...)" per line, ';' comments ignored.
std::vector<Step> parse_plan(const std::string& text, const std::string& file);

/// Simulates a plan on the lifted task from the initial state: empty on success, else a sentence naming
/// the first step that fails and why (unknown action, wrong arity or types, an unmet precondition, goal
/// not reached at the end).
std::string validate_plan(const Domain& d, const Problem& p, const std::vector<Step>& plan);

// ---------------------------------------------------------------------------------------------------
// The ground task.

struct GroundAction {
  int schema = 0;
  std::vector<int> args;       // object indices
  std::vector<int> pre;        // fluent facts that must hold
  std::vector<int> pre_not;    // fluent facts that must not hold (ground() compiles them into complement facts: empty)
  std::vector<int> add;
  std::vector<int> del;
};

struct GroundTask {
  std::vector<Atom> facts;              // the fluent facts reachable from the initial state, then the
                                        // complements "not p" of negated ones (predicate -1 - p)
  std::vector<GroundAction> actions;
  std::vector<int> init;                // fluent facts true initially
  std::vector<int> goal;                // facts that must hold
  std::vector<int> goal_not;            // facts that must not hold (empty after ground(), as pre_not)
  bool goal_unreachable = false;        // a positive goal atom is not even relaxed-reachable
  std::string unreachable_goal;         // the first such atom, as text
  std::size_t static_facts = 0;         // facts of predicates no action changes (compiled away)
  [[nodiscard]] std::string action_text(const Domain& d, const Problem& p, const GroundAction& a) const;
  [[nodiscard]] Step step(const Domain& d, const Problem& p, const GroundAction& a) const;
};

/// Grounds the task by relaxed reachability: an action is instantiated only when all its positive
/// preconditions are reachable (found by joining precondition atoms against the reached facts, each
/// binding seeded by a newly reached atom), never by enumerating parameter tuples. Static predicates
/// are evaluated at grounding time and removed from the task.
GroundTask ground(const Domain& d, const Problem& p);

}  // namespace sgflow::pddl
