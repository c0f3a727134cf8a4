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
  } catch (const nlohmann::json::parse_error& e) {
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

std::vector<std::string> unmet(const Goals& g, int task, const FinalState& s) {
  std::vector<std::string> out;
  const auto it = g.tasks.find(task);
  if (it == g.tasks.end()) return {"the goal file defines no task #" + std::to_string(task)};
  std::vector<Predicate> all = it->second;
  all.insert(all.end(), g.always.begin(), g.always.end());
  for (const auto& p : all) {
    if (p.subject == "gripper") {
      if (s.holding != p.value) out.push_back("the gripper holds '" + s.holding + "', the goal says '" + p.value + "'");
      continue;
    }
    std::vector<std::string> subjects;
    if (!p.subject.empty()) {
      subjects.push_back(p.subject);
    } else {
      for (const auto& [id, t] : s.things) {
        if (matches(t, p.every)) subjects.push_back(id);
      }
    }
    for (const auto& id : subjects) {
      const auto t = s.things.find(id);
      if (t == s.things.end()) {
        out.push_back(id + " is not in the scene");
        continue;
      }
      const std::string v = value_of(t->second, p.property);
      if (v != p.value) out.push_back(id + "." + p.property + " is '" + v + "', the goal says '" + p.value + "'");
    }
  }
  return out;
}

}  // namespace sgflow::atomic::generated_judge
