// The building judge (see judge.hpp). Only this header and the standard library: the class of an object
// is read from its id here, by the id convention of the graph's JSON form (the trailing _NUMBER dropped),
// without the world's code.
#include "judge.hpp"

#include <algorithm>
#include <cctype>
#include <functional>
#include <set>

namespace sgflow::building::judging {

namespace {

std::string class_of(const std::string& id) {
  const auto cut = id.find_last_of('_');
  if (cut == std::string::npos || cut + 1 == id.size()) return id;
  for (std::size_t k = cut + 1; k < id.size(); ++k)
    if (!std::isdigit(static_cast<unsigned char>(id[k]))) return id;
  return id.substr(0, cut);
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t k = 0; k < v.size(); ++k) s += (k ? ", " : "") + v[k];
  return s;
}

bool may_use(const Predicate& p, const std::string& object) {
  if (!p.objects.empty() && std::find(p.objects.begin(), p.objects.end(), object) == p.objects.end()) return false;
  return p.object_class.empty() || class_of(object) == p.object_class;
}

bool placed(const Predicate& p, const State& s, const std::string& object) {
  const auto it = s.where.find(object);
  return it != s.where.end() && std::find(p.places.begin(), p.places.end(), it->second) != p.places.end();
}

std::string value_of(const std::map<std::string, std::string>& m, const std::string& key) {
  const auto it = m.find(key);
  return it == m.end() ? "(absent)" : it->second;
}

}  // namespace

std::string describe(const Predicate& p) {
  if (!p.placement) return p.asset + " " + p.value;
  std::string what;
  if (p.objects.size() == 1) what = p.objects[0];
  else if (!p.objects.empty()) what = "one of " + joined(p.objects);
  else what = "some " + p.object_class;
  if (!p.objects.empty() && !p.object_class.empty() && p.objects.size() != 1) what += " (a " + p.object_class + ")";
  return what + " at " + (p.places.size() == 1 ? p.places[0] : "one of " + joined(p.places));
}

Verdict judge_goal(const State& initial, const State& final, const std::vector<Predicate>& goal) {
  if (goal.empty()) return {false, "the task has no goal predicate (the data is wrong)"};
  std::vector<const Predicate*> placements;
  std::set<std::string> named_assets;
  for (const auto& p : goal) {
    if (p.placement) {
      if (p.places.empty() || (p.objects.empty() && p.object_class.empty())) return {false, "malformed predicate: " + describe(p)};
      placements.push_back(&p);
      continue;
    }
    named_assets.insert(p.asset);
    if (value_of(final.assets, p.asset) != p.value)
      return {false, describe(p) + " does not hold: " + p.asset + " is " + value_of(final.assets, p.asset)};
  }
  // Placements need distinct objects: backtracking over the objects of the final state.
  std::set<std::string> used;
  std::function<bool(std::size_t)> match = [&](std::size_t k) -> bool {
    if (k == placements.size()) return true;
    for (const auto& [object, at] : final.where) {
      if (used.count(object) || !may_use(*placements[k], object) || !placed(*placements[k], final, object)) continue;
      used.insert(object);
      if (match(k + 1)) return true;
      used.erase(object);
    }
    return false;
  };
  if (!match(0)) {
    for (const Predicate* p : placements) {
      bool any = false;
      for (const auto& [object, at] : final.where) any = any || (may_use(*p, object) && placed(*p, final, object));
      if (!any) return {false, describe(*p) + " does not hold"};
    }
    return {false, "the placements " + std::to_string(placements.size()) + " need distinct objects and do not have them"};
  }
  // Side effects.
  for (const auto& [object, at] : initial.where) {
    const std::string now = value_of(final.where, object);
    if (now == at) continue;
    bool usable = false;
    for (const Predicate* p : placements) usable = usable || may_use(*p, object);
    if (!usable) return {false, object + " was moved from " + at + " to " + (now.empty() ? "the agent's hand" : now) + " (not asked)"};
  }
  // An openable asset may be opened or closed on the way only where a moved object was taken from or put.
  std::set<std::string> passed_through;
  for (const auto& [object, at] : initial.where) {
    const std::string now = value_of(final.where, object);
    if (now == at) continue;
    passed_through.insert(at);
    passed_through.insert(now);
  }
  for (const auto& [asset, state] : initial.assets) {
    if (named_assets.count(asset) || state.empty() || value_of(final.assets, asset) == state) continue;
    if (state == "on" || state == "off") return {false, asset + " was switched " + value_of(final.assets, asset) + " (not asked)"};
    if (!passed_through.count(asset)) return {false, asset + " was left " + value_of(final.assets, asset) + " (not asked, and nothing was taken from or put in it)"};
  }
  if (!final.holding.empty()) return {false, "the agent still holds " + final.holding};
  return {true, "ok"};
}

Verdict judge_untouched(const State& initial, const State& final) {
  for (const auto& [object, at] : initial.where)
    if (value_of(final.where, object) != at) return {false, object + " was moved from " + at + " to " + value_of(final.where, object) + " (nothing was to be done)"};
  for (const auto& [asset, state] : initial.assets)
    if (value_of(final.assets, asset) != state) return {false, asset + " is " + value_of(final.assets, asset) + ", was " + state + " (nothing was to be done)"};
  if (initial.holding != final.holding) return {false, "the agent's hand changed (nothing was to be done)"};
  return {true, "ok"};
}

const char* judge_name() { return "judge/judge.cpp"; }

}  // namespace sgflow::building::judging
