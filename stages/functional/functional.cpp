#include "functional.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

namespace sgflow::functional {

const std::vector<std::string>& spatial_relations() {
  static const std::vector<std::string> r = {"left", "right", "front", "back", "higher", "lower", "near", "far", "touching"};
  return r;
}
const std::vector<std::string>& functional_relations() {
  static const std::vector<std::string> r = {"open_or_close", "adjust", "control", "activate", "power_by", "pair_with"};
  return r;
}

const Node* Graph::node(const std::string& id) const {
  for (const auto& n : nodes)
    if (n.id == id) return &n;
  return nullptr;
}

const Hypothesis* Graph::hypothesis(const std::string& relation, const std::string& to) const {
  for (const auto& h : hypotheses)
    if (h.relation == relation && h.to == to) return &h;
  return nullptr;
}

std::string Graph::source(const std::string& relation, const std::string& to) const {
  for (const auto& e : functional)
    if (e.relation == relation && e.to == to) return e.from;
  return "";
}

msg::FunctionalGraph graph_message(const Graph& g) {
  msg::FunctionalGraph m;
  m.nodes = static_cast<std::uint32_t>(g.nodes.size());
  m.spatial_edges = static_cast<std::uint32_t>(g.spatial.size());
  m.functional_edges = static_cast<std::uint32_t>(g.functional.size());
  m.json = to_json(g);
  return m;
}

std::string to_json(const Graph& g) {
  nlohmann::json j;
  j["nodes"] = nlohmann::json::array();
  for (const auto& n : g.nodes) j["nodes"].push_back({{"id", n.id}, {"class", n.cls}, {"parent", n.parent}, {"position", {n.x, n.y, n.z}}});
  for (const char* key : {"spatial", "functional"}) {
    j[key] = nlohmann::json::array();
    for (const auto& e : std::string(key) == "spatial" ? g.spatial : g.functional) j[key].push_back({e.from, e.relation, e.to});
  }
  j["hypotheses"] = nlohmann::json::array();
  for (const auto& h : g.hypotheses) j["hypotheses"].push_back({{"relation", h.relation}, {"to", h.to}, {"candidates", h.candidates}, {"group", h.group}});
  return j.dump();
}

Graph graph_from_json(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw std::runtime_error(source + ": not JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("nodes") || !j["nodes"].is_array()) throw std::runtime_error(source + ": no 'nodes' list");
  Graph g;
  try {
    for (const auto& n : j["nodes"]) {
      Node x{n.at("id").get<std::string>(), n.value("class", std::string()), n.value("parent", std::string())};
      if (n.contains("position")) {
        const auto& p = n["position"];
        x.x = p.at(0).get<double>();
        x.y = p.at(1).get<double>();
        x.z = p.at(2).get<double>();
      }
      g.nodes.push_back(x);
    }
    for (const char* key : {"spatial", "functional"})
      for (const auto& e : j.value(key, nlohmann::json::array())) (std::string(key) == "spatial" ? g.spatial : g.functional).push_back(Edge{e.at(0), e.at(1), e.at(2)});
    for (const auto& h : j.value("hypotheses", nlohmann::json::array()))
      g.hypotheses.push_back(Hypothesis{h.at("relation"), h.at("to"), h.at("candidates").get<std::vector<std::string>>(), h.value("group", std::string())});
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(source + ": " + e.what());
  }
  auto known = [&](const std::string& id, const std::string& where) {
    if (!g.node(id)) throw std::runtime_error(source + ": " + where + " names '" + id + "', which is not a node");
  };
  for (const auto& e : g.spatial) {
    known(e.from, "a spatial edge");
    known(e.to, "a spatial edge");
    if (std::find(spatial_relations().begin(), spatial_relations().end(), e.relation) == spatial_relations().end())
      throw std::runtime_error(source + ": '" + e.relation + "' is not a spatial relation");
  }
  for (const auto& e : g.functional) {
    known(e.from, "a functional edge");
    known(e.to, "a functional edge");
    if (std::find(functional_relations().begin(), functional_relations().end(), e.relation) == functional_relations().end())
      throw std::runtime_error(source + ": '" + e.relation + "' is not a functional relation");
  }
  for (const auto& h : g.hypotheses) {
    known(h.to, "a hypothesis");
    if (h.candidates.empty()) throw std::runtime_error(source + ": the hypothesis on " + h.to + " has no candidates");
    for (const auto& c : h.candidates) known(c, "a hypothesis");
  }
  return g;
}

std::vector<Edge> spatial_edges(const std::vector<Node>& nodes) {
  std::vector<Edge> out;
  auto root = [&](const Node& n) { return n.parent.empty() ? n.id : n.parent; };
  for (const auto& a : nodes) {
    for (const auto& b : nodes) {
      if (a.id == b.id) continue;
      if (a.cls == b.cls) {
        const double dx = b.x - a.x, dy = b.y - a.y, dz = b.z - a.z;
        if (std::abs(dy) < 0.05 && std::abs(dz) < 0.05) out.push_back({a.id, dx > 0 ? "left" : "right", b.id});       // a is left of b
        if (std::abs(dx) < 0.05 && std::abs(dz) < 0.05) out.push_back({a.id, dy > 0 ? "front" : "back", b.id});      // a is in front of b
        if (std::abs(dx) < 0.05 && std::abs(dy) < 0.05) out.push_back({a.id, dz > 0 ? "lower" : "higher", b.id});
      } else if (root(a) != root(b) && a.parent.empty() == b.parent.empty()) {
        const double d = std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
        if (d < 0.05) out.push_back({a.id, "touching", b.id});
        else if (d < 0.6) out.push_back({a.id, "near", b.id});
        else if (d > 2.0 && a.parent.empty()) out.push_back({a.id, "far", b.id});
      }
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------------
// The kitchen.

Kitchen::Kitchen(const KitchenOptions& o) : o_(o) {
  std::mt19937_64 rng(o.seed);
  const int burners = std::max(1, o.burners);
  const int columns = (burners + 1) / 2;
  nodes_.push_back({"stove_1", "stove", "", 0.3, 1.2, 0.9});
  std::vector<std::string> knobs, burner_ids;
  std::vector<int> place(static_cast<std::size_t>(burners));  // burner ids are not in grid order
  for (int k = 0; k < burners; ++k) place[static_cast<std::size_t>(k)] = k;
  std::shuffle(place.begin(), place.end(), rng);
  for (int k = 0; k < burners; ++k) {
    const int row = place[static_cast<std::size_t>(k)] / columns, col = place[static_cast<std::size_t>(k)] % columns;
    burner_ids.push_back("burner_" + std::to_string(k + 1));
    nodes_.push_back({burner_ids.back(), "burner", "stove_1", 0.3 * col, 1.0 + 0.3 * row, 0.9});
    knobs.push_back("knob_" + std::to_string(k + 1));
    nodes_.push_back({knobs.back(), "knob", "stove_1", 0.15 * k, 0.8, 0.85});
  }
  std::vector<std::string> perm = burner_ids;
  std::shuffle(perm.begin(), perm.end(), rng);
  for (int k = 0; k < burners; ++k) knob_burner_[knobs[static_cast<std::size_t>(k)]] = perm[static_cast<std::size_t>(k)];
  nodes_.push_back({"lamp_1", "lamp", "", 2.5, 1.5, 1.0});
  nodes_.push_back({"button_1", "button", "lamp_1", 2.5, 1.45, 0.8});
  nodes_.push_back({"socket_1", "socket", "", 2.8, 1.6, 0.3});
  for (int p = 0; p < std::max(1, o.plugs); ++p) nodes_.push_back({"plug_" + std::to_string(p + 1), "plug", "", 2.6 + 0.1 * p, 1.5, 0.0});
  lamp_plug_ = "plug_" + std::to_string(1 + static_cast<int>(rng() % static_cast<std::uint64_t>(std::max(1, o.plugs))));
  nodes_.push_back({"tv_1", "tv", "", 4.0, 3.0, 1.0});
  nodes_.push_back({"plug_tv", "plug", "", 4.2, 3.0, 0.0});
  for (int r = 0; r < std::max(1, o.remotes); ++r) nodes_.push_back({"remote_" + std::to_string(r + 1), "remote", "", 3.5 + 0.15 * r, 1.0, 0.5});
  tv_remote_ = "remote_" + std::to_string(1 + static_cast<int>(rng() % static_cast<std::uint64_t>(std::max(1, o.remotes))));
  nodes_.push_back({"fridge_1", "fridge", "", -1.0, 1.5, 0.9});
  nodes_.push_back({"handle_1", "handle", "fridge_1", -0.7, 1.2, 1.0});
  nodes_.push_back({"microwave_1", "microwave", "", 1.2, 1.4, 1.1});
  nodes_.push_back({"handle_2", "handle", "microwave_1", 1.0, 1.2, 1.1});
  nodes_.push_back({"button_2", "button", "microwave_1", 1.4, 1.2, 1.1});
  nodes_.push_back({"plug_mw", "plug", "", 1.3, 1.6, 0.0});
  std::uniform_real_distribution<double> u(0, 1);
  if (u(rng) >= o.p_unplugged) plugged_.insert("plug_tv");
  if (u(rng) >= o.p_unplugged) plugged_.insert("plug_mw");
  microwave_open_ = u(rng) < 0.5;
}

Graph Kitchen::perceived() const {
  Graph g;
  g.nodes = nodes_;
  g.spatial = spatial_edges(nodes_);
  g.functional = {{"handle_1", "open_or_close", "fridge_1"}, {"handle_2", "open_or_close", "microwave_1"}, {"button_1", "activate", "lamp_1"},
                  {"button_2", "activate", "microwave_1"}, {"plug_tv", "power_by", "tv_1"}, {"plug_mw", "power_by", "microwave_1"}};
  std::vector<std::string> knobs, plugs, remotes;
  for (const auto& n : nodes_) {
    if (n.cls == "knob") knobs.push_back(n.id);
    if (n.cls == "plug") g.functional.push_back({n.id, "pair_with", "socket_1"});
    if (n.cls == "plug" && n.id != "plug_tv" && n.id != "plug_mw") plugs.push_back(n.id);
    if (n.cls == "remote") remotes.push_back(n.id);
  }
  auto hypothesis = [&](const std::string& rel, const std::string& to, const std::vector<std::string>& c, const std::string& group) {
    if (c.size() == 1) g.functional.push_back({c[0], rel, to});
    else g.hypotheses.push_back({rel, to, c, group});
  };
  for (const auto& n : nodes_)
    if (n.cls == "burner") hypothesis("adjust", n.id, knobs, "stove_1");
  hypothesis("power_by", "lamp_1", plugs, "");
  hypothesis("control", "tv_1", remotes, "");
  return g;
}

Graph Kitchen::truth(const std::string& goal) const {
  Graph g;
  std::set<std::string> ids{goal};
  auto edge = [&](const std::string& from, const std::string& rel) {
    g.functional.push_back({from, rel, goal});
    ids.insert(from);
  };
  if (goal.rfind("burner_", 0) == 0) edge(knob_of(goal), "adjust");
  if (goal == "lamp_1") {
    edge(lamp_plug_, "power_by");
    edge("button_1", "activate");
  }
  if (goal == "tv_1") {
    edge("plug_tv", "power_by");
    edge(tv_remote_, "control");
  }
  if (goal == "fridge_1") edge("handle_1", "open_or_close");
  if (goal == "microwave_1") {
    edge("plug_mw", "power_by");
    edge("handle_2", "open_or_close");
    edge("button_2", "activate");
  }
  for (const auto& n : nodes_)
    if (ids.count(n.id)) g.nodes.push_back(n);
  return g;
}

std::string Kitchen::knob_of(const std::string& burner) const {
  for (const auto& [k, b] : knob_burner_)
    if (b == burner) return k;
  return "";
}

std::string Kitchen::step(const std::string& s) {
  const auto open = s.find('('), close = s.rfind(')');
  if (open == std::string::npos || close == std::string::npos || close < open) return "'" + s + "' is not of the form operation(object)";
  const std::string op = s.substr(0, open), x = s.substr(open + 1, close - open - 1);
  const Node* n = nullptr;
  for (const auto& m : nodes_)
    if (m.id == x) n = &m;
  if (!n) return x + " is not in the kitchen";
  if (op == "turn_on" || op == "turn_off") {
    if (n->cls != "knob") return x + " is not a knob";
    if (op == "turn_on") knobs_on_.insert(x);
    else knobs_on_.erase(x);
  } else if (op == "plug_in" || op == "unplug") {
    if (n->cls != "plug") return x + " is not a plug";
    if (op == "plug_in") plugged_.insert(x);
    else plugged_.erase(x);
  } else if (op == "press") {
    if (x == "button_1") lamp_switch_ = !lamp_switch_;
    else if (x == "button_2") microwave_running_ = microwave_running_ || (!microwave_open_ && plugged_.count("plug_mw"));
    else if (n->cls == "remote") {
      if (x == tv_remote_ && plugged_.count("plug_tv")) tv_on_ = !tv_on_;
    } else {
      return x + " cannot be pressed";
    }
  } else if (op == "pull") {
    if (x == "handle_1") fridge_open_ = !fridge_open_;
    else if (x == "handle_2") {
      microwave_open_ = !microwave_open_;
      if (microwave_open_) microwave_running_ = false;
    } else {
      return x + " is not a handle";
    }
  } else {
    return "unknown operation '" + op + "'";
  }
  return "";
}

std::map<std::string, std::string> Kitchen::state() const {
  std::map<std::string, std::string> s;
  for (const auto& n : nodes_) {
    if (n.cls == "burner") {
      const std::string k = knob_of(n.id);
      s[n.id] = knobs_on_.count(k) && n.id != o_.broken ? "on" : "off";
    }
    if (n.cls == "knob") s[n.id] = knobs_on_.count(n.id) ? "on" : "off";
    if (n.cls == "plug") s[n.id] = plugged_.count(n.id) ? "plugged" : "unplugged";
  }
  s["lamp_1"] = lamp_switch_ && plugged_.count(lamp_plug_) ? "on" : "off";
  s["tv_1"] = tv_on_ && plugged_.count("plug_tv") ? "on" : "off";
  s["fridge_1"] = fridge_open_ ? "open" : "closed";
  s["microwave_1"] = microwave_running_ ? "running" : "off";
  s["microwave_1.door"] = microwave_open_ ? "open" : "closed";
  return s;
}

// ---------------------------------------------------------------------------------------------------
// U(G, a, s').

namespace {

// The step verb that engages a candidate of each relation, and the change it makes in the affected node.
struct Engage {
  const char* verb;
  const char* changed_to;  // "" for a toggle: any change
};
std::optional<Engage> engage(const std::string& relation) {
  if (relation == "adjust") return Engage{"turn_on", "on"};
  if (relation == "power_by") return Engage{"plug_in", "on"};
  if (relation == "control") return Engage{"press", ""};
  return std::nullopt;
}

std::set<std::string> engaged(const std::vector<std::string>& steps, const std::string& verb) {
  std::set<std::string> out;
  for (const auto& s : steps)
    if (s.rfind(verb + std::string("("), 0) == 0) out.insert(s.substr(std::string(verb).size() + 1, s.size() - std::string(verb).size() - 2));
  return out;
}

}  // namespace

std::string update(Graph& g, const Observation& obs) {
  Graph next = g;
  auto changed = [&](const std::string& id, const char* to) {
    auto b = obs.before.find(id), a = obs.after.find(id);
    if (b == obs.before.end() || a == obs.after.end()) return false;
    return b->second != a->second && (!*to || a->second == to);
  };
  std::map<std::string, int> lit_per_group, engaged_per_group;
  std::map<std::string, std::set<std::string>> group_engaged;
  for (auto& h : next.hypotheses) {
    const auto e = engage(h.relation);
    if (!e) continue;
    const std::set<std::string> tested = engaged(obs.steps, e->verb);
    std::set<std::string> relevant;
    for (const auto& c : h.candidates)
      if (tested.count(c)) relevant.insert(c);
    if (!h.group.empty()) {
      group_engaged[h.group].insert(relevant.begin(), relevant.end());
      lit_per_group[h.group] += changed(h.to, e->changed_to);
    }
    if (relevant.empty()) continue;
    const bool hit = changed(h.to, e->changed_to);
    std::vector<std::string> keep;
    for (const auto& c : h.candidates)
      if (relevant.count(c) == static_cast<std::size_t>(hit)) keep.push_back(c);
    if (keep.empty())
      return "contradictory observation: " + h.to + (hit ? " changed" : " did not change") + " after " + [&] {
        std::string s;
        for (const auto& t : relevant) s += (s.empty() ? "" : ", ") + std::string(e->verb) + "(" + t + ")";
        return s;
      }() + ", which leaves no candidate for its " + h.relation + " edge";
    h.candidates = keep;
  }
  for (const auto& [group, knobs] : group_engaged)
    if (static_cast<int>(knobs.size()) != lit_per_group[group])
      return "contradictory observation: " + std::to_string(knobs.size()) + " engaged in " + group + " changed " + std::to_string(lit_per_group[group]) +
             " of its nodes; each should change exactly one";
  // Confirm singletons; propagate the one-to-one groups.
  for (bool progress = true; progress;) {
    progress = false;
    for (std::size_t k = 0; k < next.hypotheses.size(); ++k) {
      Hypothesis& h = next.hypotheses[k];
      if (h.candidates.size() != 1) continue;
      const std::string c = h.candidates[0];
      next.functional.push_back({c, h.relation, h.to});
      const std::string group = h.group;
      next.hypotheses.erase(next.hypotheses.begin() + static_cast<long>(k));
      if (!group.empty())
        for (auto& o : next.hypotheses)
          if (o.group == group) {
            o.candidates.erase(std::remove(o.candidates.begin(), o.candidates.end(), c), o.candidates.end());
            if (o.candidates.empty()) return "contradictory observation: " + c + " is confirmed for " + h.to + ", which leaves none for " + o.to;
          }
      progress = true;
      break;
    }
  }
  g = std::move(next);
  return "";
}

// ---------------------------------------------------------------------------------------------------
// Grounding and planning.

std::optional<Goal> ground(const Graph& g, const std::string& instruction, Knowledge knowledge, std::string& error) {
  std::string s;
  for (char c : instruction) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  auto has = [&](const char* w) { return s.find(w) != std::string::npos; };
  std::vector<std::string> burners;
  for (const auto& n : g.nodes)
    if (n.cls == "burner") burners.push_back(n.id);
  for (const auto& b : burners)
    if (s.find(b) != std::string::npos && (s.size() == s.find(b) + b.size() || !std::isdigit(static_cast<unsigned char>(s[s.find(b) + b.size()])))) return Goal{b, "on"};
  if (has("burner")) {
    const bool front = has("front"), back = has("back"), left = has("left"), right = has("right"), middle = has("middle");
    if (!(front || back) || !(left || right || middle)) {
      error = "which burner? say front or back, and left, middle or right (or its id)";
      return std::nullopt;
    }
    if (knowledge == Knowledge::kFunctionalOnly) return Goal{burners.empty() ? "" : burners.front(), "on"};  // no spatial edges to ground it: a guess
    auto count = [&](const std::string& b, const char* rel) {
      int n = 0;
      for (const auto& e : g.spatial)
        if (e.to == b && e.relation == rel && g.node(e.from) && g.node(e.from)->cls == "burner") ++n;
      return n;
    };
    for (const auto& b : burners) {
      const bool is_front = count(b, "front") == 0, is_back = count(b, "back") == 0;
      const bool is_left = count(b, "left") == 0, is_right = count(b, "right") == 0;
      if ((front && !is_front) || (back && !is_back)) continue;
      if ((left && !is_left) || (right && !is_right) || (middle && (is_left || is_right))) continue;
      return Goal{b, "on"};
    }
    error = "no burner is at the " + std::string(front ? "front " : "back ") + (left ? "left" : right ? "right" : "middle");
    return std::nullopt;
  }
  if (has("lamp") || has("light")) return Goal{"lamp_1", "on"};
  if (has("tv") || has("television")) return Goal{"tv_1", "on"};
  if (has("fridge")) return Goal{"fridge_1", "open"};
  if (has("microwave")) return Goal{"microwave_1", "running"};
  error = "'" + instruction + "' names nothing this kitchen can do (a burner, the lamp, the tv, the fridge, the microwave)";
  return std::nullopt;
}

namespace {

// The part of `object` of class `cls` (spatial-only planning: a part operates its object).
std::string part_of(const Graph& g, const std::string& object, const std::string& cls) {
  for (const auto& n : g.nodes)
    if (n.parent == object && n.cls == cls) return n.id;
  return "";
}

// The node of class `cls` nearest in x to `to` (spatial-only planning: the knob in front of the burner).
std::string nearest(const Graph& g, const std::string& cls, const std::string& to) {
  const Node* t = g.node(to);
  std::string best;
  double d = 1e9;
  for (const auto& n : g.nodes)
    if (n.cls == cls && t && std::abs(n.x - t->x) + std::abs(n.y - t->y) < d) {
      d = std::abs(n.x - t->x) + std::abs(n.y - t->y);
      best = n.id;
    }
  return best;
}

// The final plan from the graph and the state: functional edges into the goal are prerequisites.
std::vector<std::string> plan_for(const Graph& g, const Goal& goal, const std::map<std::string, std::string>& st, bool lamp_switch_on, Knowledge knowledge,
                                  bool* prerequisite) {
  std::vector<std::string> p;
  if (knowledge == Knowledge::kSpatialOnly) {
    // No functional edges: the part of the object (or the nearest control) is used, prerequisites unknown.
    if (goal.node.rfind("burner_", 0) == 0) p.push_back("turn_on(" + nearest(g, "knob", goal.node) + ")");
    else if (goal.node == "lamp_1") p.push_back("press(" + part_of(g, "lamp_1", "button") + ")");
    else if (goal.node == "tv_1") p.push_back("press(" + nearest(g, "remote", "tv_1") + ")");
    else if (goal.node == "fridge_1") p.push_back("pull(" + part_of(g, "fridge_1", "handle") + ")");
    else if (goal.node == "microwave_1") p.push_back("press(" + part_of(g, "microwave_1", "button") + ")");
    return p;
  }
  auto src = [&](const char* rel) {
    if (knowledge == Knowledge::kSpatialOnly) return std::string();
    std::string s = g.source(rel, goal.node);
    if (s.empty())
      if (const Hypothesis* h = g.hypothesis(rel, goal.node)) s = h->candidates.front();  // unresolved: the first hypothesis
    return s;
  };
  auto at = [&](const std::string& k) { auto it = st.find(k); return it == st.end() ? std::string() : it->second; };
  auto power = [&](const std::string& plug) {
    if (!plug.empty() && at(plug) != "plugged") {
      p.push_back("plug_in(" + plug + ")");
      if (prerequisite) *prerequisite = true;
    }
  };
  if (goal.node.rfind("burner_", 0) == 0) {
    const std::string k = knowledge == Knowledge::kSpatialOnly ? nearest(g, "knob", goal.node) : src("adjust");
    if (at(goal.node) != "on") p.push_back("turn_on(" + k + ")");
  } else if (goal.node == "lamp_1") {
    power(src("power_by"));
    const std::string b = knowledge == Knowledge::kSpatialOnly ? part_of(g, "lamp_1", "button") : src("activate");
    if (!lamp_switch_on) p.push_back("press(" + b + ")");
  } else if (goal.node == "tv_1") {
    power(src("power_by"));
    const std::string r = knowledge == Knowledge::kSpatialOnly ? nearest(g, "remote", "tv_1") : src("control");
    if (at("tv_1") != "on") p.push_back("press(" + r + ")");
  } else if (goal.node == "fridge_1") {
    const std::string h = knowledge == Knowledge::kSpatialOnly ? part_of(g, "fridge_1", "handle") : src("open_or_close");
    if (at("fridge_1") != "open") p.push_back("pull(" + h + ")");
  } else if (goal.node == "microwave_1") {
    power(src("power_by"));
    const std::string h = knowledge == Knowledge::kSpatialOnly ? part_of(g, "microwave_1", "handle") : src("open_or_close");
    if (at("microwave_1.door") == "open") {
      p.push_back("pull(" + h + ")");
      if (prerequisite) *prerequisite = true;
    }
    const std::string b = knowledge == Knowledge::kSpatialOnly ? part_of(g, "microwave_1", "button") : src("activate");
    p.push_back("press(" + b + ")");
  }
  return p;
}

// G_T: the goal, the nodes with functional edges (confirmed or hypothesized) into it, those edges.
Graph task_graph(const Graph& g, const std::string& goal) {
  Graph t;
  std::set<std::string> ids{goal};
  for (const auto& e : g.functional)
    if (e.to == goal) {
      t.functional.push_back(e);
      ids.insert(e.from);
    }
  for (const auto& h : g.hypotheses)
    if (h.to == goal) {
      t.hypotheses.push_back(h);
      for (const auto& c : h.candidates) {
        t.functional.push_back({c, h.relation, goal});
        ids.insert(c);
      }
    }
  for (const auto& n : g.nodes)
    if (ids.count(n.id)) t.nodes.push_back(n);
  return t;
}

}  // namespace

Episode run(Kitchen& k, const std::string& instruction, Knowledge knowledge, Probe probe, Graph* graph) {
  Episode ep;
  const Graph perceived = k.perceived();
  Graph g = graph && !graph->nodes.empty() ? *graph : perceived;
  if (knowledge == Knowledge::kSpatialOnly) {
    g.functional.clear();
    g.hypotheses.clear();
  }
  if (knowledge == Knowledge::kFunctionalOnly) g.spatial.clear();
  struct Keep {  // the updated graph goes back to the caller however the episode ends
    Graph* out;
    Graph& g;
    ~Keep() {
      if (out) *out = g;
    }
  } keep{graph, g};
  std::string error;
  const auto goal = ground(g, instruction, knowledge, error);
  if (!goal) {
    ep.status = error;
    ep.understood = false;
    return ep;
  }
  const auto initial = k.state();
  ep.task_graph_before = task_graph(g, goal->node);
  ep.plan_before = plan_for(g, *goal, initial, false, knowledge, nullptr);
  const Graph truth = k.truth(goal->node);
  auto joined = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += x + ";";
    return s;
  };
  ep.before = align(ep.task_graph_before, truth, joined(ep.plan_before), joined(plan_for(truth, *goal, initial, false, Knowledge::kUnified, nullptr)));
  bool lamp_switch_on = false;
  std::vector<std::string> prerequisites;  // done before the tests, to make the goal's change observable
  auto act = [&](const std::string& s) {
    const std::string why = k.step(s);
    ep.steps.push_back(s);
    if (s == "press(button_1)" && why.empty()) lamp_switch_on = !lamp_switch_on;
    return why;
  };
  // Tests resolve each ambiguous edge into the goal, with the prerequisites that make the goal's change
  // observable done first (power for the TV's remote, the lamp's switch for its plug).
  for (bool again = true; again && knowledge != Knowledge::kSpatialOnly;) {
    again = false;
    for (const auto& h0 : g.hypotheses) {
      if (h0.to != goal->node || h0.candidates.size() < 2) continue;
      const Hypothesis h = h0;
      const auto e = engage(h.relation);
      if (!e) continue;
      if (h.relation == "control") {
        const std::string plug = g.source("power_by", h.to);
        if (!plug.empty() && k.state()[plug] != "plugged") {
          prerequisites.push_back("plug_in(" + plug + ")");
          act(prerequisites.back());
        }
      }
      if (h.relation == "power_by" && h.to == "lamp_1" && !lamp_switch_on) {
        prerequisites.push_back("press(" + g.source("activate", "lamp_1") + ")");
        act(prerequisites.back());
      }
      Ambiguity amb{h.to + " " + h.relation, static_cast<int>(h.candidates.size()), 0};
      while (const Hypothesis* cur = g.hypothesis(h.relation, h.to)) {
        const std::size_t n = probe == Probe::kHalving ? (cur->candidates.size() + 1) / 2 : 1;
        const std::vector<std::string> subset(cur->candidates.begin(), cur->candidates.begin() + static_cast<long>(n));
        Observation obs;
        obs.before = k.state();
        for (const auto& c : subset) {
          const std::string s = std::string(e->verb) + "(" + c + ")";
          if (const std::string why = act(s); !why.empty()) {
            ep.status = s + ": " + why;
            return ep;
          }
          obs.steps.push_back(s);
        }
        obs.after = k.state();
        ++amb.interactions;
        // Undo the test before the update (the burners go off again, the plugs come out).
        for (const auto& c : subset) {
          if (h.relation == "adjust") act("turn_off(" + c + ")");
          if (h.relation == "power_by") act("unplug(" + c + ")");
        }
        if (const std::string why = update(g, obs); !why.empty()) {
          ep.status = why;
          ep.ambiguities.push_back(amb);
          return ep;
        }
      }
      ep.ambiguities.push_back(amb);
      again = true;
      break;
    }
  }
  ep.task_graph = task_graph(g, goal->node);
  // The remote test may have left the TV on; the plan then has nothing left to press.
  std::vector<std::string> rest = plan_for(g, *goal, k.state(), lamp_switch_on, knowledge, &ep.needed_prerequisite);
  std::vector<std::string> true_rest = plan_for(truth, *goal, k.state(), lamp_switch_on, Knowledge::kUnified, nullptr);
  for (const auto& s : rest)
    if (const std::string why = act(s); !why.empty()) {
      ep.status = s + ": " + why;
      return ep;
    }
  ep.needed_prerequisite = ep.needed_prerequisite || (!prerequisites.empty() && prerequisites.front().rfind("plug_in", 0) == 0);
  ep.plan = prerequisites;
  ep.plan.insert(ep.plan.end(), rest.begin(), rest.end());
  true_rest.insert(true_rest.begin(), prerequisites.begin(), prerequisites.end());
  ep.after = align(ep.task_graph, truth, joined(ep.plan), joined(true_rest));
  const auto final = k.state();
  // Judged against what the instruction means in the world (a graph without spatial edges may have
  // grounded it to another node).
  std::string unused;
  const Goal meant = ground(perceived, instruction, Knowledge::kUnified, unused).value_or(*goal);
  if (final.at(meant.node) != meant.state) {
    ep.status = meant.node + " is " + final.at(meant.node) + ", not " + meant.state;
    return ep;
  }
  // Nothing else left changed but what the plan acted on.
  std::set<std::string> touched{meant.node, "microwave_1.door"};
  for (const auto& s : ep.plan) touched.insert(s.substr(s.find('(') + 1, s.size() - s.find('(') - 2));
  for (const auto& [key, value] : final)
    if (!touched.count(key) && initial.count(key) && initial.at(key) != value) {
      ep.status = key + " was left " + value;
      return ep;
    }
  ep.success = true;
  ep.status = "ok";
  return ep;
}

// ---------------------------------------------------------------------------------------------------
// Alignment.

double edge_similarity(const Edge& e, const Edge& f) {
  return ((e.from == f.from) + (e.relation == f.relation) + (e.to == f.to)) / 3.0;
}

Alignment align(const Graph& predicted, const Graph& truth, const std::string& predicted_action, const std::string& true_action) {
  Alignment a;
  std::set<std::string> p, t, both, either;
  for (const auto& n : predicted.nodes) p.insert(n.id);
  for (const auto& n : truth.nodes) t.insert(n.id);
  std::set_intersection(p.begin(), p.end(), t.begin(), t.end(), std::inserter(both, both.begin()));
  std::set_union(p.begin(), p.end(), t.begin(), t.end(), std::inserter(either, either.begin()));
  a.nodes = either.empty() ? 1.0 : static_cast<double>(both.size()) / static_cast<double>(either.size());
  std::vector<Edge> pe = predicted.functional, te = truth.functional;
  double sum = 0;
  for (const auto& e : te) {
    double best = 0;
    for (const auto& f : pe) best = std::max(best, edge_similarity(f, e));
    sum += best;
  }
  a.edges = te.empty() ? 1.0 : sum / static_cast<double>(te.size());
  a.action = predicted_action == true_action ? 1.0 : 0.0;
  return a;
}

}  // namespace sgflow::functional
