#include "unify.hpp"

#include <algorithm>
#include <array>
#include <set>
#include <cmath>
#include <map>
#include <numeric>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

namespace sgflow::ergcn {

Graph redundant_graph(const msg::Tracks& last, const std::vector<msg::LocalSceneGraph>& frames, const std::vector<double>& times, int* unknown) {
  Graph g;
  for (const auto& t : last.tracks) {
    Node n;
    n.id = t.id;
    n.class_name = t.class_name;
    n.t_start = t.t_start;
    n.t_end = t.t_end;
    n.position = {t.position.x, t.position.y, t.position.z};
    n.truth = t.truth;
    n.attributes = t.attributes;
    g.nodes.push_back(n);
  }
  std::map<unsigned, bool> known;
  for (const auto& n : g.nodes) known[n.id] = true;
  auto id_of = [](const std::string& name) -> long {
    const auto hash = name.rfind('#');
    if (hash == std::string::npos) return -1;
    try {
      return std::stol(name.substr(hash + 1));
    } catch (const std::exception&) {
      return -1;
    }
  };
  int missing = 0;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    for (const auto& t : frames[f].triplets) {
      const long s = id_of(t.subject), o = id_of(t.object);
      const int r = relation_index(t.relation);
      if (s < 0 || o < 0 || r < 0 || !known.count(static_cast<unsigned>(s)) || !known.count(static_cast<unsigned>(o))) {
        ++missing;
        continue;
      }
      g.edges.push_back({static_cast<unsigned>(s), static_cast<unsigned>(o), r, f < times.size() ? times[f] : 0.0, t.confidence});
    }
  }
  if (unknown) *unknown = missing;
  g.pairs = candidate_pairs(g.nodes);
  return g;
}

std::vector<double> link_probabilities(const Model& model, const Graph& g) {
  if (g.pairs.empty()) return {};
  const Prepared p = prepare(g, model.classes(), model.config().subgraphs, /*members=*/false);
  const Eigen::MatrixXd e = model.embed(p);
  return model.probabilities(e, p.index_of_pair_s, p.index_of_pair_o, &p);
}

