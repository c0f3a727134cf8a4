// The judge of `sgflow eval building`'s instruction set: decides success from a building's final state
// against a task's goal predicates written as data (../tasks/instructions.yaml). It shares no code with the
// instruction front end, the planners or the simulator (judge.cpp includes only this header and the
// standard library; it is built into sgflow_building_judge, which links nothing of sgflow_building_core;
// a test reads its #include lines). It never sees what the front end read: only plain states.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace sgflow::building::judging {

/// A building's state as the judge sees it.
struct State {
  std::map<std::string, std::string> where;   // object id -> the asset or room it is at ("" while held)
  std::map<std::string, std::string> assets;  // asset id -> "on"/"off" (switchable), "open"/"closed" (openable), "" (passive)
  std::string holding;                        // the object in the agent's hand, "" when none
};

/// One goal predicate.
///  - placement: an object, one of `objects` (when not empty) and of class `object_class` (when not
///    empty), is at one of `places`; the placements of one task are met by distinct objects;
///  - state: `asset` is `value` (on, off, open, closed).
struct Predicate {
  bool placement = true;
  std::vector<std::string> objects;
  std::string object_class;
  std::vector<std::string> places;
  std::string asset, value;
};

/// "apple_25 at table_2", "some book at one of chair_3, chair_9", "sink_18 on".
std::string describe(const Predicate& p);

struct Verdict {
  bool pass = false;
  std::string reason;  // "ok", or the first predicate that does not hold / the first side effect
};

/// A task with a goal: every predicate holds in `final` (placements by distinct objects), and nothing
/// else changed from `initial`: an object that no placement may use stays where it was, a switchable
/// asset no predicate names keeps its on/off state. Doors opened or closed on the way are means and are
/// not compared unless a predicate names them.
Verdict judge_goal(const State& initial, const State& final, const std::vector<Predicate>& goal);

/// A task whose right answer is a refusal or "not possible": nothing changed at all (no object moved,
/// no asset's state changed, the hand as it was).
Verdict judge_untouched(const State& initial, const State& final);

/// The name printed beside each figure.
const char* judge_name();

}  // namespace sgflow::building::judging
