#include "goal_check.hpp"

#include <algorithm>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

namespace sgflow::tools {

bool goal_done(const tabletop::Scene& scene, const msg::UnifiedSceneGraph& truth) {
  std::set<std::tuple<std::string, std::string, std::string>> rel;
  for (const auto& e : truth.edges) rel.emplace(e.subject, e.relation, e.object);
  std::map<std::string, std::string> label_of;
  for (const auto& n : truth.nodes) label_of[n.name] = n.class_name;
  std::vector<std::string> names;
  for (const auto& g : scene.task.goal) {
    for (const auto* n : {&g.subject, &g.object}) {
      if (std::find(names.begin(), names.end(), *n) == names.end()) names.push_back(*n);
    }
  }
  // Candidate images: every same-class object of the scene for each goal object; try the assignments.
  std::vector<std::vector<std::string>> cands;
  for (const auto& n : names) {
    std::vector<std::string> c;
    for (const auto& [m, l] : label_of) {
      if (l == label_of[n]) c.push_back(m);
    }
    cands.push_back(c);
  }
  std::vector<std::string> pick(names.size());
  std::function<bool(std::size_t)> rec = [&](std::size_t i) -> bool {
    if (i == names.size()) {
      std::map<std::string, std::string> m;
      for (std::size_t k = 0; k < names.size(); ++k) m[names[k]] = pick[k];
      for (const auto& g : scene.task.goal) {
        if (!rel.count({m[g.subject], g.relation, m[g.object]})) return false;
      }
      return true;
    }
    for (const auto& c : cands[i]) {
      if (std::find(pick.begin(), pick.begin() + static_cast<long>(i), c) != pick.begin() + static_cast<long>(i)) continue;
      pick[i] = c;
      if (rec(i + 1)) return true;
    }
    return false;
  };
  return rec(0);
}

}  // namespace sgflow::tools
