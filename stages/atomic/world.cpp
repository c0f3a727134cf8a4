// The twin's semantic network and the simulated tabletop: the world that the planner (planner.cpp)
// plans in and that the judges' evaluations execute plans in.
#include "atomic.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace sgflow::atomic {

const std::set<std::string> kContainers = {"bowl", "cup", "kettle"};
const std::set<std::string> kFruits = {"banana", "apple", "orange", "pear", "lime"};
const std::set<std::string> kSurfaces = {"table", "plate"};

std::string category(const std::string& id) {
  if (kContainers.count(id)) return "container";
  if (kFruits.count(id)) return "fruit";
  if (id == "plate") return "surface";
  if (id == "lid") return "lid";
  return "tool";
}

namespace {

std::string fmt(double v, const char* unit = "") {
  char b[48];
  std::snprintf(b, sizeof b, "%.3g%s", v, unit);
  return b;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------
// The network.

std::string SemanticNetwork::attribute(const std::string& entity, const std::string& property) const {
  for (const auto& t : attributes)
    if (t.subject == entity && t.predicate == property) return t.object;
  return "";
}

std::vector<std::string> SemanticNetwork::subjects(const std::string& predicate, const std::string& object) const {
  std::vector<std::string> out;
  for (const auto& t : relations)
    if (t.predicate == predicate && t.object == object) out.push_back(t.subject);
  return out;
}

std::string SemanticNetwork::object_of(const std::string& subject, const std::string& predicate) const {
  for (const auto& t : relations)
    if (t.subject == subject && t.predicate == predicate) return t.object;
  return "";
}

std::vector<std::string> SemanticNetwork::entities() const {
  std::vector<std::string> out;
  for (const auto& t : attributes)
    if (t.predicate == "class") out.push_back(t.subject);
  return out;
}

std::string to_json(const SemanticNetwork& n) {
  nlohmann::json j;
  j["attributes"] = nlohmann::json::array();
  for (const auto& t : n.attributes) j["attributes"].push_back({t.subject, t.predicate, t.object});
  j["relations"] = nlohmann::json::array();
  for (const auto& t : n.relations) j["relations"].push_back({t.subject, t.predicate, t.object});
  return j.dump();
}

SemanticNetwork network_from_json(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for a number too large (fuzz_scene_json)
    throw std::runtime_error(source + ": not JSON: " + e.what());
  }
  SemanticNetwork n;
  for (const char* key : {"attributes", "relations"}) {
    if (!j.is_object() || !j.contains(key) || !j[key].is_array()) throw std::runtime_error(source + ": no '" + std::string(key) + "' list");
    for (std::size_t k = 0; k < j[key].size(); ++k) {
      const auto& t = j[key][k];
      if (!t.is_array() || t.size() != 3 || !t[0].is_string() || !t[1].is_string() || !t[2].is_string())
        throw std::runtime_error(source + ": " + key + "[" + std::to_string(k) + "] is not a triplet of strings");
      (std::string(key) == "attributes" ? n.attributes : n.relations).push_back(Triplet{t[0], t[1], t[2]});
    }
  }
  return n;
}

std::string text(const Action& a) { return "<" + a.operation + ", " + a.object + ">"; }
std::string text(const std::vector<Action>& seq) {
  std::string s;
  for (const auto& a : seq) s += (s.empty() ? "" : ", ") + text(a);
  return s;
}

const std::vector<std::string>& operations() {
  static const std::vector<std::string> ops = {"approach", "grasp", "move_together", "place", "pour_into", "push", "stir", "hold"};
  return ops;
}

// ---------------------------------------------------------------------------------------------------
// The scene and its simulator.

const Thing* Scene::thing(const std::string& id) const {
  for (const auto& t : things)
    if (t.id == id) return &t;
  return nullptr;
}
Thing* Scene::thing(const std::string& id) {
  for (auto& t : things)
    if (t.id == id) return &t;
  return nullptr;
}
bool Scene::exists(const std::string& id) const { return id == "table" || id == "basin" || thing(id); }

std::vector<std::string> Scene::inside(const std::string& container) const {
  std::vector<const Thing*> v;
  for (const auto& t : things) {
    auto it = support.find(t.id);
    if (it != support.end() && it->second == container) v.push_back(&t);
  }
  std::sort(v.begin(), v.end(), [](const Thing* a, const Thing* b) { return a->x < b->x; });
  std::vector<std::string> out;
  for (const Thing* t : v) out.push_back(t->id);
  return out;
}

SemanticNetwork network_of(const Scene& s) {
  SemanticNetwork n;
  for (const auto& t : s.things) {
    n.attributes.push_back({t.id, "class", t.id});
    n.attributes.push_back({t.id, "category", category(t.id)});
    n.attributes.push_back({t.id, "color", t.color});
    n.attributes.push_back({t.id, "stiffness", fmt(t.stiffness, " N/m")});
    n.attributes.push_back({t.id, "x", fmt(t.x)});
    if (!t.content.empty()) n.attributes.push_back({t.id, "content", t.content});
    if (t.clean) n.attributes.push_back({t.id, "clean", "true"});
  }
  for (const auto& [id, on] : s.support) n.relations.push_back({id, kContainers.count(on) && id != "lid" ? "in" : "on", on});
  for (const auto& [o, t] : s.in_front) n.relations.push_back({o, "in_front_of", t});
  if (!s.holding.empty()) n.relations.push_back({"gripper", "holding", s.holding});
  if (!s.near.empty()) n.relations.push_back({"gripper", "near", s.near});
  if (!s.at.empty()) n.relations.push_back({"gripper", "at", s.at});
  return n;
}

Scene scene_of(const SemanticNetwork& n) {
  Scene s;
  for (const auto& id : n.entities()) {
    Thing t;
    t.id = id;
    t.color = n.attribute(id, "color");
    try {
      t.x = std::stod(n.attribute(id, "x").empty() ? "0" : n.attribute(id, "x"));
      t.stiffness = std::stod(n.attribute(id, "stiffness").empty() ? "0" : n.attribute(id, "stiffness"));
    } catch (const std::exception&) {
      throw std::runtime_error("the attribute x or stiffness of " + id + " is not a number");
    }
    t.container = n.attribute(id, "category") == "container";
    t.content = n.attribute(id, "content");
    t.clean = n.attribute(id, "clean") == "true";
    s.things.push_back(t);
  }
  for (const auto& r : n.relations) {
    if (r.subject == "gripper") {
      if (r.predicate == "holding") s.holding = r.object;
      else if (r.predicate == "near") s.near = r.object;
      else if (r.predicate == "at") s.at = r.object;
    } else if (r.predicate == "in" || r.predicate == "on") {
      s.support[r.subject] = r.object;
    } else if (r.predicate == "in_front_of") {
      s.in_front.insert({r.subject, r.object});
    }
  }
  return s;
}

std::string apply(Scene& s, const Action& a) {
  const std::string& x = a.object;
  if (!s.exists(x)) return x + " is not in the scene";
  Thing* t = s.thing(x);
  const std::string& op = a.operation;
  if (op == "approach") {
    if (!s.holding.empty()) return "the gripper holds " + s.holding + "; it approaches only with an empty hand";
    if (!t) return x + " cannot be approached";
    for (const auto& [o, target] : s.in_front)
      if (target == x) return o + " is in front of " + x + "; push it first";
    s.near = x;
    s.at.clear();
  } else if (op == "push") {
    if (s.near != x) return "the gripper is not near " + x;
    if (!s.holding.empty()) return "the gripper holds " + s.holding;
    for (auto it = s.in_front.begin(); it != s.in_front.end();)
      it = it->first == x ? s.in_front.erase(it) : std::next(it);
    t->x += 0.1;
  } else if (op == "grasp") {
    if (s.near != x) return "the gripper is not near " + x + "; approach it first";
    if (!s.holding.empty()) return "the gripper already holds " + s.holding;
    s.holding = x;
    s.support.erase(x);
    for (auto it = s.in_front.begin(); it != s.in_front.end();)
      it = it->first == x ? s.in_front.erase(it) : std::next(it);
  } else if (op == "move_together") {
    if (s.holding.empty()) return "the gripper holds nothing to move";
    if (x == s.holding) return "the gripper cannot move " + x + " to itself";
    s.at = x;
  } else if (op == "place") {
    if (s.holding != x) return "the gripper does not hold " + x;
    if (s.at.empty() || s.at == "basin") return "the gripper has not moved " + x + " to a place to put it (move_together first)";
    const Thing* dest = s.thing(s.at);
    if (dest && !dest->container && !kSurfaces.count(s.at) && !(x == "lid" && s.at == "kettle")) return s.at + " is not a place to put " + x;
    if (dest && dest->container && x != "lid") {
      for (const auto& o : s.inside(s.at))
        if (o == "lid") return s.at + " is closed by the lid";
    }
    s.support[x] = s.at;
    s.holding.clear();
    s.near.clear();
    s.at.clear();
  } else if (op == "pour_into") {
    const Thing* h = s.thing(s.holding);
    if (!h) return "the gripper holds nothing to pour from";
    if (h->content != "water") return s.holding + " holds no water";
    if (s.at != x) return "the gripper has not moved " + s.holding + " to " + x;
    if (x == "basin") {  // emptied down the drain
      s.thing(s.holding)->content.clear();
      return "";
    }
    if (!t || !t->container) return x + " is not a container";
    if (!s.inside(x).empty()) return x + " is not empty (" + s.inside(x)[0] + ")";
    t->content = "water";
    s.thing(s.holding)->content.clear();
  } else if (op == "stir") {
    if (s.holding != x) return "the gripper does not hold " + x;
    if (x != "sponge") return "only the sponge scrubs";
    const Thing* c = s.thing(s.at);
    if (!c || !c->container) return "the sponge is not at a container";
    if (!s.inside(s.at).empty()) return s.at + " is not empty (" + s.inside(s.at)[0] + ")";
    s.thing(s.at)->clean = true;
  } else if (op == "hold") {
    if (s.holding != x) return "the gripper does not hold " + x;
    if (s.at != "basin") return x + " is not at the basin";
    t->clean = true;
  } else {
    return "unknown operation '" + op + "'";
  }
  return "";
}

msg::SemanticNetwork network_message(const SemanticNetwork& n) {
  msg::SemanticNetwork m;
  m.attributes = static_cast<std::uint32_t>(n.attributes.size());
  m.relations = static_cast<std::uint32_t>(n.relations.size());
  m.json = to_json(n);
  return m;
}

}  // namespace sgflow::atomic
