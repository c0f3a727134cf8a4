#include "llm_planner.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <regex>
#include <set>
#include <sstream>

namespace sgflow::planning {

using Clock = std::chrono::steady_clock;

namespace {

std::string relations_text(const std::vector<Relation>& rs) {
  std::string s;
  for (const auto& r : rs) s += (s.empty() ? "" : ", ") + relation_text(r);
  return s.empty() ? "(none)" : s;
}

std::string objects_text(const std::vector<Object>& objects) {
  std::string s;
  for (const auto& o : objects) s += (s.empty() ? "" : ", ") + o.name;
  return s;
}

}  // namespace

std::string system_prompt() {
  return "You are the task planner of a robot arm at a table. Decompose the instruction into sub-tasks the robot can execute, each with "
         "the object relations expected after it, and the relations expected at the end.\n"
         "Actions: robot.pick_and_place(\"A\", \"B\") puts object A on or in B (B may be \"table\"); robot.open(\"A\") and "
         "robot.close(\"A\") operate a door (the microwave's door must be open to put something in it).\n"
         "Relations: object.on(\"A\", \"B\"), object.in(\"A\", \"B\"), object.under(\"A\", \"B\"), object.next_to(\"A\", \"B\").\n"
         "Use only the object names listed. Answer with nothing but lines of this form:\n"
         "robot.pick_and_place(\"kiwi_1\", \"bowl_1\")\n"
         "expect: object.in(\"kiwi_1\", \"bowl_1\")\n"
         "goal: object.in(\"kiwi_1\", \"bowl_1\")\n"
         "One robot line per sub-task, each followed by its expect line; one goal line at the end.";
}

std::string plan_prompt(const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed) {
  return "Instruction: " + instruction + "\nDetected objects: " + objects_text(objects) + "\nObserved relations: " + relations_text(observed) + "\n";
}

std::string replan_prompt(const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed,
                          const std::vector<Relation>& wrong_results, const std::vector<Relation>& fail_reasons) {
  std::string s = "The last sub-task failed.\n";
  for (const auto& w : wrong_results) s += "Wrong result: " + relation_sentence(w) + ".\n";
  for (const auto& f : fail_reasons) s += "Fail reason: " + relation_sentence(f, true) + ".\n";
  return s + "Plan again from the current scene.\n" + plan_prompt(instruction, objects, observed);
}

ParsedReply parse_reply(const std::string& text, const std::vector<Object>& objects) {
  ParsedReply out;
  std::set<std::string> names{"table"};
  for (const auto& o : objects) names.insert(o.name);
  static const std::regex call(R"(^\s*(?:[-*]\s*|\d+[.):]\s*|T\d+\s*[:=]?\s*)?(robot|object)\.([a-z_]+)\s*\(([^)]*)\)\s*$)");
  static const std::regex arg(R"(\s*["']([^"']+)["']\s*)");
  static const std::set<std::string> relations = {"on", "in", "under", "next_to"};
  auto parse_call = [&](const std::string& s, std::string& kind, std::string& name, std::vector<std::string>& args, std::string& err) {
    std::smatch m;
    if (!std::regex_match(s, m, call)) {
      err = "'" + s + "' is not robot.action(\"A\", ...) or object.relation(\"A\", \"B\")";
      return false;
    }
    kind = m[1];
    name = m[2];
    args.clear();
    std::string list = m[3];
    std::stringstream ss(list);
    std::string piece;
    while (std::getline(ss, piece, ',')) {
      std::smatch a;
      if (!std::regex_match(piece, a, arg)) {
        err = "argument '" + piece + "' of '" + s + "' is not a quoted name";
        return false;
      }
      if (!names.count(a[1])) {
        err = "'" + std::string(a[1]) + "' in '" + s + "' is not a detected object (objects: " + objects_text(objects) + ")";
        return false;
      }
      args.push_back(a[1]);
    }
    return true;
  };
  auto relations_of = [&](const std::string& rest, std::vector<Relation>& into, int line) {
    // object.x("A", "B"), object.y(...): split at "), " boundaries.
    std::string r = rest;
    std::size_t start = 0;
    while (start < r.size()) {
      const auto close = r.find(')', start);
      if (close == std::string::npos) {
        if (r.find_first_not_of(" ,.;\t", start) != std::string::npos) {
          out.error = "line " + std::to_string(line) + ": unterminated relation '" + r.substr(start) + "'";
          return false;
        }
        break;
      }
      std::string one = r.substr(start, close + 1 - start);
      one.erase(0, one.find_first_not_of(" ,;\t"));
      std::string kind, name, err;
      std::vector<std::string> args;
      if (!parse_call(one, kind, name, args, err)) {
        out.error = "line " + std::to_string(line) + ": " + err;
        return false;
      }
      if (kind != "object" || !relations.count(name) || args.size() != 2) {
        out.error = "line " + std::to_string(line) + ": '" + one + "' is not a relation object.on/in/under/next_to(\"A\", \"B\")";
        return false;
      }
      into.push_back({args[0], name, args[1]});
      start = close + 1;
    }
    return true;
  };
  std::istringstream in(text);
  std::string line;
  int no = 0;
  bool goal_seen = false;
  while (std::getline(in, line)) {
    ++no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto b = line.find_first_not_of(" \t`");
    if (b == std::string::npos) continue;
    std::string l = line.substr(b);
    while (!l.empty() && (l.back() == '`' || l.back() == ' ')) l.pop_back();
    std::string lower = l;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (lower.rfind("expect:", 0) == 0 || lower.rfind("expected:", 0) == 0) {
      if (out.subtasks.empty()) {
        out.error = "line " + std::to_string(no) + ": an expect line before any robot line";
        return out;
      }
      if (!relations_of(l.substr(l.find(':') + 1), out.subtasks.back().expected, no)) return out;
      continue;
    }
    if (lower.rfind("goal:", 0) == 0 || lower.rfind("r*:", 0) == 0) {
      if (!relations_of(l.substr(l.find(':') + 1), out.goal, no)) return out;
      goal_seen = true;
      continue;
    }
    if (lower.find("robot.") == std::string::npos) {
      out.error = "line " + std::to_string(no) + ": '" + l + "' is neither a robot line, an expect line nor the goal line";
      return out;
    }
    std::string kind, name, err;
    std::vector<std::string> args;
    if (!parse_call(l, kind, name, args, err)) {
      out.error = "line " + std::to_string(no) + ": " + err;
      return out;
    }
    const std::size_t want = name == "pick_and_place" ? 2 : (name == "open" || name == "close") ? 1 : 0;
    if (want == 0) {
      out.error = "line " + std::to_string(no) + ": unknown action '" + name + "' (pick_and_place, open, close)";
      return out;
    }
    if (args.size() != want) {
      out.error = "line " + std::to_string(no) + ": " + name + " takes " + std::to_string(want) + " argument(s), got " + std::to_string(args.size());
      return out;
    }
    SubTask st;
    st.action = name;
    st.arguments = args;
    out.subtasks.push_back(std::move(st));
  }
  if (!goal_seen) {
    out.error = "no goal line (goal: object.rel(\"A\", \"B\"), ...)";
    return out;
  }
  out.goal = with_derived_under(out.goal);
  out.ok = true;
  return out;
}

