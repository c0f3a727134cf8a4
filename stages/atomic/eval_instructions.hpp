// The atomic planner's instruction sets (tasks/instructions.yaml, tasks/independent.yaml) and their
// scenes (tasks/scenes.yaml): readers, the judge's verdict on one plan, and the evaluation's table.
#pragma once

#include "atomic.hpp"
#include "atomic_judge.hpp"

#include <map>
#include <string>
#include <vector>

namespace sgflow::atomic {

struct InstructionItem {
  std::string text, kind, split;  // split: dev (odd line) or test (even line)
  std::vector<generated_judge::Predicate> goal;  // with "hand empty"; empty for a refusal
  std::string refuse;                            // "", "unreadable" or "impossible"
  std::vector<std::string> words;                // what an unreadable refusal must name
  std::vector<std::string> scenes;               // planned from each
  int line = 0;
};

/// Throw std::runtime_error naming FILE:LINE:COLUMN and what is wrong.
std::map<std::string, Scene> load_scenes(const std::string& path);
std::vector<InstructionItem> load_instruction_set(const std::string& path, const std::map<std::string, Scene>& scenes);

/// "" when the plan (or refusal) `p` for `it` from `start` is what the file asks, else why not.
std::string judge_instruction(const InstructionItem& it, const Scene& start, const AtomicPlan& p);

/// The plan of one front end: "language" (read_instruction), "template grammar" (parse_template), "do
/// nothing" (an empty plan but for putting down what the gripper holds), "refuse all".
AtomicPlan plan_with(const std::string& system, const Scene& s, const std::string& instruction);

/// Prints the table of each set; 1 on a file that cannot be read.
int eval_instruction_sets(const std::vector<std::string>& files, const std::string& scenes_file, int show_failures);

}  // namespace sgflow::atomic
