// The language front end of the functional planner: an instruction becomes goal predicates over the
// scene graph ("node.attribute = value"), with negation and opposites (off/on, close/open, stop/start),
// synonyms (refrigerator/fridge, switch/turn/power) and spatial references grounded through the graph's
// spatial edges ("the front left burner"). Whatever it cannot read or ground is refused, with a reason
// naming the words. No word alone makes a goal: a goal needs an object and a state.
#pragma once

#include "functional.hpp"

#include <string>
#include <vector>

namespace sgflow::functional {

struct GoalPredicate {
  std::string node, attribute, value;  // lamp_1, power, off
  [[nodiscard]] std::string key() const { return node + "." + attribute; }
  bool operator==(const GoalPredicate&) const = default;
};

struct Reading {
  bool understood = false;
  std::vector<GoalPredicate> goal;
  std::string refusal;                     // why not, when not understood
  std::vector<std::string> unknown_words;  // the words it could not read (named in the refusal)
};

/// Reads an instruction against the graph (node classes, labels such as "desk", spatial edges).
Reading read_instruction(const Graph& g, const std::string& instruction);

/// The old behaviour, kept as a baseline: the first object keyword decides the object ("lamp" the first
/// lamp, "front left" through the spatial edges), and its goal is always the switched-on / open state;
/// everything else in the sentence is ignored. Refuses only when no keyword is found.
Reading keyword_baseline(const Graph& g, const std::string& instruction);

}  // namespace sgflow::functional
