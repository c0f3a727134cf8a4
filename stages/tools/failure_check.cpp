#include "failure_check.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <map>
#include <tuple>
#include <utility>
#include <vector>

namespace sgflow::tools {

namespace {

bool symmetric(const std::string& relation) { return relation == "next_to"; }

std::string line(char sign, const std::string& s, const std::string& r, const std::string& o) {
  if (symmetric(r) && o < s) return std::string(1, sign) + o + " " + r + " " + s;
  return std::string(1, sign) + s + " " + r + " " + o;
}

std::pair<std::string, std::string> pair_of(const std::string& a, const std::string& b) { return a < b ? std::make_pair(a, b) : std::make_pair(b, a); }

double horizontal(const msg::Vector3& a, const msg::Vector3& b) { return std::hypot(a.x - b.x, a.y - b.y); }

}  // namespace

FailureKey failure_key(const msg::ValidationReport& report) {
  FailureKey key;
  for (const auto& w : report.wrong_results) key.insert(line('-', w.subject, w.relation, w.object));
  for (const auto& f : report.fail_reasons) key.insert(line('+', f.subject, f.relation, f.object));
  return key;
}

void add_bindings(const msg::ActionResult& result, Bindings& bindings) {
  if (result.resolved.size() != result.arguments.size()) return;
  for (std::size_t i = 0; i < result.arguments.size(); ++i) {
    if (result.arguments[i] == "table") continue;
    // The newest action says which name an object goes by: an older name of it (perception had split
    // the object in two) no longer binds it.
    for (auto it = bindings.begin(); it != bindings.end();) {
      it = it->second == result.resolved[i] && it->first != result.arguments[i] ? bindings.erase(it) : std::next(it);
    }
    bindings[result.arguments[i]] = result.resolved[i];
  }
}

FailureKey true_failures(const msg::Expectation& expected, const msg::UnifiedSceneGraph& before, const msg::UnifiedSceneGraph& after,
                         const Bindings& acted_on) {
  std::map<std::string, std::string> plan_of;  // simulator name -> plan name
  std::vector<char> bound_plan(expected.objects.size(), 0), bound_sim(before.nodes.size(), 0);
  // First what the world acted on, where that object is of the plan object's class.
  for (std::size_t p = 0; p < expected.objects.size(); ++p) {
    const auto a = acted_on.find(expected.objects[p].name);
    if (a == acted_on.end()) continue;
    for (std::size_t s = 0; s < before.nodes.size(); ++s) {
      if (bound_sim[s] || before.nodes[s].name != a->second || before.nodes[s].class_name != expected.objects[p].class_name) continue;
      bound_plan[p] = bound_sim[s] = 1;
      plan_of[before.nodes[s].name] = expected.objects[p].name;
    }
  }
  // Then every other (plan object, simulator object of its class) pair by distance in `before`, nearest
  // first, each object used once. Horizontal distance: a perceived centre's height depends on how much
  // of the object the views saw, its footprint much less.
  std::vector<std::tuple<double, std::size_t, std::size_t>> candidates;
  for (std::size_t p = 0; p < expected.objects.size(); ++p) {
    if (bound_plan[p]) continue;
    for (std::size_t s = 0; s < before.nodes.size(); ++s) {
      if (bound_sim[s] || before.nodes[s].class_name != expected.objects[p].class_name) continue;
      candidates.emplace_back(horizontal(expected.objects[p].position, before.nodes[s].position), p, s);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  for (const auto& [d, p, s] : candidates) {
    if (bound_plan[p] || bound_sim[s]) continue;
    bound_plan[p] = bound_sim[s] = 1;
    plan_of[before.nodes[s].name] = expected.objects[p].name;
  }

  // The pairs the expectation speaks about, and what it expects of them.
  std::set<std::pair<std::string, std::string>> pairs;
  FailureKey expected_lines;
  for (const auto& t : expected.expected) {
    pairs.insert(pair_of(t.subject, t.object));
    expected_lines.insert(line('+', t.subject, t.relation, t.object));
  }
  // What holds among them, in plan names. An object bound but gone from `after` (it cannot leave the
  // simulator) takes part in nothing.
  FailureKey holding;
  for (const auto& e : after.edges) {
    const auto s = plan_of.find(e.subject), o = plan_of.find(e.object);
    if (s == plan_of.end() || o == plan_of.end()) continue;
    if (!pairs.count(pair_of(s->second, o->second))) continue;
    holding.insert(line('+', s->second, e.relation, o->second));
  }
  FailureKey report;
  for (const auto& x : expected_lines) {
    if (!holding.count(x)) report.insert(x);  // expected, does not hold: a fail reason
  }
  for (const auto& x : holding) {
    if (!expected_lines.count(x)) report.insert("-" + x.substr(1));  // holds, not expected: a wrong result
  }
  return report;
}

}  // namespace sgflow::tools