LlmPlanResult plan_llm(const LlmOptions& o, const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed,
                       const std::vector<Relation>& wrong_results, const std::vector<Relation>& fail_reasons) {
  const auto t0 = Clock::now();
  LlmPlanResult out;
  std::vector<llm::ChatMessage> messages = {{"system", system_prompt()},
                                       {"user", wrong_results.empty() && fail_reasons.empty()
                                                    ? plan_prompt(instruction, objects, observed)
                                                    : replan_prompt(instruction, objects, observed, wrong_results, fail_reasons)}};
  out.plan.status = PlanStatus::kBackendError;  // until a reply parses
  for (int attempt = 1; attempt <= std::max(1, o.max_attempts); ++attempt) {
    out.attempts = attempt;
    const llm::Reply r = llm::chat(o.client, messages);
    if (!r.error.empty()) {
      out.plan.reason = r.error;
      break;  // the client has retried what can be retried: the endpoint is down or too slow
    }
    const std::string& reply = r.text;
    out.transcript += "reply " + std::to_string(attempt) + ":\n" + reply + "\n";
    const ParsedReply p = parse_reply(reply, objects);
    if (p.ok) {
      out.plan.status = p.subtasks.empty() ? PlanStatus::kAlreadySatisfied : PlanStatus::kOk;
      out.plan.subtasks = p.subtasks;
      out.plan.goal = p.goal;
      out.plan.reason.clear();
      break;
    }
    out.plan.reason = "the LLM's reply was malformed after " + std::to_string(attempt) + " attempt(s): " + p.error;
    messages.push_back({"assistant", reply});
    messages.push_back({"user", "Your answer could not be used: " + p.error + ". Answer again, only in the required format."});
  }
  out.plan.planning_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return out;
}

}  // namespace sgflow::planning
