// Instruction grounding (paper 004 Sec. IV): an instruction and the scene graph give the keyframes to
// drive to. The deterministic parser handles the linguistic categories of Table I (direct concepts,
// combinations, the same number in different lines, co-reference by first/middle/last, spatial
// relations such as a whole line or row, concepts with context, and refusals) in free phrasing; the LLM
// backend sends the paper's prompt (agent role, instruction, the scene graph's nodes) to an
// OpenAI-compatible endpoint and checks the keyframes it answers.
#pragma once

#include <chat_client.hpp>

#include "teach.hpp"

#include <string>
#include <vector>

namespace sgflow::vtr {

struct Grounding {
  bool ok = false;
  std::vector<int> keyframes;        // in instruction order
  std::vector<std::string> targets;  // what each keyframe stands for: "Plant 2 Keyframe 17", "start of Line 1", ...
  std::string status = "ok";         // the reason when not ok
};

Grounding ground(const std::string& instruction, const Map& map);

/// The paper's prompt: agent role, instruction, scene graph nodes.
std::string grounding_prompt(const std::string& instruction, const Map& map);
/// Parses an answer such as "Keyframe 3,92" (or "FAIL: ...") and checks the keyframes exist.
Grounding parse_grounding_answer(const std::string& answer, const Map& map);

/// The endpoint of the llm backend: the chat client shared by every LLM backend (stages/llm).
using LlmEndpoint = llm::Options;
/// Grounds through the endpoint; a transport error or an unusable answer is a refusal naming it.
Grounding ground_llm(const std::string& instruction, const Map& map, const LlmEndpoint& endpoint);

}  // namespace sgflow::vtr
