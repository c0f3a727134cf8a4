#include "atomic.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <sstream>
#include <stdexcept>

namespace sgflow::atomic {

const std::set<std::string> kContainers = {"bowl", "cup", "kettle"};
const std::set<std::string> kFruits = {"banana", "apple", "orange", "pear", "lime"};

namespace {
const std::set<std::string> kSurfaces = {"table", "plate"};

std::string category(const std::string& id) {
  if (kContainers.count(id)) return "container";
  if (kFruits.count(id)) return "fruit";
  if (id == "plate") return "surface";
  if (id == "lid") return "lid";
  return "tool";
}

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

namespace {

// The scene a network describes (the planner's model of the twin).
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

}  // namespace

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

// ---------------------------------------------------------------------------------------------------
// Tasks.

std::optional<Task> parse_task(const std::string& instruction, std::string& error) {
  std::string s;
  for (char c : instruction) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  std::vector<std::string> w;
  {
    std::stringstream ss(s);
    std::string word;
    while (ss >> word) {
      while (!word.empty() && (word.back() == '.' || word.back() == '!' || word.back() == ',')) word.pop_back();
      if (!word.empty() && word != "the" && word != "a" && word != "an" && word != "please") w.push_back(word);
    }
  }
  auto at = [&](std::size_t k) { return k < w.size() ? w[k] : std::string(); };
  Task t;
  if (at(0) == "organize" || at(0) == "organise" || at(0) == "tidy" || at(0) == "sort") {
    t.kind = TaskKind::kOrganize;
    return t;
  }
  if ((at(0) == "put" || at(0) == "place") && w.size() == 4 && (at(2) == "onto" || at(2) == "on" || at(2) == "into" || at(2) == "in")) {
    t.kind = TaskKind::kPut;
    t.object = at(1);
    t.target = at(3);
    return t;
  }
  if (at(0) == "get" && at(1) == "cup" && at(2) == "of" && at(3) == "water" && w.size() == 4) {
    t.kind = TaskKind::kGetWater;
    t.target = "cup";
    return t;
  }
  if (at(0) == "pour" || at(0) == "point") {  // paper 003 writes task #8 "point water into kettle"
    t.kind = TaskKind::kPour;
    if (at(1) == "water" && at(2) == "from" && at(4) == "into" && w.size() == 6) {
      t.object = at(3);
      t.target = at(5);
      return t;
    }
    if (at(1) == "water" && at(2) == "into" && w.size() == 4) {
      t.target = at(3);
      return t;
    }
  }
  if (at(0) == "wash" || at(0) == "clean") {
    t.kind = TaskKind::kWash;
    if (at(1) == "green" && (at(2) == "fruits" || at(2) == "fruit") && w.size() == 3) {
      t.green_fruits = true;
      return t;
    }
    if (w.size() == 2) {
      t.object = at(1);
      return t;
    }
  }
  error = "'" + instruction + "' is not a task this planner reads (organize the desktop; put X onto/into Y; get a cup of water; pour water [from X] into Y; wash X; wash the green fruits)";
  return std::nullopt;
}

namespace {

std::vector<std::string> fruits_by_x(const Scene& s, bool green_only) {
  std::vector<const Thing*> v;
  for (const auto& t : s.things)
    if (kFruits.count(t.id) && (!green_only || t.color == "green")) v.push_back(&t);
  std::sort(v.begin(), v.end(), [](const Thing* a, const Thing* b) { return a->x < b->x; });
  std::vector<std::string> out;
  for (const Thing* t : v) out.push_back(t->id);
  return out;
}

std::string water_source(const Scene& s, const std::string& target) {
  std::vector<const Thing*> v;
  for (const auto& t : s.things)
    if (t.container && t.content == "water" && t.id != target) v.push_back(&t);
  std::sort(v.begin(), v.end(), [](const Thing* a, const Thing* b) { return (a->id == "kettle") > (b->id == "kettle") || ((a->id == "kettle") == (b->id == "kettle") && a->x < b->x); });
  return v.empty() ? "" : v.front()->id;
}

}  // namespace

std::string goal_unmet(const Scene& s, const Task& t) {
  std::string why;
  auto support = [&](const std::string& id) { auto it = s.support.find(id); return it == s.support.end() ? std::string() : it->second; };
  switch (t.kind) {
    case TaskKind::kOrganize:
      for (const auto& f : fruits_by_x(s, false))
        if (support(f) != "plate") return f + " is not on the plate";
      break;
    case TaskKind::kPut:
      if (support(t.object) != t.target) return t.object + " is not on or in " + t.target;
      break;
    case TaskKind::kGetWater:
    case TaskKind::kPour:
      if (!s.thing(t.target) || s.thing(t.target)->content != "water") return t.target + " holds no water";
      break;
    case TaskKind::kWash:
      if (t.green_fruits) {
        for (const auto& f : fruits_by_x(s, true))
          if (!s.thing(f)->clean || support(f).empty()) return f + " is not washed and put down";
      } else if (!s.thing(t.object) || !s.thing(t.object)->clean) {
        return t.object + " is not clean";
      }
      break;
  }
  if (!s.holding.empty()) return "the gripper still holds " + s.holding;
  return "";
}

bool reaches_goal(const Scene& start, const std::string& instruction, const std::vector<Action>& actions) {
  std::string error;
  const auto task = parse_task(instruction, error);
  if (!task) return false;
  Scene s = start;
  for (const auto& a : actions)
    if (!apply(s, a).empty()) return false;
  return goal_unmet(s, *task).empty();
}

// ---------------------------------------------------------------------------------------------------
// The planner: the instruction decomposed into macros (put X on D, pour H into Y, wash a container,
// wash a fruit), each expanded over the twin's model of the scene, which every emitted action updates.

namespace {

class Expander {
 public:
  explicit Expander(Scene s) : s_(std::move(s)) {}

