// planner.llm's core: an OpenAI-compatible chat-completions client (llama.cpp server, Ollama, vLLM) over
// plain HTTP/1.1, the prompts of paper 000's eq. (1) and of replanning, and a parser that validates the
// reply against the scene (actions, arity, object names, relation words), so a malformed reply can be
// asked again with the error.
#pragma once

#include "symbolic.hpp"

#include <string>
#include <vector>

namespace sgflow::planning {

struct HttpResponse {
  int status = 0;          // HTTP status; 0 when no response came
  std::string body;
  std::string error;       // transport error: refused, timed out, malformed response
};

/// POSTs `body` (JSON) to an http:// URL with bounded connect and reply times.
HttpResponse http_post(const std::string& url, const std::string& body, double connect_timeout_s, double timeout_s,
                       const std::string& api_key = "");

struct LlmOptions {
  std::string url = "http://127.0.0.1:8080/v1/chat/completions";
  std::string model = "default";
  std::string api_key;           // sent as a Bearer token when set
  double connect_timeout_s = 2;
  double timeout_s = 60;
  int max_attempts = 3;          // a malformed reply is asked again with the error, this many tries in all
  double temperature = 0;
};

struct ChatMessage {
  std::string role;  // system, user, assistant
  std::string content;
};

/// One chat completion: the assistant's text, or "" with `error` set.
std::string chat(const LlmOptions& o, const std::vector<ChatMessage>& messages, std::string& error);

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
