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
  for (const auto& n : g.nodes) j["nodes"].push_back({{"id", n.id}, {"class", n.cls}, {"parent", n.parent}, {"position", {n.x, n.y, n.z}}, {"label", n.label}});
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
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for a number too large (fuzz_scene_json)
    throw std::runtime_error(source + ": not JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("nodes") || !j["nodes"].is_array()) throw std::runtime_error(source + ": no 'nodes' list");
  Graph g;
  try {
    for (const auto& n : j["nodes"]) {
      Node x{n.at("id").get<std::string>(), n.value("class", std::string()), n.value("parent", std::string()), 0, 0, 0, ""};
      if (n.contains("position")) {
        const auto& p = n["position"];
        x.x = p.at(0).get<double>();
        x.y = p.at(1).get<double>();
        x.z = p.at(2).get<double>();
      }
      x.label = n.value("label", std::string());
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

namespace {
std::string lamp_button(int lamp) { return lamp == 1 ? "button_1" : lamp == 2 ? "button_3" : "button_4"; }
}  // namespace

Kitchen::Kitchen(const KitchenOptions& o) : o_(o) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(0, 1);
  auto chance = [&](double p) { return u(rng) < p; };
  const int burners = std::max(1, o.burners);
  const int columns = (burners + 1) / 2;
  nodes_.push_back({"stove_1", "stove", "", 0.3, 1.2, 0.9, ""});
  std::vector<std::string> knobs, burner_ids;
  std::vector<int> place(static_cast<std::size_t>(burners));  // burner ids are not in grid order
  for (int k = 0; k < burners; ++k) place[static_cast<std::size_t>(k)] = k;
  std::shuffle(place.begin(), place.end(), rng);
  for (int k = 0; k < burners; ++k) {
    const int row = place[static_cast<std::size_t>(k)] / columns, col = place[static_cast<std::size_t>(k)] % columns;
    burner_ids.push_back("burner_" + std::to_string(k + 1));
    nodes_.push_back({burner_ids.back(), "burner", "stove_1", 0.3 * col, 1.0 + 0.3 * row, 0.9, ""});
    place_[burner_ids.back()] = std::string(row == 0 ? "front" : "back") + "_" + (col == 0 ? "left" : col == columns - 1 ? "right" : "middle");
    knobs.push_back("knob_" + std::to_string(k + 1));
    nodes_.push_back({knobs.back(), "knob", "stove_1", 0.15 * k, 0.8, 0.85, ""});
  }
  std::vector<std::string> perm = burner_ids;
  std::shuffle(perm.begin(), perm.end(), rng);
  for (int k = 0; k < burners; ++k) knob_burner_[knobs[static_cast<std::size_t>(k)]] = perm[static_cast<std::size_t>(k)];
  // Three lamps: the desk and floor lamps are plugged by two of the loose plugs (which ones is hidden);
  // the wall lamp's cord is cut (a cord with no plug: no power source).
  nodes_.push_back({"lamp_1", "lamp", "", 2.5, 1.5, 1.0, "desk"});
  nodes_.push_back({"button_1", "button", "lamp_1", 2.5, 1.45, 0.8, ""});
  nodes_.push_back({"lamp_2", "lamp", "", 3.2, 2.2, 1.6, "floor"});
  nodes_.push_back({"button_3", "button", "lamp_2", 3.2, 2.15, 1.0, ""});
  nodes_.push_back({"lamp_3", "lamp", "", -0.5, 3.0, 2.0, "wall"});
  nodes_.push_back({"button_4", "button", "lamp_3", -0.5, 2.95, 1.4, ""});
  nodes_.push_back({"cord_3", "cord", "lamp_3", -0.5, 2.9, 0.2, ""});
  nodes_.push_back({"socket_1", "socket", "", 2.8, 1.6, 0.3, ""});
  const int plugs = std::max(2, o.plugs);
  std::vector<std::string> loose;
  for (int p = 0; p < plugs; ++p) {
    loose.push_back("plug_" + std::to_string(p + 1));
    nodes_.push_back({loose.back(), "plug", "", 2.6 + 0.1 * p, 1.5, 0.0, ""});
  }
  std::shuffle(loose.begin(), loose.end(), rng);
  lamp_plug_["lamp_1"] = loose[0];
  lamp_plug_["lamp_2"] = loose[1];
  lamp_plug_["lamp_3"] = "";
  nodes_.push_back({"tv_1", "tv", "", 4.0, 3.0, 1.0, ""});
  nodes_.push_back({"plug_tv", "plug", "", 4.2, 3.0, 0.0, ""});
  for (int r = 0; r < std::max(1, o.remotes); ++r) nodes_.push_back({"remote_" + std::to_string(r + 1), "remote", "", 3.5 + 0.15 * r, 1.0, 0.5, ""});
  tv_remote_ = "remote_" + std::to_string(1 + static_cast<int>(rng() % static_cast<std::uint64_t>(std::max(1, o.remotes))));
  nodes_.push_back({"fridge_1", "fridge", "", -1.0, 1.5, 0.9, ""});
  nodes_.push_back({"handle_1", "handle", "fridge_1", -0.7, 1.2, 1.0, ""});
  nodes_.push_back({"microwave_1", "microwave", "", 1.2, 1.4, 1.1, ""});
  nodes_.push_back({"handle_2", "handle", "microwave_1", 1.0, 1.2, 1.1, ""});
  nodes_.push_back({"button_2", "button", "microwave_1", 1.4, 1.2, 1.1, ""});
  nodes_.push_back({"plug_mw", "plug", "", 1.3, 1.6, 0.0, ""});
  if (o.distractors) {  // objects with no functional edge
    nodes_.push_back({"cup_1", "cup", "", 0.9, 1.0, 0.95, ""});
    nodes_.push_back({"chair_1", "chair", "", 2.0, 0.5, 0.0, ""});
    nodes_.push_back({"plant_1", "plant", "", -0.8, 2.8, 0.0, ""});
  }
  // The initial state, at random.
  for (const auto& lamp : {"lamp_1", "lamp_2", "lamp_3"})
    if (chance(o.p_on)) switched_.insert(lamp);
  for (int p = 0; p < plugs; ++p)
    if (chance(o.p_on)) plugged_.insert("plug_" + std::to_string(p + 1));
  if (chance(o.p_on)) plugged_.insert("plug_tv");
  if (chance(o.p_on)) plugged_.insert("plug_mw");
  if (plugged_.count("plug_tv") && chance(o.p_on)) switched_.insert("tv_1");
  fridge_open_ = chance(o.p_on);
  microwave_open_ = chance(o.p_on);
  microwave_running_ = !microwave_open_ && plugged_.count("plug_mw") && chance(o.p_on);
  if (o.broken.empty())
    for (const auto& k : knobs)
      if (chance(o.p_on / 3)) knobs_on_.insert(k);
}

Graph Kitchen::perceived() const {
  Graph g;
  g.nodes = nodes_;
  g.spatial = spatial_edges(nodes_);
  g.functional = {{"handle_1", "open_or_close", "fridge_1"}, {"handle_2", "open_or_close", "microwave_1"}, {"button_1", "activate", "lamp_1"},
                  {"button_3", "activate", "lamp_2"},        {"button_4", "activate", "lamp_3"},          {"cord_3", "power_by", "lamp_3"},
                  {"button_2", "activate", "microwave_1"},   {"plug_tv", "power_by", "tv_1"},             {"plug_mw", "power_by", "microwave_1"}};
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
  hypothesis("power_by", "lamp_2", plugs, "");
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
  if (goal == "lamp_1" || goal == "lamp_2" || goal == "lamp_3") {
    edge(goal == "lamp_3" ? "cord_3" : lamp_plug_.at(goal), "power_by");
    edge(lamp_button(goal.back() - '0'), "activate");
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

std::string Kitchen::lamp_plug(const std::string& lamp) const {
  const auto it = lamp_plug_.find(lamp);
  return it == lamp_plug_.end() ? "" : it->second;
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
    if (op == "plug_in") {
      plugged_.insert(x);
    } else {
      plugged_.erase(x);
      if (x == "plug_mw") microwave_running_ = false;
    }
  } else if (op == "press") {
    if (n->cls == "button" && n->parent.rfind("lamp_", 0) == 0) {
      if (!switched_.erase(n->parent)) switched_.insert(n->parent);
    } else if (x == "button_2") {
      if (microwave_running_) microwave_running_ = false;
      else microwave_running_ = !microwave_open_ && plugged_.count("plug_mw");
    } else if (n->cls == "remote") {
      if (x == tv_remote_ && plugged_.count("plug_tv") && !switched_.erase("tv_1")) switched_.insert("tv_1");
    } else {
      return x + " cannot be pressed";
    }
  } else if (op == "pull") {
    if (x == "handle_1") {
      fridge_open_ = !fridge_open_;
    } else if (x == "handle_2") {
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
  auto onoff = [](bool b) { return std::string(b ? "on" : "off"); };
  for (const auto& n : nodes_) {
    if (n.cls == "burner") {
      s[n.id + ".power"] = onoff(knobs_on_.count(knob_of(n.id)) && n.id != o_.broken);
      s[n.id + ".place"] = place_.at(n.id);
    }
    if (n.cls == "knob") s[n.id + ".switch"] = onoff(knobs_on_.count(n.id));
    if (n.cls == "plug") s[n.id + ".plugged"] = plugged_.count(n.id) ? "plugged" : "unplugged";
    if (n.cls == "lamp") {
      const std::string& plug = lamp_plug_.at(n.id);
      s[n.id + ".switch"] = onoff(switched_.count(n.id));
      s[n.id + ".power"] = onoff(switched_.count(n.id) && !plug.empty() && plugged_.count(plug));
    }
  }
  s["tv_1.switch"] = onoff(switched_.count("tv_1"));
  s["tv_1.power"] = onoff(switched_.count("tv_1") && plugged_.count("plug_tv"));
  s["fridge_1.door"] = fridge_open_ ? "open" : "closed";
  s["microwave_1.running"] = onoff(microwave_running_);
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
  if (relation == "adjust") return Engage{"turn_on", ""};  // turn_off too (a burner that burns is tested by turning knobs off)
  if (relation == "power_by") return Engage{"plug_in", ""};  // unplug too (a lit lamp is tested by pulling plugs)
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
    auto b = obs.before.find(id + ".power"), a = obs.after.find(id + ".power");
    if (b == obs.before.end() || a == obs.after.end()) return false;
    return b->second != a->second && (!*to || a->second == to);
  };
  std::map<std::string, int> lit_per_group, engaged_per_group;
  std::map<std::string, std::set<std::string>> group_engaged;
  for (auto& h : next.hypotheses) {
    const auto e = engage(h.relation);
    if (!e) continue;
    // A change the hypothesis could not show is no evidence: a lamp switched off stays dark whichever
    // plug goes in, a TV without power ignores its remote.
    auto before = [&](const std::string& key) {
      const auto it = obs.before.find(key);
      return it == obs.before.end() ? std::string() : it->second;
    };
    if (h.relation == "power_by" && before(h.to + ".switch") != "on") continue;
    if (h.relation == "control") {
      const std::string plug = next.source("power_by", h.to);
      if (!plug.empty() && before(plug + ".plugged") != "plugged") continue;
    }
    std::set<std::string> tested = engaged(obs.steps, e->verb);
    if (h.relation == "adjust" || h.relation == "power_by") {
      const std::set<std::string> off = engaged(obs.steps, h.relation == "adjust" ? "turn_off" : "unplug");
      tested.insert(off.begin(), off.end());
    }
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
      // One-to-one groups (the knobs of a stove), and plugs: a plug has one cord, so it powers one device.
      if (!group.empty() || h.relation == "power_by")
        for (auto& o : next.hypotheses)
          if ((!group.empty() && o.group == group) || (group.empty() && o.group.empty() && o.relation == "power_by")) {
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

std::string prune_by_state(Graph& g, const std::map<std::string, std::string>& state) {
  auto at = [&](const std::string& k) {
    const auto it = state.find(k);
    return it == state.end() ? std::string() : it->second;
  };
  Observation none;
  Graph next = g;
  bool changed = false;
  for (auto& h : next.hypotheses) {
    std::vector<std::string> keep;
    const std::string power = at(h.to + ".power"), sw = at(h.to + ".switch");
    for (const auto& c : h.candidates) {
      bool ok = true;
      if (h.relation == "adjust" && !power.empty()) ok = (at(c + ".switch") == "on") == (power == "on");  // a burner burns while its knob is on
      if (h.relation == "power_by" && power == "on") ok = at(c + ".plugged") == "plugged";                  // lit: its plug is in
      if (h.relation == "power_by" && power == "off" && sw == "on") ok = at(c + ".plugged") != "plugged";   // switched on and dark: its plug is out
      if (ok) keep.push_back(c);
    }
    if (keep.empty()) return "contradictory observation: the state of " + h.to + " leaves no candidate for its " + h.relation + " edge";
    changed = changed || keep.size() != h.candidates.size();
    h.candidates = keep;
  }
  if (!changed) return "";
  // Confirm what the state settled, as update() does (an observation with no steps changes nothing else).
  none.before = none.after = state;
  if (std::string why = update(next, none); !why.empty()) return why;
  g = std::move(next);
  return "";
}

// ---------------------------------------------------------------------------------------------------
// Alignment.

Graph task_graph(const Graph& g, const std::set<std::string>& goal_nodes) {
  Graph t;
  std::set<std::string> ids = goal_nodes;
  for (const auto& e : g.functional)
    if (goal_nodes.count(e.to)) {
      t.functional.push_back(e);
      ids.insert(e.from);
    }
  for (const auto& h : g.hypotheses)
    if (goal_nodes.count(h.to)) {
      t.hypotheses.push_back(h);
      for (const auto& c : h.candidates) {
        t.functional.push_back({c, h.relation, h.to});
        ids.insert(c);
      }
    }
  for (const auto& n : g.nodes)
    if (ids.count(n.id)) t.nodes.push_back(n);
  return t;
}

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
