// See atomic_judge.hpp. Only the standard library and the JSON reader.
#include "atomic_judge.hpp"

#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>
#include <stdexcept>

namespace sgflow::atomic::generated_judge {

namespace {

std::string value_of(const Thing& t, const std::string& property) {
  if (property == "on") return t.on;
  if (property == "content") return t.content;
  if (property == "clean") return t.clean ? "true" : "false";
  return "?";
}

bool matches(const Thing& t, const std::string& every) {
  const auto space = every.find(' ');
  if (space == std::string::npos) return t.category == every;
  return t.color == every.substr(0, space) && t.category == every.substr(space + 1);
}

Predicate predicate(const nlohmann::json& e, const std::string& path, const std::string& where) {
  auto bad = [&](const std::string& what) { return std::runtime_error(path + ": " + where + ": " + what); };
  if (!e.is_object()) throw bad("expected {subject|every, property, value}");
  Predicate p;
  for (const char* k : {"property", "value"}) {
    if (!e.contains(k) || !e[k].is_string()) throw bad(std::string("'") + k + "' must be a string");
  }
  p.property = e["property"];
  p.value = e["value"];
  if (e.contains("subject") == e.contains("every")) throw bad("exactly one of 'subject' and 'every'");
  if (e.contains("subject")) {
    if (!e["subject"].is_string()) throw bad("'subject' must be a string");
    p.subject = e["subject"];
  } else {
    if (!e["every"].is_string()) throw bad("'every' must be a string");
    p.every = e["every"];
  }
  if (p.subject == "gripper" ? p.property != "holding" : (p.property != "on" && p.property != "content" && p.property != "clean")) {
    throw bad("property '" + p.property + "' (things: on, content, clean; the gripper: holding)");
  }
  return p;
}

}  // namespace

Goals load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot be read (the goal file)");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for a number no double holds
    throw std::runtime_error(path + ": not JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("tasks") || !j["tasks"].is_object()) throw std::runtime_error(path + ": tasks: expected an object of task numbers");
  Goals g;
  for (const auto& [k, list] : j["tasks"].items()) {
    std::size_t used = 0;
    int task = 0;
    try {
      task = std::stoi(k, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != k.size() || k.empty()) throw std::runtime_error(path + ": tasks." + k + ": a task is named by its number");
    if (!list.is_array() || list.empty()) throw std::runtime_error(path + ": tasks." + k + ": expected a list of predicates");
    for (std::size_t q = 0; q < list.size(); ++q) g.tasks[task].push_back(predicate(list[q], path, "tasks." + k + "[" + std::to_string(q) + "]"));
  }
  if (j.contains("always")) {
    if (!j["always"].is_array()) throw std::runtime_error(path + ": always: expected a list of predicates");
    for (std::size_t q = 0; q < j["always"].size(); ++q) g.always.push_back(predicate(j["always"][q], path, "always[" + std::to_string(q) + "]"));
  }
  return g;
}

namespace {

void check(const Predicate& p, const FinalState& start, const FinalState& s, std::vector<std::string>& out) {
  if (p.subject == "gripper") {
    const bool equal = s.holding == p.value;
    if (equal == p.negated) out.push_back("the gripper holds '" + s.holding + "', the goal says " + (p.negated ? "not " : "") + "'" + p.value + "'");
    return;
  }
  std::vector<std::string> subjects;
  if (!p.subject.empty()) {
    subjects.push_back(p.subject);
  } else {
    for (const auto& [id, t] : s.things) {
      if (matches(t, p.every) && !p.except.count(id)) subjects.push_back(id);
    }
    if (subjects.empty()) {  // a goal over nothing is not met: "every grene fruit" must not pass by typo
      out.push_back("no " + p.every + " in the scene for '" + p.every + "' to be about");
      return;
    }
  }
  for (const auto& id : subjects) {
    const auto t = s.things.find(id);
    if (t == s.things.end()) {
      out.push_back(id + " is not in the scene");
      continue;
    }
    if (p.unchanged) {
      const auto t0 = start.things.find(id);
      if (t0 == start.things.end()) {
        out.push_back(id + " was not in the start state");
        continue;
      }
      for (const char* prop : {"on", "content", "clean"}) {
        const std::string a = value_of(t0->second, prop), b = value_of(t->second, prop);
        if (a != b) out.push_back(id + "." + prop + " changed from '" + a + "' to '" + b + "', the goal says unchanged");
      }
      continue;
    }
    const std::string v = value_of(t->second, p.property);
    if ((v == p.value) == p.negated) out.push_back(id + "." + p.property + " is '" + v + "', the goal says " + (p.negated ? "not " : "") + "'" + p.value + "'");
  }
}

}  // namespace

std::vector<std::string> unmet(const Goals& g, int task, const FinalState& s) {
  const auto it = g.tasks.find(task);
  if (it == g.tasks.end()) return {"the goal file defines no task #" + std::to_string(task)};
  std::vector<Predicate> all = it->second;
  all.insert(all.end(), g.always.begin(), g.always.end());
  return unmet(all, s, s);
}

std::vector<std::string> unmet(const std::vector<Predicate>& predicates, const FinalState& start, const FinalState& end) {
  std::vector<std::string> out;
  for (const auto& p : predicates) check(p, start, end, out);
  return out;
}

Predicate parse_predicate(const std::string& text) {
  std::vector<std::string> w;
  {
    std::istringstream in(text);
    for (std::string x; in >> x;) w.push_back(x);
  }
  auto bad = [&](const std::string& what) { return std::invalid_argument("goal '" + text + "': " + what); };
  Predicate p;
  if (w.size() == 2 && w[0] == "hand" && w[1] == "empty") {
    p.subject = "gripper";
    p.property = "holding";
    return p;
  }
  std::size_t k = 0;
  if (k < w.size() && w[k] == "every") {
    ++k;
    if (k + 1 < w.size() && (w[k + 1] == "fruit" || w[k + 1] == "container" || w[k + 1] == "tool" || w[k + 1] == "surface")) {
      p.every = w[k] + " " + w[k + 1];  // colour and category
      k += 2;
    } else if (k < w.size()) {
      p.every = w[k++];
    }
    if (p.every.empty()) throw bad("'every' names no category");
  } else if (k < w.size()) {
    p.subject = w[k++];
  }
  if (p.subject.empty() && p.every.empty()) throw bad("empty");
  if (k < w.size() && w[k] == "unchanged" && k + 1 == w.size() && !p.subject.empty()) {
    p.unchanged = true;
    return p;
  }
  if (k < w.size() && w[k] == "not") {
    p.negated = true;
    ++k;
  }
  const std::string prop = k < w.size() ? w[k++] : "";
  if (prop == "clean" || prop == "dirty") {
    p.property = "clean";
    p.value = prop == "clean" ? "true" : "false";
  } else if (prop == "on") {
    if (k >= w.size()) throw bad("'on' names no place");
    p.property = "on";
    p.value = w[k++];
  } else if (prop == "content") {
    if (k >= w.size() || (w[k] != "water" && w[k] != "empty")) throw bad("'content' is followed by water or empty");
    p.property = "content";
    p.value = w[k++] == "water" ? "water" : "";
  } else {
    throw bad("expected on PLACE, content water|empty, clean, dirty or unchanged after the subject, not '" + prop + "'");
  }
  if (k < w.size() && w[k] == "except") {
    if (p.every.empty()) throw bad("'except' only follows 'every'");
    for (++k; k < w.size(); ++k) p.except.insert(w[k]);
    if (p.except.empty()) throw bad("'except' names nothing");
  }
  if (k != w.size()) throw bad("unexpected '" + w[k] + "'");
  return p;
}

}  // namespace sgflow::atomic::generated_judge