  bool emit(const std::string& op, const std::string& obj) {
    const Action a{op, obj};
    const std::string why = apply(s_, a);
    if (!why.empty()) {
      if (error_.empty()) error_ = text(a) + " is not feasible: " + why;
      return false;
    }
    out_.push_back(a);
    return out_.size() < 200;
  }
  // Approach X, pushing aside what stands in front of it first.
  bool reach(const std::string& x) {
    std::vector<std::string> obstacles;
    for (const auto& [o, t] : s_.in_front)
      if (t == x) obstacles.push_back(o);
    std::sort(obstacles.begin(), obstacles.end(), [&](const auto& a, const auto& b) { return s_.thing(a)->x < s_.thing(b)->x; });
    for (const auto& o : obstacles)
      if (!emit("approach", o) || !emit("push", o)) return false;
    return emit("approach", x) && emit("grasp", x);
  }
  // Whatever the hand holds that the next macro does not use goes down: where it was moved to when that
  // is a surface, else on the table.
  bool free_hand(const std::string& keep) {
    if (s_.holding.empty() || s_.holding == keep) return true;
    const std::string h = s_.holding;
    if (!kSurfaces.count(s_.at) && !emit("move_together", "table")) return false;
    return emit("place", h);
  }
  // Empties a container (its lid, then what is in it, left to right) onto the table.
  bool clear(const std::string& y, bool lid_only) {
    for (const auto& o : s_.inside(y)) {
      if (lid_only && o != "lid") continue;
      if (!free_hand("") || !reach(o) || !emit("move_together", "table") || !emit("place", o)) return false;
    }
    return true;
  }
  bool put(const std::string& x, const std::string& d) {
    auto it = s_.support.find(x);
    if (it != s_.support.end() && it->second == d && s_.holding != x) return true;
    const Thing* dest = s_.thing(d);
    if (dest && dest->container && !clear(d, true)) return false;
    if (!free_hand(x)) return false;
    if (s_.holding != x && !reach(x)) return false;
    if (s_.at != d && !emit("move_together", d)) return false;
    return emit("place", x);
  }
  bool pour(const std::string& h, const std::string& y) {
    if (s_.thing(y)->content == "water") return free_hand("");
    if (!s_.inside(y).empty()) {
      if (!free_hand("") || !clear(y, false)) return false;
    }
    if (!free_hand(h)) return false;
    if (s_.holding != h && !reach(h)) return false;
    if (s_.at != y && !emit("move_together", y)) return false;
    if (s_.thing(y)->content != "water" && !emit("pour_into", y)) return false;
    return emit("move_together", "table") && emit("place", h);
  }
  bool wash_container(const std::string& y) {
    if (s_.thing(y)->clean && s_.holding != "sponge") return true;
    if (!s_.inside(y).empty()) {
      if (!free_hand("") || !clear(y, false)) return false;
    }
    if (!free_hand("sponge")) return false;
    if (s_.holding != "sponge" && !reach("sponge")) return false;
    if (!s_.thing(y)->clean) {
      if (s_.at != y && !emit("move_together", y)) return false;
      if (!emit("stir", "sponge")) return false;
    }
    return emit("move_together", "table") && emit("place", "sponge");
  }
  bool wash_fruit(const std::string& f) {
    if (s_.thing(f)->clean && s_.holding != f) return true;
    if (!free_hand(f)) return false;
    if (s_.holding != f && !reach(f)) return false;
    if (!s_.thing(f)->clean) {
      if (s_.at != "basin" && !emit("move_together", "basin")) return false;
      if (!emit("hold", f)) return false;
    }
    return emit("move_together", "plate") && emit("place", f);
  }

