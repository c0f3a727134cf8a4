// The instruction set of `sgflow eval building` (../tasks/instructions.yaml): one task per line, the
// building it runs on, and its goal predicates as data for the judge, or the refusal / "not possible" the
// task expects. Split by a fixed rule: a task on an odd line of the file is dev, on an even line test.
#pragma once

#include "judge.hpp"

#include <map>
#include <string>
#include <vector>

namespace sgflow::building::judging {

struct TaskSpec {
  std::string text;
  std::string building;            // a name of TaskSet::buildings
  std::vector<Predicate> goal;     // empty for refusals and infeasible tasks
  bool refuse = false;             // it cannot be read or grounded: a refusal is right
  bool infeasible = false;         // it can be read, nothing in the building can do it: "not possible" is right
  std::vector<std::string> unread; // refusals: words the refusal must name
  std::string kind;                // plain, paraphrase, negation, opposite, relational, multi, refuse, infeasible
  int line = 0;
  std::string split;               // dev (odd line) or test (even line)
};

struct TaskSet {
  std::map<std::string, std::string> buildings;  // name -> graph JSON path, relative to the project root
  std::vector<TaskSpec> tasks;
};

/// Reads the file; every error names FILE:LINE:COL ("tasks.yaml:12:5: unknown key 'gaol'").
TaskSet load_tasks(const std::string& path);
/// The same from text (`source` names it in errors).
TaskSet parse_tasks(const std::string& yaml, const std::string& source);

}  // namespace sgflow::building::judging