std::map<std::string, double> catalogue_sizes(const std::string& palette_file) {
  std::ifstream in(palette_file);
  if (!in) throw std::runtime_error(palette_file + ": cannot open the palette file");
  std::stringstream text;
  text << in.rdbuf();
  YAML::Node root;
  try {
    root = YAML::Load(text.str());
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(palette_file + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
  auto where = [&](const YAML::Node& n) { return palette_file + ":" + std::to_string(n.Mark().line + 1) + ": "; };
  if (!root.IsMap() || !root["classes"] || !root["classes"].IsSequence()) {
    throw std::runtime_error(palette_file + ":1: a palette file is a mapping with a `classes:` list");
  }
  std::map<std::string, double> sizes;
  for (const auto& c : root["classes"]) {
    if (!c.IsMap() || !c["size"]) continue;
    const std::string name = c["name"] && c["name"].IsScalar() ? c["name"].as<std::string>() : std::string();
    if (name.empty()) throw std::runtime_error(where(c) + "a class with a size needs a name");
    const YAML::Node size = c["size"];
    double x = 0, y = 0;
    try {
      if (!size.IsSequence() || size.size() != 3) throw YAML::Exception(size.Mark(), "");
      x = size[0].as<double>();
      y = size[1].as<double>();
    } catch (const YAML::Exception&) {
      throw std::runtime_error(where(size) + "class '" + name + "': size is [X, Y, Z] in metres");
    }
    if (!(x > 0 && y > 0 && x < 100 && y < 100)) throw std::runtime_error(where(size) + "class '" + name + "': sizes must be positive metres");
    if (!sizes.emplace(name, std::max(x, y)).second) throw std::runtime_error(where(c) + "class '" + name + "' is listed twice");
  }
  if (sizes.empty()) throw std::runtime_error(palette_file + ":1: no class has a `size:`");
  return sizes;
}

msg::UnifiedSceneGraph unify(const Graph& g, const std::vector<double>& prob, double threshold, double max_distance,
                             const std::map<std::string, double>& class_max_distance) {
  const std::size_t n = g.nodes.size();
  std::map<unsigned, std::size_t> index;
  for (std::size_t i = 0; i < n; ++i) index[g.nodes[i].id] = i;
  std::vector<std::size_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<double> link_conf(n, 1.0);
  std::vector<std::vector<std::size_t>> group_of(n);
  for (std::size_t i = 0; i < n; ++i) group_of[i] = {i};
  // Most likely pairs first, so the guard keeps the best-supported merges.
  std::vector<std::size_t> order(std::min(g.pairs.size(), prob.size()));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return prob[x] > prob[y]; });
  for (const std::size_t k : order) {
    if (!(prob[k] > threshold)) continue;
    const std::size_t a = find(index.at(g.pairs[k].s)), b = find(index.at(g.pairs[k].o));
    double limit = max_distance;
    if (const auto it = class_max_distance.find(g.nodes[a].class_name); it != class_max_distance.end()) limit = std::min(limit, it->second);
    if (a != b && std::isfinite(limit)) {
      bool close = true;
      for (std::size_t i : group_of[a]) {
        for (std::size_t j : group_of[b]) close = close && (g.nodes[i].position - g.nodes[j].position).norm() <= limit;
      }
      if (!close) continue;
    }
    if (a != b) {
      const std::size_t root = std::min(a, b), other = std::max(a, b);
      group_of[root].insert(group_of[root].end(), group_of[other].begin(), group_of[other].end());
      group_of[other].clear();
    }
    const double c = std::min({link_conf[a], link_conf[b], prob[k]});
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
    link_conf[find(a)] = c;
  }
  // Groups in the order of their smallest id; names class_k per class.
  std::map<std::size_t, std::vector<std::size_t>> groups;
  for (std::size_t i = 0; i < n; ++i) groups[find(i)].push_back(i);
  std::vector<std::vector<std::size_t>> ordered;
  for (auto& [root, members] : groups) ordered.push_back(members);
  auto min_id = [&](const std::vector<std::size_t>& m) {
    unsigned v = ~0U;
    for (const auto i : m) v = std::min(v, g.nodes[i].id);
    return v;
  };
  std::sort(ordered.begin(), ordered.end(), [&](const auto& a, const auto& b) { return min_id(a) < min_id(b); });
  msg::UnifiedSceneGraph out;
  std::map<std::string, int> per_class;
  std::vector<std::string> name_of(n);
  for (const auto& members : ordered) {
    const Node& first = g.nodes[members.front()];
    msg::SceneNode sn;
    sn.name = first.class_name + "_" + std::to_string(++per_class[first.class_name]);
    sn.id = min_id(members);
    sn.class_name = first.class_name;
    sn.t_start = 1e300;
    sn.t_end = -1e300;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    msg::MergeEntry me;
    me.node = sn.name;
    for (const auto i : members) {
      sn.t_start = std::min(sn.t_start, g.nodes[i].t_start);
      sn.t_end = std::max(sn.t_end, g.nodes[i].t_end);
      p += g.nodes[i].position;
      me.track_ids.push_back(g.nodes[i].id);
      name_of[i] = sn.name;
      sn.attributes.insert(sn.attributes.end(), g.nodes[i].attributes.begin(), g.nodes[i].attributes.end());
    }
    // One node per object: the states of all its tracks, once each.
    std::sort(sn.attributes.begin(), sn.attributes.end());
    sn.attributes.erase(std::unique(sn.attributes.begin(), sn.attributes.end()), sn.attributes.end());
    p /= static_cast<double>(members.size());
    sn.position = {p.x(), p.y(), p.z()};
    std::sort(me.track_ids.begin(), me.track_ids.end());
    me.confidence = members.size() > 1 ? link_conf[find(members.front())] : 1.0;
    out.nodes.push_back(std::move(sn));
    out.merges.push_back(std::move(me));
  }
  // Relations. The tabletop relation definitions make next_to exclusive of the vertical and containment
  // relations (on, in, under) between the same two objects, in either order (stages/sim/README.md,
  // "Relations (the ground truth)"). So per unordered pair of nodes the family seen in more frames wins: the frames with a
  // next_to in either direction against the frames with on, in or under in either direction (ties: the
  // larger summed confidence, then the vertical family). Within the winning family each ordered pair
  // keeps the relation seen in most of its frames. Without this a single frame's "in" (the open door
  // taken into the microwave's bounds) beat two frames of next_to from the other direction, and G* held
  // both.
  static constexpr int kNextTo = 1;
  struct Votes {
    int count = 0;
    double confidence = 0;
  };
  struct Family {
    std::set<double> frames;
    double confidence = 0;
  };
  std::map<std::pair<std::string, std::string>, std::map<int, Votes>> votes;
  std::map<std::pair<std::string, std::string>, std::array<Family, 2>> families;  // [0] vertical, [1] next_to; by unordered pair
  for (const auto& e : g.edges) {
    const auto si = index.find(e.subject), oi = index.find(e.object);
    if (si == index.end() || oi == index.end()) continue;
    const std::string& s = name_of[si->second];
    const std::string& o = name_of[oi->second];
    if (s == o) continue;
    auto& v = votes[{s, o}][e.relation];
    ++v.count;
    v.confidence += e.confidence;
    Family& f = families[std::minmax(s, o)][e.relation == kNextTo ? 1 : 0];
    f.frames.insert(e.t);
    f.confidence += e.confidence;
  }
  static const char* names[kBaseRelations] = {"on", "next_to", "in", "under"};
  for (auto& [pair, by_relation] : votes) {
    const auto& fam = families.at(std::minmax(pair.first, pair.second));
    const bool next_to_wins = fam[1].frames.size() != fam[0].frames.size() ? fam[1].frames.size() > fam[0].frames.size()
                                                                            : fam[1].confidence > fam[0].confidence;
    for (auto it = by_relation.begin(); it != by_relation.end();) {
      if ((it->first == kNextTo) != next_to_wins) it = by_relation.erase(it);
      else ++it;
    }
    if (by_relation.empty()) continue;
    const auto best = std::max_element(by_relation.begin(), by_relation.end(), [](const auto& a, const auto& b) {
      return a.second.count != b.second.count ? a.second.count < b.second.count : a.second.confidence < b.second.confidence;
    });
    out.edges.push_back({pair.first, names[best->first], pair.second, best->second.confidence / best->second.count});
  }
  return out;
}

}  // namespace sgflow::ergcn
