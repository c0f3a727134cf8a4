// The independent judge (see judge.hpp): final world state against the task data's goal predicates.
#include "judge.hpp"

#include <set>

namespace sgflow::functional::judging {

namespace {

std::string node_of(const std::string& key) { return key.substr(0, key.find('.')); }
std::string attribute_of(const std::string& key) {
  const auto dot = key.find('.');
  return dot == std::string::npos ? std::string() : key.substr(dot + 1);
}
bool visible(const std::string& key) {
  const std::string a = attribute_of(key);
  return a == "power" || a == "door" || a == "running";
}
std::string value_in(const State& s, const std::string& key) {
  const auto it = s.find(key);
  return it == s.end() ? std::string() : it->second;
}

// "burner@front_left.power": the burner whose place in the final state is front_left.
std::string resolve(const State& s, const std::string& key) {
  const auto at = key.find('@'), dot = key.find('.');
  if (at == std::string::npos || dot == std::string::npos || dot < at) return key;
  const std::string cls = key.substr(0, at), place = key.substr(at + 1, dot - at - 1);
  for (const auto& [k, v] : s)
    if (v == place && k.rfind(cls + "_", 0) == 0 && attribute_of(k) == "place") return node_of(k) + key.substr(dot);
  return key;
}

}  // namespace

const char* judge_name() { return "judge.cpp: final world state vs the data's goal predicates"; }

Verdict judge_goal(const State& initial, const State& final, const std::vector<Predicate>& goal) {
  Verdict v;
  if (goal.empty()) {
    v.reason = "the task names no goal predicate";
    return v;
  }
  std::set<std::string> named;
  for (const auto& p : goal) {
    const std::string key = resolve(final, p.key);
    named.insert(node_of(key));
    const std::string have = value_in(final, key);
    if (have.empty()) {
      v.reason = p.key + " is not a state of this world";
      return v;
    }
    if (have != p.value) {
      v.reason = key + " is " + have + ", not " + p.value;
      return v;
    }
  }
  for (const auto& [key, value] : final) {
    if (!visible(key) || named.count(node_of(key))) continue;
    const std::string before = value_in(initial, key);
    if (before != value) {
      v.reason = "side effect: " + key + " went from " + before + " to " + value;
      return v;
    }
  }
  v.pass = true;
  v.reason = "ok";
  return v;
}

Verdict judge_untouched(const State& initial, const State& final, const std::vector<Predicate>& asked) {
  Verdict v;
  for (const auto& [key, value] : final) {
    if (!visible(key)) continue;
    const std::string before = value_in(initial, key);
    if (before != value) {
      v.reason = "changed: " + key + " went from " + before + " to " + value;
      return v;
    }
  }
  for (const auto& p : asked)
    if (const std::string key = resolve(final, p.key); !value_in(final, key).empty() && value_in(final, key) == p.value && value_in(initial, key) != p.value) {
      v.reason = p.key + " reached " + p.value + ": the task was possible";
      return v;
    }
  v.pass = true;
  v.reason = "ok";
  return v;
}

}  // namespace sgflow::functional::judging
