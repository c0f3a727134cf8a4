// planner.llm's core: the prompts of paper 000's eq. (1) and of replanning, sent through the shared chat
// client (stages/llm), and a parser that validates the reply against the scene (actions, arity, object
// names, relation words), so a malformed reply can be asked again with the error.
#pragma once

#include "symbolic.hpp"

#include <chat_client.hpp>

#include <string>
#include <vector>

namespace sgflow::planning {

struct LlmOptions {
  llm::Options client;   // the endpoint, shared with every LLM backend (stages/llm)
  int max_attempts = 3;  // a malformed reply is asked again with the error, this many tries in all
};

/// The system prompt (the output format and the vocabulary) and the user prompts of eq. (1)
/// (instruction T, detected objects F, observed relations R) and of replanning (plus the wrong results
/// and fail reasons of the failed validation).
std::string system_prompt();
std::string plan_prompt(const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed);
std::string replan_prompt(const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed,
                          const std::vector<Relation>& wrong_results, const std::vector<Relation>& fail_reasons);

struct ParsedReply {
  bool ok = false;
  std::vector<SubTask> subtasks;
  std::vector<Relation> goal;  // R*
  std::string error;           // what was wrong, naming the line
};

/// Parses "robot.pick_and_place("A", "B")" lines, each optionally followed by "expect: object.in("A",
/// "B"), ..." and one "goal: ..." line; checks actions (pick_and_place/2, open/1, close/1), names (objects
/// of the scene or "table") and relations (on, in, under, next_to).
ParsedReply parse_reply(const std::string& text, const std::vector<Object>& objects);

struct LlmPlanResult {
  Plan plan;
  int attempts = 0;
  std::string transcript;  // the exchange, for the log
};

/// Plans (or replans, with a failed validation's wrong results and fail reasons) through the endpoint.
LlmPlanResult plan_llm(const LlmOptions& o, const std::string& instruction, const std::vector<Object>& objects,
                       const std::vector<Relation>& observed, const std::vector<Relation>& wrong_results = {},
                       const std::vector<Relation>& fail_reasons = {});

}  // namespace sgflow::planning
