// Heuristic search over a ground PDDL task: greedy best-first search (lazy evaluation, preferred
// operators from the relaxed plan in a second queue, as in FF's helpful actions and LAMA's boosted dual
// queues) or weighted A*, both with the FF heuristic (a relaxed plan over h_add best supporters), or A*
// with h_max for a shortest plan; then the plan is shortened (cycles cut, actions the rest of the plan does
// not need removed, single actions moved where that lets more go).
#pragma once

#include "pddl.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace sgflow::pddl {

enum class SearchStatus { kSolved, kUnsolvable, kLimit };

struct SearchOptions {
  // kOptimal: A* with h_max (admissible, so the plan is shortest; slow on large tasks)
  enum class Algorithm { kGreedy, kWeightedAStar, kOptimal } algorithm = Algorithm::kGreedy;
  double weight = 1.0;          // weighted A*: f = g + weight * h
  double time_limit_s = 60.0;   // the whole search (0: none)
  std::int64_t max_expansions = 0;  // 0: none
  bool improve = false;         // after the first plan, weighted A* rounds (w = 5, 3, 2, 1.5, 1) bounded by its length
  double improve_time_s = 0.0;  // time allowed for the improvement rounds (0: a tenth of time_limit_s)
  // Seconds for shorten() on the first plan (0: only redundant actions removed).
  double shorten_time_s = 1.0;
};

struct SearchStats {
  std::int64_t expanded = 0;
  std::int64_t evaluated = 0;
  std::int64_t generated = 0;
  int initial_h = -1;
  double search_ms = 0;
  int first_plan_length = 0;
  int improvement_rounds = 0;
};

struct SearchResult {
  SearchStatus status = SearchStatus::kUnsolvable;
  std::vector<int> plan;  // indices into GroundTask::actions
  std::string reason;     // unsolvable or limit: why
  SearchStats stats;
};

SearchResult search(const GroundTask& task, const SearchOptions& options = {});

/// The fluent state after applying `plan` from the initial state; false if an action is not applicable.
bool simulate(const GroundTask& task, const std::vector<int>& plan, std::vector<char>* final_state = nullptr);

/// Removes actions whose removal keeps the plan valid (greedy action elimination).
std::vector<int> eliminate_redundant(const GroundTask& task, std::vector<int> plan);

/// Shortens a valid plan: cycles (a state visited twice) cut out, redundant actions removed, and single
/// actions moved to another place in the plan whenever the cycles the move leaves can be cut (then
/// redundant actions are removed again), until no move helps or `budget_s` seconds are spent (0: no limit).
std::vector<int> shorten(const GroundTask& task, std::vector<int> plan, double budget_s = 0);

/// Parse, ground and search in one call, with the timings `sgflow plan --stats` prints.
struct PlanOutcome {
  SearchStatus status = SearchStatus::kUnsolvable;
  std::vector<Step> plan;
  std::string reason;
  double parse_ms = 0, ground_ms = 0;
  std::size_t facts = 0, actions = 0;
  SearchStats stats;
};
PlanOutcome plan(const Domain& d, const Problem& p, const SearchOptions& options = {});

}  // namespace sgflow::pddl