  Scene s_;
  std::vector<Action> out_;
  std::string error_;
};

}  // namespace

msg::SemanticNetwork network_message(const SemanticNetwork& n) {
  msg::SemanticNetwork m;
  m.attributes = static_cast<std::uint32_t>(n.attributes.size());
  m.relations = static_cast<std::uint32_t>(n.relations.size());
  m.json = to_json(n);
  return m;
}

AtomicPlan plan(const SemanticNetwork& n, const std::string& instruction) {
  const auto t0 = std::chrono::steady_clock::now();
  AtomicPlan r;
  auto done = [&](bool ok, std::string status, bool bad_input = false) {
    r.ok = ok;
    r.bad_input = bad_input;
    r.status = std::move(status);
    r.us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    return r;
  };
  std::string error;
  const auto task = parse_task(instruction, error);
  if (!task) return done(false, error, true);
  Scene scene;
  try {
    scene = scene_of(n);
  } catch (const std::exception& e) {
    return done(false, e.what(), true);
  }
  for (const auto& t : scene.things)
    if (t.id == "gripper") return done(false, "the network names an object 'gripper', the robot's own name", true);
  if (!scene.holding.empty() && !scene.thing(scene.holding)) return done(false, "the gripper holds " + scene.holding + ", which is not in the network", true);
  Expander e(scene);
  auto need = [&](const std::string& id) -> bool {
    if (scene.thing(id) || id == "table") return true;
    error = "there is no " + id + " in the scene";
    return false;
  };
  bool ok = true;
  switch (task->kind) {
    case TaskKind::kOrganize:
      if (!need("plate")) return done(false, error);
      for (const auto& f : fruits_by_x(scene, false)) ok = ok && e.put(f, "plate");
      break;
    case TaskKind::kPut:
      if (!need(task->object) || !need(task->target)) return done(false, error);
      if (task->object == task->target) return done(false, "cannot put " + task->object + " onto itself");
      ok = e.put(task->object, task->target);
      break;
    case TaskKind::kGetWater:
    case TaskKind::kPour: {
      if (!need(task->target)) return done(false, error);
      if (!scene.thing(task->target)->container) return done(false, task->target + " is not a container to pour into");
      if (scene.thing(task->target)->content == "water") {  // done but for the hand
        ok = true;
        break;
      }
      std::string source = task->object;
      if (source.empty()) source = scene.thing(scene.holding) && scene.thing(scene.holding)->content == "water" ? scene.holding : water_source(scene, task->target);
      if (source.empty()) return done(false, "no container with water to pour into " + task->target);
      if (!need(source)) return done(false, error);
      if (scene.thing(source)->content != "water") return done(false, source + " holds no water");
      ok = e.pour(source, task->target);
      break;
    }
    case TaskKind::kWash:
      if (task->green_fruits) {
        const auto green = fruits_by_x(scene, true);
        if (green.empty()) return done(false, "there is no green fruit in the scene");
        for (const auto& f : green) ok = ok && e.wash_fruit(f);
      } else {
        if (!need(task->object)) return done(false, error);
        if (kFruits.count(task->object)) ok = e.wash_fruit(task->object);
        else if (scene.thing(task->object)->container) {
          if (!need("sponge")) return done(false, error);
          ok = e.wash_container(task->object);
        } else {
          return done(false, task->object + " is neither a container nor a fruit to wash");
        }
      }
      break;
  }
  if (ok) ok = e.free_hand("");
  r.actions = e.out_;
  if (!ok) return done(false, e.error_.empty() ? "no plan" : e.error_);
  if (const std::string unmet = goal_unmet(e.s_, *task); !unmet.empty()) return done(false, "the plan leaves the goal unmet: " + unmet);
  return done(true, "ok");
}

// ---------------------------------------------------------------------------------------------------
// The dataset and its annotation protocol.

const std::map<int, std::string>& task_instructions() {
  static const std::map<int, std::string> t = {{1, "organize the desktop"},        {2, "get a cup of water"},
                                               {3, "wash the bowl"},               {4, "put banana onto plate"},
                                               {5, "pour water from cup into bowl"}, {6, "wash the green fruits"},
                                               {7, "put orange into bowl"},        {8, "pour water into kettle"}};
  return t;
}

namespace {

Scene random_scene(std::mt19937_64& rng, int task) {
  auto chance = [&](double p) { return std::uniform_real_distribution<double>(0, 1)(rng) < p; };
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  Scene s;
  std::vector<std::string> ids = {"plate", "bowl", "cup", "kettle", "sponge"};
  if (chance(0.6)) ids.push_back("lid");
  std::vector<std::string> fruit_pool = {"banana", "apple", "orange", "pear", "lime"};
  std::shuffle(fruit_pool.begin(), fruit_pool.end(), rng);
  const int n_fruits = 1 + static_cast<int>(rng() % 4);
  for (int k = 0; k < n_fruits; ++k) ids.push_back(fruit_pool[static_cast<std::size_t>(k)]);
  // Each task's objects are there.
  auto ensure = [&](const std::string& id) {
    if (std::find(ids.begin(), ids.end(), id) == ids.end()) ids.push_back(id);
  };
  if (task == 4) ensure("banana");
  if (task == 7) ensure("orange");
  if (task == 6 && std::none_of(ids.begin(), ids.end(), [](const std::string& i) { return i == "pear" || i == "lime" || i == "apple"; })) ensure("pear");
  // Distinct x positions.
  std::vector<double> xs;
  for (std::size_t k = 0; k < ids.size(); ++k) xs.push_back(-0.5 + static_cast<double>(k) * (1.0 / static_cast<double>(ids.size())) + uniform(0, 0.02));
  std::shuffle(xs.begin(), xs.end(), rng);
  for (std::size_t k = 0; k < ids.size(); ++k) {
    Thing t;
    t.id = ids[k];
    t.x = xs[k];
    t.container = kContainers.count(t.id) > 0;
    static const std::map<std::string, std::string> colors = {{"plate", "white"}, {"bowl", "blue"}, {"cup", "red"}, {"kettle", "silver"}, {"sponge", "yellow"},
                                                              {"lid", "silver"}, {"banana", "yellow"}, {"orange", "orange"}, {"pear", "green"}, {"lime", "green"}};
    t.color = t.id == "apple" ? (chance(0.5) ? "green" : "red") : colors.at(t.id);
    t.stiffness = kFruits.count(t.id) ? uniform(300, 900) : t.id == "sponge" ? uniform(30, 80) : uniform(2000, 8000);
    s.things.push_back(t);
    s.support[t.id] = "table";
  }
  if (task == 6 && std::none_of(s.things.begin(), s.things.end(), [](const Thing& t) { return kFruits.count(t.id) && t.color == "green"; }))
    s.thing(std::find_if(s.things.begin(), s.things.end(), [](const Thing& t) { return kFruits.count(t.id) > 0; })->id)->color = "green";
  // Water: the kettle for #2, the cup for #5 and #8, sometimes elsewhere.
  s.thing("kettle")->content = (task == 2 || (task != 8 && chance(0.5))) ? "water" : "";
  s.thing("cup")->content = (task == 5 || task == 8) ? "water" : (task == 2 ? "" : chance(0.3) ? "water" : "");
  if (task == 5) s.thing("bowl")->content.clear();
  // Fruit already on the plate; something dropped in a container; the lid on the kettle.
  for (auto& t : s.things)
    if (kFruits.count(t.id) && chance(0.3)) s.support[t.id] = "plate";
  if (task == 4) s.support["banana"] = "table";
  if (task == 7) s.support["orange"] = chance(0.5) ? "table" : "plate";
  if (s.thing("lid") && chance(0.5)) s.support["lid"] = "kettle";
  if (chance(0.3)) {
    std::vector<std::string> smalls;
    for (const auto& t : s.things)
      if ((kFruits.count(t.id) || t.id == "sponge") && !(task == 4 && t.id == "banana") && !(task == 7 && t.id == "orange")) smalls.push_back(t.id);
    if (!smalls.empty()) {
      const std::string o = smalls[rng() % smalls.size()];
      const std::string c = chance(0.6) ? "bowl" : "cup";
      if (!(o == "sponge" && task == 3)) s.support[o] = c;
    }
  }
  // An obstacle in front of an object on the table.
  if (chance(0.25)) {
    const Thing& a = s.things[rng() % s.things.size()];
    const Thing& b = s.things[rng() % s.things.size()];
    if (a.id != b.id && s.support[a.id] == "table" && s.support[b.id] == "table" && a.id != "lid") s.in_front.insert({a.id, b.id});
  }
  return s;
}

// Whether the world allows the task at all: its objects are there, water is where a pour needs it (or the
// target already holds some), there is a green fruit to wash. A fact of the world, asked of the world:
// whether the annotator reaches the goal is not asked, so samples are kept either way and the protocol is
// measured on the scenes it fails too.
bool feasible(const Scene& s, int task) {
  auto water = [&](const std::string& id) { return s.thing(id) != nullptr && s.thing(id)->content == "water"; };
  auto water_besides = [&](const std::string& id) {
    return std::any_of(s.things.begin(), s.things.end(), [&](const Thing& t) { return t.id != id && t.container && t.content == "water"; });
  };
  switch (task) {
    case 1: return s.thing("plate") != nullptr;
    case 2: return s.thing("cup") != nullptr && (water("cup") || water_besides("cup"));
    case 3: return s.thing("bowl") != nullptr && s.thing("sponge") != nullptr;
    case 4: return s.thing("banana") != nullptr && s.thing("plate") != nullptr;
    case 5: return s.thing("bowl") != nullptr && (water("bowl") || water("cup"));
    case 6: return !fruits_by_x(s, true).empty();
    case 7: return s.thing("orange") != nullptr && s.thing("bowl") != nullptr;
    case 8: return s.thing("kettle") != nullptr && (water("kettle") || water_besides("kettle"));
    default: return false;
  }
}

}  // namespace

std::vector<Sample> generate_samples(int task, int count, std::uint64_t seed, bool interference) {
  std::mt19937_64 rng(seed * 1000003ULL + static_cast<std::uint64_t>(task));
  std::vector<Sample> out;
  for (int tries = 0; static_cast<int>(out.size()) < count && tries < count * 100; ++tries) {
    Scene s = random_scene(rng, task);
    if (!feasible(s, task)) continue;
    Sample smp;
    smp.task = task;
    smp.instruction = task_instructions().at(task);
    if (interference) {
      // Run part of the annotated sequence, then change the scene or the task.
      const std::vector<Action> seq = annotate(s, task);
      const std::size_t k = 1 + rng() % std::max<std::size_t>(1, seq.size() - 1);
      for (std::size_t i = 0; i < k && i < seq.size(); ++i) apply(s, seq[i]);
      const int kind = static_cast<int>(rng() % 5);
      std::vector<std::string> loose;
      for (const auto& t : s.things)
        if ((kFruits.count(t.id) || t.id == "sponge") && t.id != s.holding) loose.push_back(t.id);
      if (kind == 0 && !loose.empty()) {
        const std::string o = loose[rng() % loose.size()];
        const std::string c = rng() % 2 ? "bowl" : "cup";
        s.support[o] = c;
        smp.interference = o + " dropped into " + c;
      } else if (kind == 1 && s.thing("lid") && s.holding != "lid") {
        s.support["lid"] = "kettle";
        smp.interference = "lid put on the kettle";
      } else if (kind == 2 && s.things.size() > 2) {
        const Thing& a = s.things[rng() % s.things.size()];
        const Thing& b = s.things[rng() % s.things.size()];
        if (a.id != b.id && a.id != s.holding && b.id != s.holding && a.id != "lid" && s.support.count(a.id) && s.support.count(b.id)) {
          s.in_front.insert({a.id, b.id});
          smp.interference = a.id + " moved in front of " + b.id;
        }
      } else if (kind == 3) {
        int other = 1 + static_cast<int>(rng() % 6);
        if (other == task) other = other % 6 + 1;
        if (feasible(s, other)) {
          smp.task = other;
          smp.instruction = task_instructions().at(other);
          smp.interference = "task switched from #" + std::to_string(task) + " to #" + std::to_string(other);
        }
      } else if (kind == 4) {
        for (const std::string f : {"banana", "apple", "orange", "pear", "lime"}) {
          if (s.thing(f)) continue;
          Thing t;
          t.id = f;
          t.x = std::uniform_real_distribution<double>(-0.55, 0.55)(rng);
          t.color = f == "apple" ? "green" : f == "banana" ? "yellow" : f == "orange" ? "orange" : "green";
          t.stiffness = 500;
          s.things.push_back(t);
          s.support[f] = "table";
          smp.interference = "a " + f + " appeared";
          break;
        }
      }
      if (smp.interference.empty() || !feasible(s, smp.task)) continue;
    }
    smp.scene = s;
    smp.expected = annotate(s, smp.task);
    out.push_back(std::move(smp));
  }
  return out;
}

}  // namespace sgflow::atomic
