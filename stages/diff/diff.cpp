#include "diff.hpp"

#include "assignment.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <unordered_map>
#include <unordered_set>

namespace sgflow::diff {

namespace {

double dist(const msg::Vector3& a, const msg::Vector3& b) { return std::hypot(a.x - b.x, a.y - b.y, a.z - b.z); }

std::string sentence(const msg::Triplet& t, bool negated) {
  const std::string rel = t.relation == "next_to" ? "next to" : t.relation;
  return t.subject + (negated ? " is not " : " is ") + rel + " " + t.object;
}

struct PairHash {
  std::size_t operator()(const std::pair<std::string, std::string>& p) const noexcept {
    return std::hash<std::string>()(p.first) * 31U ^ std::hash<std::string>()(p.second);
  }
};

std::pair<std::string, std::string> unordered(const std::string& a, const std::string& b) { return a < b ? std::make_pair(a, b) : std::make_pair(b, a); }

}  // namespace

msg::RelationTensor tensor_of(const std::vector<msg::Triplet>& triplets, std::vector<std::string>& objects, std::vector<std::string>& relations) {
  std::unordered_map<std::string, std::uint32_t> oi, ri;
  for (std::size_t k = 0; k < objects.size(); ++k) oi.emplace(objects[k], static_cast<std::uint32_t>(k));
  for (std::size_t k = 0; k < relations.size(); ++k) ri.emplace(relations[k], static_cast<std::uint32_t>(k));
  auto index = [](std::unordered_map<std::string, std::uint32_t>& m, std::vector<std::string>& names, const std::string& n) {
    const auto [it, fresh] = m.try_emplace(n, static_cast<std::uint32_t>(names.size()));
    if (fresh) names.push_back(n);
    return it->second;
  };
  msg::RelationTensor t;
  std::set<std::tuple<std::uint32_t, std::uint32_t, std::uint32_t>> seen;
  for (const auto& tr : triplets) {
    const auto s = index(oi, objects, tr.subject);
    const auto r = index(ri, relations, tr.relation);
    const auto o = index(oi, objects, tr.object);
    seen.emplace(s, r, o);
  }
  t.entries.reserve(seen.size());
  for (const auto& [s, r, o] : seen) t.entries.push_back(msg::TensorEntry{s, r, o, 1});
  return t;
}

msg::RelationTensor difference(const msg::RelationTensor& e, const msg::RelationTensor& o) {
  msg::RelationTensor d;
  d.objects = e.objects;
  d.relations = e.relations;
  auto key = [](const msg::TensorEntry& x) { return std::make_tuple(x.subject, x.relation, x.object); };
  // Both are sorted: merge.
  std::size_t i = 0, j = 0;
  while (i < e.entries.size() || j < o.entries.size()) {
    if (j >= o.entries.size() || (i < e.entries.size() && key(e.entries[i]) < key(o.entries[j]))) {
      auto x = e.entries[i++];
      x.value = 1;
      d.entries.push_back(x);
    } else if (i >= e.entries.size() || key(o.entries[j]) < key(e.entries[i])) {
      auto x = o.entries[j++];
      x.value = -1;
      d.entries.push_back(x);
    } else {
      ++i;
      ++j;
    }
  }
  return d;
}

msg::ValidationReport validate(const msg::Expectation& ex, const msg::UnifiedSceneGraph& g, const Options& options) {
  msg::ValidationReport rep;
  rep.step = ex.step;
  rep.final_validation = ex.final_validation;

  // 1. Ground the plan's objects in G*: per class, minimum total distance.
  std::map<std::string, std::vector<std::size_t>> plan_by_class, nodes_by_class;
  for (std::size_t k = 0; k < ex.objects.size(); ++k) plan_by_class[ex.objects[k].class_name].push_back(k);
  for (std::size_t k = 0; k < g.nodes.size(); ++k) {
    if (plan_by_class.count(g.nodes[k].class_name)) nodes_by_class[g.nodes[k].class_name].push_back(k);
  }
  std::vector<int> node_of(ex.objects.size(), -1);
  constexpr double kFar = 1e6;
  for (const auto& [cls, rows] : plan_by_class) {
    const auto it = nodes_by_class.find(cls);
    if (it == nodes_by_class.end()) continue;
    const auto& cols = it->second;
    std::vector<double> cost(rows.size() * cols.size());
    for (std::size_t r = 0; r < rows.size(); ++r) {
      const auto& po = ex.objects[rows[r]];
      for (std::size_t c = 0; c < cols.size(); ++c) {
        const auto& n = g.nodes[cols[c]];
        double d = dist(po.position, n.position);
        if (po.name == ex.moved) d = std::min(d, dist(ex.moved_to, n.position));
        cost[r * cols.size() + c] = d > options.max_distance ? kFar + d : d;
      }
    }
    const auto match = vision::min_cost_assignment(cost, static_cast<int>(rows.size()), static_cast<int>(cols.size()));
    std::vector<char> used(cols.size(), 0);
    std::vector<std::size_t> left;  // rows with no node within max_distance
    for (std::size_t r = 0; r < rows.size(); ++r) {
      if (match[r] < 0 || cost[r * cols.size() + static_cast<std::size_t>(match[r])] >= kFar) {
        left.push_back(r);
        continue;
      }
      node_of[rows[r]] = static_cast<int>(cols[static_cast<std::size_t>(match[r])]);
      used[static_cast<std::size_t>(match[r])] = 1;
    }
    // An object that fell or was pushed far away is still the one of its class left over: the rows
    // without a near node take the remaining nodes of their class, nearest first.
    std::vector<std::size_t> free_cols;
    for (std::size_t c = 0; c < cols.size(); ++c) {
      if (!used[c]) free_cols.push_back(c);
    }
    if (!left.empty() && !free_cols.empty() && options.reassociate_far) {
      std::vector<double> c2(left.size() * free_cols.size());
      for (std::size_t a = 0; a < left.size(); ++a) {
        for (std::size_t b = 0; b < free_cols.size(); ++b) c2[a * free_cols.size() + b] = cost[left[a] * cols.size() + free_cols[b]] - kFar;
      }
      const auto m2 = vision::min_cost_assignment(c2, static_cast<int>(left.size()), static_cast<int>(free_cols.size()));
      for (std::size_t a = 0; a < left.size(); ++a) {
        if (m2[a] >= 0) node_of[rows[left[a]]] = static_cast<int>(cols[free_cols[static_cast<std::size_t>(m2[a])]]);
      }
    }
  }
  std::unordered_map<std::string, std::string> plan_name;  // G* node name -> plan name
  for (std::size_t k = 0; k < ex.objects.size(); ++k) {
    msg::SceneNode o = ex.objects[k];
    if (node_of[k] >= 0) {
      const auto& n = g.nodes[static_cast<std::size_t>(node_of[k])];
      plan_name.emplace(n.name, o.name);
      o.id = n.id;
      o.position = n.position;
      o.t_start = n.t_start;
      o.t_end = n.t_end;
      if (!n.attributes.empty()) o.attributes = n.attributes;
    } else {
      o.id = 0;
      rep.missing.push_back(o.name);
    }
    rep.objects.push_back(std::move(o));
  }

  // 2. The observed relations among the plan's objects, in its names.
  std::unordered_set<std::pair<std::string, std::string>, PairHash> pairs;
  for (const auto& e : ex.expected) pairs.insert(unordered(e.subject, e.object));
  std::vector<msg::Triplet> compared;
  for (const auto& e : g.edges) {
    const auto s = plan_name.find(e.subject);
    if (s == plan_name.end()) continue;
    const auto o = plan_name.find(e.object);
    if (o == plan_name.end()) continue;
    msg::Triplet t = e;
    t.subject = s->second;
    t.object = o->second;
    if (pairs.count(unordered(t.subject, t.object))) compared.push_back(t);
    rep.observed.push_back(std::move(t));
  }

  // 3. D = E - O over the union of objects and relation types; next_to is symmetric, so it is compared
  // with its two names in a fixed order.
  auto canonical = [](std::vector<msg::Triplet> v) {
    for (auto& t : v) {
      if (t.relation == "next_to" && t.object < t.subject) std::swap(t.subject, t.object);
    }
    return v;
  };
  const std::vector<msg::Triplet> expected_c = canonical(ex.expected);
  compared = canonical(compared);
  std::vector<std::string> objects, relations = {"on", "in", "under", "next_to"};
  msg::RelationTensor e = tensor_of(expected_c, objects, relations);
  msg::RelationTensor o = tensor_of(compared, objects, relations);
  e.objects = o.objects = objects;
  e.relations = o.relations = relations;
  rep.difference = difference(e, o);
  for (const auto& d : rep.difference.entries) {
    msg::Triplet t;
    t.subject = objects[d.subject];
    t.relation = relations[d.relation];
    t.object = objects[d.object];
    t.confidence = 1.0;
    if (d.value < 0) {
      for (const auto& c : compared) {
        if (c.subject == t.subject && c.relation == t.relation && c.object == t.object) t.confidence = c.confidence;
      }
      rep.sentences.push_back(sentence(t, false) + " (wrong result)");
      rep.wrong_results.push_back(std::move(t));
    } else {
      rep.sentences.push_back(sentence(t, true) + " (fail reason)");
      rep.fail_reasons.push_back(std::move(t));
    }
  }
  for (const auto& m : rep.missing) {
    bool matters = false;
    for (const auto& x : ex.expected) matters |= x.subject == m || x.object == m;
    if (matters) rep.sentences.push_back(m + " was not found in the scene graph");
  }
  rep.success = rep.wrong_results.empty() && rep.fail_reasons.empty();
  return rep;
}

}  // namespace sgflow::diff
