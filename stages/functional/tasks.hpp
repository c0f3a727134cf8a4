// Evaluation tasks as data (tasks/instructions.yaml): one instruction per line with the goal predicates
// the judge checks, or `refuse: true` (the instruction cannot be read or grounded) or `infeasible: true`
// (it can be read, but nothing in the kitchen can do it). Split by a fixed rule: an item on an odd line
// of the file is dev, on an even line test.
#pragma once

#include "judge.hpp"

#include <string>
#include <vector>

namespace sgflow::functional {

struct Task {
  std::string text;
  std::vector<judging::Predicate> goal;  // the asked state (also given for infeasible tasks)
  bool refuse = false, infeasible = false;
  std::string kind;   // plain, negation, opposite, paraphrase, refuse, infeasible
  int line = 0;       // 1-based line in the file
  std::string split;  // "dev" (odd line) or "test" (even line)
};

/// Loads the tasks; throws std::runtime_error naming FILE:LINE:COL on anything malformed (no yaml-cpp
/// exception escapes).
std::vector<Task> load_tasks(const std::string& path);
/// The same from text; `name` stands for the file in messages.
std::vector<Task> parse_tasks(const std::string& yaml, const std::string& name);

}  // namespace sgflow::functional
