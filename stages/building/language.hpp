// The instruction front end of the building planners (paper 001): an instruction in English -> goals over
// the building's scene graph, or a refusal that names what it could not read or ground, or "not possible"
// for what it read and grounded but nothing in the building can do. Every word of the instruction must be
// read: nothing is matched by a keyword alone. See README.md, "Instructions".
#pragma once

#include "building.hpp"

#include <string>
#include <vector>

namespace sgflow::building {

struct Reading {
  enum class Outcome { kGoals, kRefused, kImpossible };
  Outcome outcome = Outcome::kRefused;
  std::vector<Goal> goals;           // kGoals
  std::string reason;                // kRefused / kImpossible: why ("could not read 'blorf'")
  std::vector<std::string> unread;   // the words it could not read (a refusal names them)
  [[nodiscard]] bool ok() const { return outcome == Outcome::kGoals; }
};

/// Reads `instruction` over `b`:
///  - placements "move/bring/put/place/carry/take/set/get ITEMS to/on/onto/in/into/inside/at PLACE";
///  - switches "turn/switch/power on/off ASSET", "turn ASSET off", "start/stop ASSET";
///  - doors "open/close/shut ASSET" (openable assets; the domain's open/close actions);
///  - states "make sure / ensure / leave / keep / ... ASSET is [not] on/off/running/open/closed";
///  - clauses joined by "and", "then", commas, ";" or "."; ITEMS joined by "and" or commas;
///  - references: node ids, "the CLASS" (exactly one must match, else refused naming the candidates),
///    "a/an/any/one CLASS" (any object of the class), "all (the) CLASSes", "two CLASSes", qualified by
///    "in/on/at/from ROOM|ASSET", "on the second floor", "upstairs", "next to / near / beside ASSET"
///    (in the same room), room words before the noun ("the kitchen sink"), synonyms
///    (refrigerator/fridge, tap/sink, sofa/couch, ...), plurals.
/// Negation in a state sentence asks for the other state ("make sure the sink is not on" -> off); a
/// negated action ("don't turn on the sink") asks for nothing to be done and is refused.
Reading read_instruction(const Building& b, const std::string& instruction);

}  // namespace sgflow::building
