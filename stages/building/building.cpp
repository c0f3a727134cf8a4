#include "building.hpp"
#include "language.hpp"

#include "pddl.hpp"
#include "search.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <chrono>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <sstream>

namespace sgflow::building {

using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

template <class V>
auto find_id(V& v, const std::string& id) -> decltype(&v[0]) {
  for (auto& x : v)
    if (x.id == id) return &x;
  return nullptr;
}

bool looks_like_id(const std::string& w) {
  static const std::regex re("[a-z][a-z_]*_[0-9]+");
  return std::regex_match(w, re);
}

// Room adjacency (both directions) and breadth-first search over it: every room reached from `from`
// with the room it was reached from ("" for `from`) and its distance in gotos.
using Adjacency = std::map<std::string, std::vector<std::string>>;
Adjacency adjacency(const Building& b) {
  Adjacency adj;
  for (const auto& [x, y] : b.connections) {
    adj[x].push_back(y);
    adj[y].push_back(x);
  }
  return adj;
}
struct Reached {
  std::map<std::string, std::string> parent;
  std::map<std::string, int> distance;
};
Reached breadth_first(const Adjacency& adj, const std::string& from) {
  Reached r;
  r.parent[from] = "";
  r.distance[from] = 0;
  std::vector<std::string> frontier{from};
  while (!frontier.empty()) {
    std::vector<std::string> next;
    for (const auto& room : frontier) {
      auto it = adj.find(room);
      if (it == adj.end()) continue;
      for (const auto& n : it->second)
        if (r.parent.emplace(n, room).second) {
          r.distance[n] = r.distance[room] + 1;
          next.push_back(n);
        }
    }
    frontier = std::move(next);
  }
  return r;
}

std::string words(const std::string& cls) {  // potted_plant -> "potted plant"
  std::string s = cls;
  std::replace(s.begin(), s.end(), '_', ' ');
  return s;
}

const char* article(const std::string& cls) { return std::string("aeiou").find(cls.empty() ? 'x' : cls[0]) != std::string::npos ? "an" : "a"; }

}  // namespace

const char* affordance_name(Affordance a) {
  switch (a) {
    case Affordance::kOpenable: return "openable";
    case Affordance::kSwitchable: return "switchable";
    case Affordance::kPassive: break;
  }
  return "passive";
}

const Room* Building::room(const std::string& id) const { return find_id(rooms, id); }
const Asset* Building::asset(const std::string& id) const { return find_id(assets, id); }
Asset* Building::asset(const std::string& id) { return find_id(assets, id); }
const Item* Building::item(const std::string& id) const { return find_id(items, id); }
Item* Building::item(const std::string& id) { return find_id(items, id); }

bool Building::adjacent(const std::string& a, const std::string& b) const {
  for (const auto& [x, y] : connections)
    if ((x == a && y == b) || (x == b && y == a)) return true;
  return false;
}

std::string Building::room_of_item(const Item& i) const {
  if (i.at.empty()) return agent.room;
  if (const Asset* s = asset(i.at)) return s->room;
  return i.at;
}

std::size_t Building::node_count() const { return rooms.size() + assets.size() + items.size() + 1; }

void Building::check(const std::string& source) const {
  std::set<std::string> ids;
  auto unique = [&](const std::string& id, const char* what) {
    if (id.empty()) throw BuildingError(source + ": " + what + " without an id");
    if (!ids.insert(id).second) throw BuildingError(source + ": '" + id + "' is used twice; node ids must be unique");
  };
  for (const auto& r : rooms) {
    unique(r.id, "a room");
    if (!r.floor.empty() && std::find(floors.begin(), floors.end(), r.floor) == floors.end())
      throw BuildingError(source + ": room '" + r.id + "' is on floor '" + r.floor + "', which is not among the floors");
  }
  for (const auto& [a, b] : connections) {
    for (const auto* r : {&a, &b})
      if (!room(*r)) throw BuildingError(source + ": room_connections names '" + *r + "', which is not a room");
    if (a == b) throw BuildingError(source + ": room_connections joins '" + a + "' to itself");
  }
  for (const auto& s : assets) {
    unique(s.id, "an asset");
    if (!room(s.room)) throw BuildingError(source + ": asset '" + s.id + "' is in '" + s.room + "', which is not a room");
  }
  for (const auto& i : items) {
    unique(i.id, "an object");
    if (i.at.empty()) {
      if (agent.holding != i.id) throw BuildingError(source + ": object '" + i.id + "' is nowhere (no 'at') and the agent does not hold it");
    } else if (!asset(i.at) && !room(i.at)) {
      throw BuildingError(source + ": object '" + i.id + "' is at '" + i.at + "', which is neither an asset nor a room");
    }
  }
  if (!room(agent.room)) throw BuildingError(source + ": the agent is in '" + agent.room + "', which is not a room");
  if (!agent.accessed.empty()) {
    const Asset* s = asset(agent.accessed);
    if (!s || s->room != agent.room) throw BuildingError(source + ": the agent has accessed '" + agent.accessed + "', which is not an asset of its room");
  }
  if (!agent.holding.empty()) {
    const Item* i = item(agent.holding);
    if (!i || !i->at.empty()) throw BuildingError(source + ": the agent holds '" + agent.holding + "', which is not an object in its hand (its 'at' must be empty)");
  }
}

std::string node_class(const std::string& id) {
  const auto u = id.find_last_of('_');
  if (u == std::string::npos || u + 1 >= id.size()) return id;
  for (std::size_t k = u + 1; k < id.size(); ++k)
    if (!std::isdigit(static_cast<unsigned char>(id[k]))) return id;
  return id.substr(0, u);
}

// ---------------------------------------------------------------------------------------------------
// JSON.

std::string to_json(const Building& b, bool pretty) {
  json j;
  j["name"] = b.name;
  j["floors"] = b.floors;
  j["rooms"] = json::array();
  for (const auto& r : b.rooms) j["rooms"].push_back({{"id", r.id}, {"floor", r.floor}});
  j["room_connections"] = json::array();
  for (const auto& [a, c] : b.connections) j["room_connections"].push_back({a, c});
  j["assets"] = json::array();
  for (const auto& s : b.assets) {
    json a = {{"id", s.id}, {"room", s.room}, {"affordance", affordance_name(s.affordance)}};
    if (s.affordance == Affordance::kOpenable) a["state"] = s.open ? "open" : "closed";
    if (s.affordance == Affordance::kSwitchable) a["state"] = s.on ? "on" : "off";
    j["assets"].push_back(a);
  }
  j["objects"] = json::array();
  for (const auto& i : b.items) j["objects"].push_back({{"id", i.id}, {"at", i.at}});
  j["agent"] = {{"room", b.agent.room}, {"accessed", b.agent.accessed}, {"holding", b.agent.holding}};
  return pretty ? j.dump(2) : j.dump();
}

msg::BuildingGraph graph_message(const Building& b) {
  msg::BuildingGraph m;
  m.name = b.name;
  m.floors = static_cast<std::uint32_t>(b.floors.size());
  m.rooms = static_cast<std::uint32_t>(b.rooms.size());
  m.nodes = static_cast<std::uint32_t>(b.floors.size() + b.rooms.size() + b.assets.size() + b.items.size() + 1);
  m.json = to_json(b);
  return m;
}

Building from_json(const std::string& text, const std::string& source) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number too large (fuzz_scene_json)
    throw BuildingError(source + ": not JSON: " + e.what());
  }
  Building b;
  auto str = [&](const json& o, const char* key, const std::string& where, bool required = true) -> std::string {
    if (!o.is_object()) throw BuildingError(source + ": " + where + " must be an object");
    auto it = o.find(key);
    if (it == o.end() || it->is_null()) {
      if (required) throw BuildingError(source + ": " + where + " has no '" + key + "'");
      return "";
    }
    if (!it->is_string()) throw BuildingError(source + ": " + where + "." + key + " must be a string");
    return it->get<std::string>();
  };
  auto array = [&](const char* key, bool required) -> const json& {
    static const json empty = json::array();
    auto it = j.find(key);
    if (it == j.end()) {
      if (required) throw BuildingError(source + ": no '" + std::string(key) + "' list");
      return empty;
    }
    if (!it->is_array()) throw BuildingError(source + ": '" + std::string(key) + "' must be a list");
    return *it;
  };
  if (!j.is_object()) throw BuildingError(source + ": the scene graph must be a JSON object");
  b.name = j.value("name", std::string());
  for (const auto& f : array("floors", false)) {
    if (!f.is_string()) throw BuildingError(source + ": floors must be strings");
    b.floors.push_back(f.get<std::string>());
  }
  const auto& rooms = array("rooms", true);
  for (std::size_t k = 0; k < rooms.size(); ++k) {
    const std::string w = "rooms[" + std::to_string(k) + "]";
    b.rooms.push_back(Room{str(rooms[k], "id", w), str(rooms[k], "floor", w, false)});
  }
  const auto& con = array("room_connections", true);
  for (std::size_t k = 0; k < con.size(); ++k) {
    const auto& c = con[k];
    if (!c.is_array() || c.size() != 2 || !c[0].is_string() || !c[1].is_string())
      throw BuildingError(source + ": room_connections[" + std::to_string(k) + "] must be a pair of room ids");
    b.connections.emplace_back(c[0].get<std::string>(), c[1].get<std::string>());
  }
  const auto& assets = array("assets", false);
  for (std::size_t k = 0; k < assets.size(); ++k) {
    const std::string w = "assets[" + std::to_string(k) + "]";
    Asset s{str(assets[k], "id", w), str(assets[k], "room", w)};
    const std::string aff = str(assets[k], "affordance", w, false);
    const std::string state = str(assets[k], "state", w, false);
    if (aff == "openable") {
      s.affordance = Affordance::kOpenable;
      if (state != "" && state != "open" && state != "closed") throw BuildingError(source + ": " + w + " '" + s.id + "': an openable asset's state is open or closed, not '" + state + "'");
      s.open = state == "open";
    } else if (aff == "switchable") {
      s.affordance = Affordance::kSwitchable;
      if (state != "" && state != "on" && state != "off") throw BuildingError(source + ": " + w + " '" + s.id + "': a switchable asset's state is on or off, not '" + state + "'");
      s.on = state == "on";
    } else if (aff != "" && aff != "passive") {
      throw BuildingError(source + ": " + w + " '" + s.id + "': affordance '" + aff + "' is not openable, switchable or passive");
    }
    b.assets.push_back(s);
  }
  const auto& objects = array("objects", false);
  for (std::size_t k = 0; k < objects.size(); ++k) {
    const std::string w = "objects[" + std::to_string(k) + "]";
    b.items.push_back(Item{str(objects[k], "id", w), str(objects[k], "at", w, false)});
  }
  if (!j.contains("agent")) throw BuildingError(source + ": no 'agent'");
  b.agent.room = str(j["agent"], "room", "agent");
  b.agent.accessed = str(j["agent"], "accessed", "agent", false);
  b.agent.holding = str(j["agent"], "holding", "agent", false);
  b.check(source);
  return b;
}

Building load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw BuildingError(path + ": cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  return from_json(ss.str(), path);
}

// ---------------------------------------------------------------------------------------------------
// Taskography.

namespace {

std::string phrase_goal(const Building& b, const Goal& g) {
  const Asset* s = b.asset(g.asset);
  const std::string room = s ? " in " + s->room : "";
  if (g.switch_to) return std::string("turn ") + (*g.switch_to ? "on " : "off ") + g.asset + room;
  if (g.open_to) return std::string(*g.open_to ? "open " : "close ") + g.asset + room;
  const std::string prep = s && s->affordance == Affordance::kOpenable ? " in " : " on ";
  const std::string what = g.item.empty() ? std::string(article(g.item_class)) + " " + words(g.item_class) : g.item;
  return what + prep + g.asset + room;
}

std::string phrase_task(const Building& b, const std::vector<Goal>& goals, int verb) {
  static const char* verbs[] = {"Please move", "Please bring", "Put", "Please place"};
  std::string s;
  for (std::size_t k = 0; k < goals.size(); ++k) {
    if (k == 0) s += goals[k].state_goal() ? "Please " : std::string(verbs[verb % 4]) + " ";
    else s += goals[k].state_goal() ? ", and then " : ", and ";
    s += phrase_goal(b, goals[k]);
  }
  return s + ".";
}

}  // namespace

Imported import_taskography(const std::string& domain_path, const std::string& problem_path) {
  pddl::Domain d;
  pddl::Problem p;
  try {
    d = pddl::load_domain(domain_path);
    p = pddl::load_problem(d, problem_path);
  } catch (const std::exception& e) {
    throw BuildingError(e.what());
  }
  // The predicates read below and how many of their arguments are read: a domain that declares one with
  // fewer is not a Taskography domain (fuzz_taskography: the import read past the atom's arguments).
  static const std::map<std::string, std::size_t> kArguments = {
      {"placeinroom", 2}, {"locationinplace", 2}, {"receptacleatlocation", 2}, {"itematlocation", 2}, {"roomsconnected", 2},
      {"receptacleopeningtype", 1}, {"receptacleopened", 1}, {"inreceptacle", 2}, {"inroom", 2}, {"holds", 2}};
  for (const auto& predicate : d.predicates) {
    const auto need = kArguments.find(predicate.name);
    if (need != kArguments.end() && predicate.types.size() < need->second) {
      throw BuildingError(domain_path + ": predicate " + predicate.name + " takes " + std::to_string(predicate.types.size()) +
                          " arguments; a Taskography domain gives it " + std::to_string(need->second));
    }
  }
  static const std::regex room_re("room([0-9]+)_(.+)"), rec_re("receptacle([0-9]+)_(.+)"), item_re("item([0-9]+)_(.+?)_(small|medium|large)item"),
      floor_re(".*_room([0-9]+)_floor([A-Za-z0-9]+)");
  std::map<std::string, std::string> rename;
  std::smatch m;
  // std::regex recurses once per character: a 30 000-character object name overflowed the stack
  // (fuzz_taskography). Taskography's names are short; a longer one keeps its name as it is.
  constexpr std::size_t kLongestMatchedName = 256;
  const auto matches = [&m](const std::string& name, const std::regex& re) {
    return name.size() <= kLongestMatchedName && std::regex_match(name, m, re);
  };
  Imported out;
  Building& b = out.building;
  b.name = p.name;
  const auto type_of = [&](int obj) { return d.types[p.object_types[obj]].name; };
  std::map<std::string, std::string> floor_of_room;  // room number -> floor
  for (std::size_t k = 0; k < p.objects.size(); ++k) {
    const std::string& o = p.objects[k];
    const std::string t = type_of(static_cast<int>(k));
    if (t == "room" && matches(o, room_re)) rename[o] = m[2].str() + "_" + m[1].str();
    else if (t == "receptacle" && matches(o, rec_re)) rename[o] = m[2].str() + "_" + m[1].str();
    else if (t == "item" && matches(o, item_re)) rename[o] = m[2].str() + "_" + m[1].str();
    else if (t == "location" && matches(o, floor_re)) floor_of_room[m[1].str()] = "floor_" + m[2].str();
    else rename[o] = o;
  }
  auto name = [&](int obj) { return rename.count(p.objects[obj]) ? rename[p.objects[obj]] : p.objects[obj]; };
  std::map<std::string, std::string> place_room, location_place, receptacle_location, item_location;
  std::set<std::pair<std::string, std::string>> con;
  std::set<std::string> openable, opened;
  std::map<std::string, std::string> in_receptacle;
  for (const auto& a : p.init) {
    const std::string& pred = d.predicates[a.predicate].name;
    auto arg = [&](int k) { return p.objects[a.args[k]]; };
    if (pred == "placeinroom") place_room[arg(0)] = arg(1);
    else if (pred == "locationinplace") location_place[arg(0)] = arg(1);
    else if (pred == "receptacleatlocation") receptacle_location[arg(0)] = arg(1);
    else if (pred == "itematlocation") item_location[arg(0)] = arg(1);
    else if (pred == "roomsconnected") {
      auto x = name(a.args[0]), y = name(a.args[1]);
      if (x != y) con.insert(std::minmax(x, y));
    } else if (pred == "receptacleopeningtype") openable.insert(arg(0));
    else if (pred == "receptacleopened") opened.insert(arg(0));
    else if (pred == "inreceptacle") in_receptacle[arg(0)] = arg(1);
    else if (pred == "inroom") b.agent.room = name(a.args[1]);
    else if (pred == "holds") b.agent.holding = name(a.args[1]);
  }
  auto room_of_location = [&](const std::string& loc) -> std::string {
    auto pl = location_place.find(loc);
    if (pl == location_place.end()) return "";
    auto r = place_room.find(pl->second);
    return r == place_room.end() ? "" : rename[r->second];
  };
  std::set<std::string> floors;
  for (std::size_t k = 0; k < p.objects.size(); ++k) {
    const std::string& o = p.objects[k];
    const std::string t = type_of(static_cast<int>(k));
    if (t == "room") {
      std::string floor;
      if (matches(o, room_re) && floor_of_room.count(m[1].str())) floor = floor_of_room[m[1].str()];
      if (!floor.empty()) floors.insert(floor);
      b.rooms.push_back(Room{rename[o], floor});
    } else if (t == "receptacle") {
      Asset s{rename[o], room_of_location(receptacle_location[o])};
      const std::string cls = node_class(s.id);
      if (openable.count(o)) {
        s.affordance = Affordance::kOpenable;
        s.open = opened.count(o) > 0;
      } else if (cls == "sink" || cls == "toilet") {
        s.affordance = Affordance::kSwitchable;
      }
      if (s.room.empty()) throw BuildingError(problem_path + ": receptacle " + o + " has no location in a room");
      b.assets.push_back(s);
    } else if (t == "item") {
      Item i{rename[o], ""};
      if (in_receptacle.count(o)) i.at = rename[in_receptacle[o]];
      else if (item_location.count(o)) i.at = room_of_location(item_location[o]);
      if (i.at.empty() && b.agent.holding != i.id) throw BuildingError(problem_path + ": item " + o + " is neither in a receptacle nor at a location");
      b.items.push_back(i);
    }
  }
  b.floors.assign(floors.begin(), floors.end());
  b.connections.assign(con.begin(), con.end());
  b.check(problem_path);
  std::vector<Goal> goals;
  for (const auto& g : p.goal) {
    if (g.negated || d.predicates[g.atom.predicate].name != "inreceptacle") continue;
    goals.push_back(Goal{name(g.atom.args[0]), "", name(g.atom.args[1]), std::nullopt, std::nullopt});
  }
  if (!goals.empty()) out.instruction = phrase_task(b, goals, 0);
  out.goals = goals;
  return out;
}

// ---------------------------------------------------------------------------------------------------
// The generator.

Building generate(const GenerateOptions& o) {
  std::mt19937_64 rng(o.seed);
  auto pick = [&](int n) { return static_cast<int>(std::uniform_int_distribution<int>(0, n - 1)(rng)); };
  auto chance = [&](double p) { return std::uniform_real_distribution<double>(0, 1)(rng) < p; };
  struct Kind {
    const char* room;
    std::vector<std::pair<const char*, Affordance>> assets;
  };
  static const std::vector<Kind> kinds = {
      {"kitchen", {{"fridge", Affordance::kOpenable}, {"microwave", Affordance::kOpenable}, {"sink", Affordance::kSwitchable}, {"table", Affordance::kPassive}, {"counter", Affordance::kPassive}}},
      {"bedroom", {{"bed", Affordance::kPassive}, {"wardrobe", Affordance::kOpenable}, {"desk", Affordance::kPassive}}},
      {"bathroom", {{"sink", Affordance::kSwitchable}, {"toilet", Affordance::kSwitchable}, {"cabinet", Affordance::kOpenable}}},
      {"living_room", {{"couch", Affordance::kPassive}, {"coffee_table", Affordance::kPassive}, {"shelf", Affordance::kPassive}}},
      {"dining_room", {{"dining_table", Affordance::kPassive}, {"chair", Affordance::kPassive}, {"cupboard", Affordance::kOpenable}}},
      {"home_office", {{"desk", Affordance::kPassive}, {"bookshelf", Affordance::kPassive}, {"chair", Affordance::kPassive}}},
  };
  static const std::vector<const char*> classes = {"apple", "banana", "bottle", "cup", "bowl", "book", "tv", "vase", "teddy_bear", "laptop", "plate", "remote"};
  Building b;
  b.name = "generated seed=" + std::to_string(o.seed) + " floors=" + std::to_string(o.floors) + " rooms=" + std::to_string(o.rooms_per_floor);
  int next = 1;
  auto id = [&](const std::string& cls) { return cls + "_" + std::to_string(next++); };
  std::string previous_stairs;
  for (int f = 0; f < std::max(1, o.floors); ++f) {
    const std::string floor = "floor_" + std::string(1, static_cast<char>('A' + f));
    b.floors.push_back(floor);
    const int n_corridors = std::max(1, o.rooms_per_floor / 4);
    std::vector<std::string> corridors;
    for (int c = 0; c < n_corridors; ++c) {
      corridors.push_back(id("corridor"));
      b.rooms.push_back(Room{corridors.back(), floor});
      if (c > 0) b.connections.emplace_back(corridors[c - 1], corridors[c]);
    }
    if (o.floors > 1) {
      const std::string stairs = id("staircase");
      b.rooms.push_back(Room{stairs, floor});
      b.connections.emplace_back(stairs, corridors[pick(n_corridors)]);
      if (!previous_stairs.empty()) b.connections.emplace_back(previous_stairs, stairs);
      previous_stairs = stairs;
    }
    std::string last_room;
    for (int r = 0; r < o.rooms_per_floor; ++r) {
      const Kind& k = kinds[(r < static_cast<int>(kinds.size()) && f == 0) ? r : pick(static_cast<int>(kinds.size()))];
      const std::string room = id(k.room);
      b.rooms.push_back(Room{room, floor});
      b.connections.emplace_back(room, corridors[pick(n_corridors)]);
      if (!last_room.empty() && chance(0.25) && !b.adjacent(room, last_room)) b.connections.emplace_back(room, last_room);  // a door between rooms
      last_room = room;
      for (const auto& [cls, aff] : k.assets) {
        if (!chance(0.8)) continue;
        Asset s{id(cls), room, aff};
        b.assets.push_back(s);
      }
      for (int i = 0; i < o.items_per_room; ++i) {
        // Mostly on the room's assets, some on the floor.
        std::vector<std::string> here;
        for (const auto& s : b.assets)
          if (s.room == room) here.push_back(s.id);
        const std::string at = here.empty() || chance(0.15) ? room : here[pick(static_cast<int>(here.size()))];
        b.items.push_back(Item{id(classes[pick(static_cast<int>(classes.size()))]), at});
      }
    }
  }
  b.agent.room = b.rooms[pick(static_cast<int>(b.rooms.size()))].id;
  b.check(b.name);
  return b;
}

// ---------------------------------------------------------------------------------------------------
// Steps and the simulator.

namespace {
const std::vector<std::string> kActions = {"goto", "access", "pickup", "release", "open", "close", "turn_on", "turn_off"};
}

std::string step_text(const Step& s) { return s.action + "(" + s.argument + ")"; }

std::optional<Step> parse_step(const std::string& text, std::string& error) {
  static const std::regex re(R"(\s*([a-z_]+)\s*\(\s*'?\"?([A-Za-z0-9_]+)'?\"?\s*\)\s*)");
  std::smatch m;
  if (!std::regex_match(text, m, re)) {
    error = "'" + text + "' is not of the form action(argument)";
    return std::nullopt;
  }
  Step s{m[1].str(), m[2].str()};
  if (std::find(kActions.begin(), kActions.end(), s.action) == kActions.end()) {
    error = "'" + text + "': unknown action '" + s.action + "' (goto, access, pickup, release, open, close, turn_on, turn_off)";
    return std::nullopt;
  }
  return s;
}

Execution execute(const Building& start, const std::vector<Step>& plan) {
  Execution ex;
  ex.final = start;
  Building& b = ex.final;
  for (std::size_t k = 0; k < plan.size(); ++k) {
    const Step& s = plan[k];
    const std::string& x = s.argument;
    std::string why;
    Asset* asset = b.asset(x);
    Item* item = b.item(x);
    auto need_accessed = [&]() -> bool {
      if (!asset) {
        why = b.room(x) || item ? x + " is not an asset" : x + " is not a node of the scene graph";
        return false;
      }
      if (asset->room != b.agent.room) {
        why = x + " is in " + asset->room + ", not in the agent's room " + b.agent.room;
        return false;
      }
      if (b.agent.accessed != x) {
        why = "the agent has not accessed " + x + "; access(" + x + ") first";
        return false;
      }
      return true;
    };
    if (s.action == "goto") {
      if (!b.room(x)) why = x + (asset || item ? " is not a room" : " is not a node of the scene graph");
      else if (x == b.agent.room) why = "the agent is already in " + x;
      else if (!b.adjacent(b.agent.room, x)) why = b.agent.room + " and " + x + " are not adjacent! Follow room transition rules.";
      else {
        b.agent.room = x;
        b.agent.accessed.clear();
      }
    } else if (s.action == "access") {
      if (!asset) why = b.room(x) || item ? x + " is not an asset" : x + " is not a node of the scene graph";
      else if (asset->room != b.agent.room) why = x + " is in " + asset->room + ", not in the agent's room " + b.agent.room;
      else b.agent.accessed = x;
    } else if (s.action == "open" || s.action == "close") {
      if (need_accessed()) {
        const bool open = s.action == "open";
        if (asset->affordance != Affordance::kOpenable) why = x + " cannot be opened or closed (it is " + affordance_name(asset->affordance) + ")";
        else if (asset->open == open) why = x + " is already " + (open ? "open" : "closed");
        else asset->open = open;
      }
    } else if (s.action == "turn_on" || s.action == "turn_off") {
      if (need_accessed()) {
        const bool on = s.action == "turn_on";
        if (asset->affordance != Affordance::kSwitchable) why = x + " cannot be switched (it is " + affordance_name(asset->affordance) + ")";
        else if (asset->on == on) why = x + " is already " + (on ? "on" : "off");
        else asset->on = on;
      }
    } else if (s.action == "pickup") {
      if (!item) why = b.room(x) || asset ? x + " is not an object" : x + " is not a node of the scene graph";
      else if (!b.agent.holding.empty()) why = "the agent already holds " + b.agent.holding;
      else if (const Asset* host = b.asset(item->at)) {
        if (host->room != b.agent.room) why = x + " is in " + host->room + ", not in the agent's room " + b.agent.room;
        else if (b.agent.accessed != host->id) why = x + " is at " + host->id + ", which the agent has not accessed; access(" + host->id + ") first";
        else if (host->affordance == Affordance::kOpenable && !host->open) why = x + " is inside " + host->id + ", which is closed; open(" + host->id + ") first";
      } else if (item->at != b.agent.room) {
        why = x + " is in " + item->at + ", not in the agent's room " + b.agent.room;
      }
      if (why.empty()) {
        item->at.clear();
        b.agent.holding = x;
      }
    } else if (s.action == "release") {
      if (!item) why = b.room(x) || asset ? x + " is not an object" : x + " is not a node of the scene graph";
      else if (b.agent.holding != x) why = "the agent does not hold " + x;
      else if (b.agent.accessed.empty()) why = "release(" + x + ") needs an accessed asset to put it at; access one first";
      else {
        const Asset* host = b.asset(b.agent.accessed);
        if (host->affordance == Affordance::kOpenable && !host->open) why = host->id + " is closed; open(" + host->id + ") before putting " + x + " in it";
        else {
          item->at = host->id;
          b.agent.holding.clear();
        }
      }
    } else {
      why = "unknown action '" + s.action + "'";
    }
    if (!why.empty()) {
      ex.failed_step = static_cast<int>(k) + 1;
      ex.reason = "step " + std::to_string(k + 1) + " " + step_text(s) + ": " + why;
      return ex;
    }
  }
  ex.executable = true;
  return ex;
}

// ---------------------------------------------------------------------------------------------------
// Instructions and goals.

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::vector<std::string> split_words(const std::string& s) {
  std::vector<std::string> out;
  std::string w;
  for (char c : s) {
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '_') w += c;
    else if (!w.empty()) {
      out.push_back(w);
      w.clear();
    }
  }
  if (!w.empty()) out.push_back(w);
  return out;
}

std::vector<std::string> split_clauses(std::string s) {
  for (const char* sep : {", and then ", " and then ", ", then ", " then ", ", and ", ";"}) {
    std::string::size_type at;
    while ((at = s.find(sep)) != std::string::npos) s.replace(at, std::strlen(sep), "|");
  }
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string part;
  while (std::getline(ss, part, '|'))
    if (!split_words(part).empty()) out.push_back(part);
  return out;
}

}  // namespace

std::vector<Goal> parse_instruction(const Building& b, const std::string& instruction, std::string& error) {
  error.clear();
  std::set<std::string> classes;
  for (const auto& i : b.items) classes.insert(node_class(i.id));
  std::vector<Goal> goals;
  const std::string text = lower(instruction);
  for (const std::string& clause : split_clauses(text)) {
    const auto w = split_words(clause);
    std::string target, room;
    std::vector<std::string> ids;
    for (const auto& t : w) {
      if (!looks_like_id(t)) continue;
      if (b.asset(t)) {
        if (!target.empty()) {
          error = "'" + clause + "' names two assets (" + target + ", " + t + "); say one place per clause";
          return {};
        }
        target = t;
      } else if (b.room(t)) {
        room = t;
      } else if (b.item(t)) {
        ids.push_back(t);
      } else {
        error = "'" + t + "' is not a node of the scene graph (no room, asset or object has this id)";
        return {};
      }
    }
    const bool on = clause.find("turn on") != std::string::npos || clause.find("switch on") != std::string::npos;
    const bool off = clause.find("turn off") != std::string::npos || clause.find("switch off") != std::string::npos;
    if (target.empty()) {
      error = room.empty() ? "'" + clause + "' names no asset to put things at" : "'" + clause + "' names the room " + room + " but no asset in it to put things at";
      return {};
    }
    const Asset* s = b.asset(target);
    if (!room.empty() && s->room != room) {
      error = target + " is in " + s->room + ", not in " + room;
      return {};
    }
    if (on || off) {
      if (s->affordance != Affordance::kSwitchable) {
        error = target + " cannot be switched (it is " + affordance_name(s->affordance) + ")";
        return {};
      }
      goals.push_back(Goal{"", "", target, on, std::nullopt});
      continue;
    }
    for (const auto& id : ids) goals.push_back(Goal{id, "", target, std::nullopt, std::nullopt});
    // "a book", "an apple", "one potted plant", "any cup": the longest class after the article.
    for (std::size_t k = 0; k < w.size(); ++k) {
      if (w[k] != "a" && w[k] != "an" && w[k] != "one" && w[k] != "any") continue;
      std::string best;
      std::string cls;
      for (std::size_t n = k + 1; n < w.size() && n < k + 4; ++n) {
        cls += (cls.empty() ? "" : "_") + w[n];
        if (classes.count(cls)) best = cls;
      }
      if (best.empty()) {
        const std::string word = k + 1 < w.size() ? w[k + 1] : "";
        if (word.empty() || looks_like_id(word)) continue;
        error = "no object of class '" + word + "' in the scene graph";
        return {};
      }
      goals.push_back(Goal{"", best, target, std::nullopt, std::nullopt});
    }
    if (goals.empty() || goals.back().asset != target) {
      error = "'" + clause + "' names no object to move (an object id, or 'a CLASS')";
      return {};
    }
  }
  if (goals.empty()) error = "the instruction names no task";
  return goals;
}

std::string check_goals(const Building& b, const std::vector<Goal>& goals) {
  std::set<std::string> used;
  std::vector<const Goal*> open;
  for (const auto& g : goals) {
    if (g.switch_to) {
      const Asset* s = b.asset(g.asset);
      if (!s || s->on != *g.switch_to) return g.asset + " is not " + (*g.switch_to ? "on" : "off") + ", replan!";
    } else if (g.open_to) {
      const Asset* s = b.asset(g.asset);
      if (!s || s->open != *g.open_to) return g.asset + " is not " + (*g.open_to ? "open" : "closed") + ", replan!";
    } else if (!g.item.empty()) {
      const Item* i = b.item(g.item);
      if (!i || i->at != g.asset) return g.item + " is not at " + g.asset + ", replan!";
      used.insert(g.item);
    } else {
      open.push_back(&g);
    }
  }
  // Open goals need distinct items: a small matching by backtracking.
  std::function<bool(std::size_t)> match = [&](std::size_t k) -> bool {
    if (k == open.size()) return true;
    for (const auto& i : b.items) {
      if (used.count(i.id) || i.at != open[k]->asset || node_class(i.id) != open[k]->item_class) continue;
      used.insert(i.id);
      if (match(k + 1)) return true;
      used.erase(i.id);
    }
    return false;
  };
  if (!match(0)) {
    for (const Goal* g : open) {
      bool any = false;
      for (const auto& i : b.items) any = any || (i.at == g->asset && node_class(i.id) == g->item_class);
      if (!any) return std::string("no ") + words(g->item_class) + " is at " + g->asset + ", replan!";
    }
    return "not enough objects of the asked classes are at their places, replan!";
  }
  return "";
}

std::vector<Task> generate_tasks(const Building& b, const TaskOptions& o) {
  std::mt19937_64 rng(o.seed);
  auto pick = [&](std::size_t n) { return static_cast<std::size_t>(std::uniform_int_distribution<std::size_t>(0, n - 1)(rng)); };
  auto chance = [&](double p) { return std::uniform_real_distribution<double>(0, 1)(rng) < p; };
  std::vector<Task> tasks;
  if (b.items.empty() || b.assets.empty()) return tasks;
  std::vector<const Asset*> targets;
  for (const auto& s : b.assets)
    if (s.affordance != Affordance::kSwitchable) targets.push_back(&s);
  if (targets.empty()) return tasks;
  for (int t = 0, tries = 0; t < o.count && tries < o.count * 50; ++tries) {
    const int n = chance(o.multi_fraction) ? 2 : 1;
    std::vector<Goal> goals;
    std::set<std::string> items;
    for (int g = 0; g < n; ++g) {
      const Item& i = b.items[pick(b.items.size())];
      const Asset* s = targets[pick(targets.size())];
      if (items.count(i.id) || i.at == s->id || b.room_of_item(i) == s->room) continue;
      items.insert(i.id);
      if (chance(o.open_fraction)) goals.push_back(Goal{"", node_class(i.id), s->id, std::nullopt, std::nullopt});
      else goals.push_back(Goal{i.id, "", s->id, std::nullopt, std::nullopt});
    }
    if (static_cast<int>(goals.size()) != n || check_goals(b, goals).empty()) continue;
    tasks.push_back(Task{phrase_task(b, goals, static_cast<int>(pick(4))), goals});
    ++t;
  }
  return tasks;
}

// ---------------------------------------------------------------------------------------------------
// Pruning.

Pruned prune(const Building& b, const std::string& instruction) {
  Pruned out;
  std::set<std::string> relevant{b.agent.room};
  std::set<std::string> named_classes;
  std::set<std::string> classes;
  for (const auto& i : b.items) classes.insert(node_class(i.id));
  const auto w = split_words(lower(instruction));
  for (std::size_t k = 0; k < w.size(); ++k) {
    const std::string& t = w[k];
    if (b.room(t)) relevant.insert(t);
    else if (const Asset* s = b.asset(t)) relevant.insert(s->room);
    else if (const Item* i = b.item(t)) relevant.insert(b.room_of_item(*i));
    std::string cls;
    for (std::size_t n = k; n < w.size() && n < k + 3; ++n) {
      cls += (cls.empty() ? "" : "_") + w[n];
      if (classes.count(cls)) named_classes.insert(cls);
    }
  }
  for (const auto& i : b.items)
    if (named_classes.count(node_class(i.id))) relevant.insert(b.room_of_item(i));
  Building& p = out.building;
  p.name = b.name;
  p.floors = b.floors;
  p.rooms = b.rooms;
  p.connections = b.connections;
  p.agent = b.agent;
  for (const auto& s : b.assets)
    if (relevant.count(s.room)) p.assets.push_back(s);
  for (const auto& i : b.items)
    if (relevant.count(b.room_of_item(i))) p.items.push_back(i);
  out.relevant_rooms.assign(relevant.begin(), relevant.end());
  out.nodes_before = b.node_count();
  out.nodes_after = p.node_count();
  out.chars_before = to_json(b).size();
  out.chars_after = to_json(p).size();
  return out;
}

// ---------------------------------------------------------------------------------------------------
// The symbolic backend.

std::string pddl_domain() {
  return R"((define (domain building)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types room asset item slot cls)
  (:predicates
    (connected ?a - room ?b - room) (agent-in ?r - room) (free) (accessed ?s - asset) (asset-in ?s - asset ?r - room)
    (openable ?s - asset) (switchable ?s - asset) (reachable ?s - asset) (opened ?s - asset) (on ?s - asset)
    (item-at ?i - item ?s - asset) (item-in-room ?i - item ?r - room) (holding ?i - item) (hand-empty)
    (item-class ?i - item ?c - cls) (slot-asset ?g - slot ?s - asset) (slot-class ?g - slot ?c - cls) (slot-open ?g - slot) (filled ?g - slot))
  (:action goto :parameters (?from - room ?to - room)
    :precondition (and (agent-in ?from) (free) (connected ?from ?to))
    :effect (and (not (agent-in ?from)) (agent-in ?to)))
  (:action goto-leaving :parameters (?s - asset ?from - room ?to - room)
    :precondition (and (agent-in ?from) (accessed ?s) (connected ?from ?to))
    :effect (and (not (agent-in ?from)) (agent-in ?to) (not (accessed ?s)) (free)))
  (:action access :parameters (?s - asset ?r - room)
    :precondition (and (agent-in ?r) (asset-in ?s ?r) (free))
    :effect (and (not (free)) (accessed ?s)))
  (:action access-other :parameters (?t - asset ?s - asset ?r - room)
    :precondition (and (agent-in ?r) (asset-in ?s ?r) (accessed ?t) (not (= ?t ?s)))
    :effect (and (not (accessed ?t)) (accessed ?s)))
  (:action open :parameters (?s - asset)
    :precondition (and (accessed ?s) (openable ?s) (not (opened ?s)))
    :effect (and (opened ?s) (reachable ?s)))
  (:action close :parameters (?s - asset)
    :precondition (and (accessed ?s) (openable ?s) (opened ?s))
    :effect (and (not (opened ?s)) (not (reachable ?s))))
  (:action turn_on :parameters (?s - asset)
    :precondition (and (accessed ?s) (switchable ?s) (not (on ?s)))
    :effect (on ?s))
  (:action turn_off :parameters (?s - asset)
    :precondition (and (accessed ?s) (switchable ?s) (on ?s))
    :effect (not (on ?s)))
  (:action pickup :parameters (?i - item ?s - asset)
    :precondition (and (accessed ?s) (reachable ?s) (item-at ?i ?s) (hand-empty))
    :effect (and (not (item-at ?i ?s)) (holding ?i) (not (hand-empty))))
  (:action pickup-from-floor :parameters (?i - item ?r - room)
    :precondition (and (agent-in ?r) (item-in-room ?i ?r) (hand-empty))
    :effect (and (not (item-in-room ?i ?r)) (holding ?i) (not (hand-empty))))
  (:action release :parameters (?i - item ?s - asset)
    :precondition (and (accessed ?s) (reachable ?s) (holding ?i))
    :effect (and (item-at ?i ?s) (not (holding ?i)) (hand-empty)))
  (:action claim :parameters (?g - slot ?i - item ?s - asset ?c - cls)
    :precondition (and (slot-open ?g) (slot-asset ?g ?s) (slot-class ?g ?c) (item-class ?i ?c) (item-at ?i ?s))
    :effect (and (not (slot-open ?g)) (filled ?g) (not (item-at ?i ?s)))))
)";
}

std::string pddl_problem(const Building& b, const std::vector<Goal>& goals) {
  std::ostringstream o;
  o << "(define (problem building_task) (:domain building)\n  (:objects";
  for (const auto& r : b.rooms) o << ' ' << r.id;
  o << " - room";
  for (const auto& s : b.assets) o << ' ' << s.id;
  if (!b.assets.empty()) o << " - asset";
  std::set<std::string> classes;
  for (const auto& i : b.items) {
    o << ' ' << i.id;
    classes.insert(node_class(i.id));
  }
  if (!b.items.empty()) o << " - item";
  int slots = 0;
  for (const auto& g : goals)
    if (!g.state_goal() && g.item.empty()) o << " slot_" << ++slots;
  if (slots) o << " - slot";
  for (const auto& c : classes) o << " class_of_" << c;
  if (!classes.empty()) o << " - cls";
  o << ")\n  (:init (agent-in " << b.agent.room << ")";
  o << (b.agent.accessed.empty() ? " (free)" : " (accessed " + b.agent.accessed + ")");
  o << (b.agent.holding.empty() ? " (hand-empty)" : " (holding " + b.agent.holding + ")");
  for (const auto& [x, y] : b.connections) o << " (connected " << x << ' ' << y << ") (connected " << y << ' ' << x << ')';
  for (const auto& s : b.assets) {
    o << " (asset-in " << s.id << ' ' << s.room << ')';
    if (s.affordance == Affordance::kOpenable) {
      o << " (openable " << s.id << ')';
      if (s.open) o << " (opened " << s.id << ") (reachable " << s.id << ')';
    } else {
      o << " (reachable " << s.id << ')';
    }
    if (s.affordance == Affordance::kSwitchable) o << " (switchable " << s.id << ')';
    if (s.on) o << " (on " << s.id << ')';
  }
  for (const auto& i : b.items) {
    if (b.asset(i.at)) o << " (item-at " << i.id << ' ' << i.at << ')';
    else if (!i.at.empty()) o << " (item-in-room " << i.id << ' ' << i.at << ')';
    o << " (item-class " << i.id << " class_of_" << node_class(i.id) << ')';
  }
  slots = 0;
  for (const auto& g : goals)
    if (!g.state_goal() && g.item.empty()) {
      ++slots;
      o << " (slot-open slot_" << slots << ") (slot-asset slot_" << slots << ' ' << g.asset << ") (slot-class slot_" << slots << " class_of_" << g.item_class << ')';
    }
  o << ")\n  (:goal (and";
  slots = 0;
  for (const auto& g : goals) {
    if (g.switch_to) o << (*g.switch_to ? " (on " : " (not (on ") << g.asset << (*g.switch_to ? ")" : "))");
    else if (g.open_to) o << (*g.open_to ? " (opened " : " (not (opened ") << g.asset << (*g.open_to ? ")" : "))");
    else if (!g.item.empty()) o << " (item-at " << g.item << ' ' << g.asset << ')';
    else o << " (filled slot_" << ++slots << ')';
  }
  o << ")))\n";
  return o.str();
}

namespace {

// Every walk between two manipulation steps (a run of gotos) becomes a shortest room path, and accesses
// of the asset already accessed or followed by no use of it are dropped; the result is kept only if it
// still executes. Goto steps change nothing but the agent's room (and end access), so the plan's other
// steps are unaffected.
std::vector<Step> shorten_walks(const Building& b, const std::vector<Step>& plan) {
  const Adjacency adj = adjacency(b);
  auto path = [&](const std::string& from, const std::string& to) {
    const Reached r = breadth_first(adj, from);
    std::vector<std::string> rooms;
    if (!r.parent.count(to)) return rooms;
    for (std::string room = to; room != from; room = r.parent.at(room)) rooms.push_back(room);
    std::reverse(rooms.begin(), rooms.end());
    return rooms;
  };
  std::vector<Step> out;
  std::string room = b.agent.room, accessed = b.agent.accessed;
  for (std::size_t k = 0; k < plan.size();) {
    if (plan[k].action == "goto") {
      std::size_t end = k;
      while (end < plan.size() && plan[end].action == "goto") ++end;
      const std::string to = plan[end - 1].argument;
      if (to != room) {
        for (const auto& r : path(room, to)) out.push_back(Step{"goto", r});
        accessed.clear();
      }
      room = to;
      k = end;
      continue;
    }
    if (plan[k].action == "access") {
      if (plan[k].argument == accessed) {
        ++k;
        continue;
      }
      accessed = plan[k].argument;
    }
    out.push_back(plan[k++]);
  }
  // An access followed by another access or a goto is of no use.
  std::vector<Step> kept;
  for (std::size_t k = 0; k < out.size(); ++k)
    if (out[k].action != "access" || (k + 1 < out.size() && out[k + 1].action != "access" && out[k + 1].action != "goto")) kept.push_back(out[k]);
  return execute(b, kept).executable ? kept : plan;
}

}  // namespace

PlanResult plan_symbolic(const Building& b, const std::vector<Goal>& goals, double time_limit_s, double improve_s) {
  const auto t0 = Clock::now();
  PlanResult r;
  r.graph_nodes = r.planned_nodes = b.node_count();
  r.rounds = 1;
  for (const auto& g : goals) {
    if (!g.item_class.empty()) {
      bool any = false;
      for (const auto& i : b.items) any = any || node_class(i.id) == g.item_class;
      if (!any) {
        r.status = "no object of class '" + g.item_class + "' in the graph planned over";
        r.code = msg::PlanStatus::kUnsolvable;
        r.ms = ms_since(t0);
        return r;
      }
    }
  }
  static const pddl::Domain domain = pddl::parse_domain(pddl_domain(), "building.pddl");
  const pddl::Problem problem = pddl::parse_problem(domain, pddl_problem(b, goals), "building_task.pddl");
  pddl::SearchOptions so;
  so.time_limit_s = time_limit_s;
  so.improve = improve_s > 0;
  so.improve_time_s = improve_s;
  const pddl::PlanOutcome out = pddl::plan(domain, problem, so);
  r.ms = ms_since(t0);
  if (out.status != pddl::SearchStatus::kSolved) {
    r.timeout = out.status == pddl::SearchStatus::kLimit;
    r.status = r.timeout ? "time limit: " + out.reason : "no plan: " + out.reason;
    r.code = r.timeout ? msg::PlanStatus::kLimit : msg::PlanStatus::kUnsolvable;
    return r;
  }
  std::vector<Step> steps;
  for (const auto& s : out.plan) {
    const auto& a = s.arguments;
    if (s.action == "goto") steps.push_back(Step{"goto", a[1]});
    else if (s.action == "goto-leaving") steps.push_back(Step{"goto", a[2]});
    else if (s.action == "access") steps.push_back(Step{"access", a[0]});
    else if (s.action == "access-other") steps.push_back(Step{"access", a[1]});
    else if (s.action == "pickup" || s.action == "pickup-from-floor" || s.action == "release") steps.push_back(Step{s.action == "release" ? "release" : "pickup", a[0]});
    else if (s.action != "claim") steps.push_back(Step{s.action, a[0]});
  }
  r.steps = shorten_walks(b, steps);
  r.found = true;
  r.status = "ok";
  r.code = r.steps.empty() ? msg::PlanStatus::kAlreadySatisfied : msg::PlanStatus::kPlanOk;
  return r;
}

// ---------------------------------------------------------------------------------------------------
// The LLM backend.

std::string llm_system_prompt() {
  return "You are the task planner of a mobile robot in a building described by a 3D scene graph (JSON): rooms with their "
         "floor, the connections between rooms, assets in rooms (openable: fridge, microwave, wardrobe ...; switchable: "
         "sink, toilet; passive: table, bed, couch ...), objects at assets or on a room's floor, and the agent.\n"
         "Actions:\n"
         "- goto(ROOM): move to a room connected to the agent's room. Only connected rooms; cross other rooms to go further.\n"
         "- access(ASSET): go to an asset in the agent's room; needed before open, close, turn_on, turn_off, and before "
         "picking up an object at it or releasing one there.\n"
         "- open(ASSET) / close(ASSET): an accessed openable asset; objects inside a closed asset can be neither taken nor put in.\n"
         "- turn_on(ASSET) / turn_off(ASSET): an accessed switchable asset.\n"
         "- pickup(OBJECT): an object at the accessed asset, or on the floor of the agent's room; one object at a time.\n"
         "- release(OBJECT): put the held object at the accessed asset.\n"
         "Answer with the whole plan as one JSON list of strings and nothing else, for example:\n"
         "[\"goto(corridor_6)\", \"goto(kitchen_11)\", \"access(fridge_3)\", \"open(fridge_3)\", \"pickup(apple_5)\"]";
}

std::string llm_user_prompt(const Building& b, const std::string& instruction) {
  Adjacency adj = adjacency(b);
  std::string s = "The room adjacencies to strictly follow:\n";
  for (const auto& r : b.rooms) {
    s += r.id + ":";
    for (const auto& n : adj[r.id]) s += " " + n;
    s += "\n";
  }
  s += "\nThe scene graph:\n" + to_json(b) + "\n\nThe agent is in " + b.agent.room + ". Instruction: " + instruction;
  return s;
}

std::optional<std::vector<Step>> parse_llm_plan(const std::string& reply, std::string& error) {
  const auto open = reply.find('[');
  const auto close = reply.rfind(']');
  if (open == std::string::npos || close == std::string::npos || close < open) {
    error = "the reply holds no JSON list";
    return std::nullopt;
  }
  json j;
  try {
    j = json::parse(reply.substr(open, close - open + 1));
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number too large
    error = std::string("the reply's list is not JSON: ") + e.what();
    return std::nullopt;
  }
  std::vector<Step> steps;
  for (std::size_t k = 0; k < j.size(); ++k) {
    if (!j[k].is_string()) {
      error = "element " + std::to_string(k + 1) + " of the list is not a string";
      return std::nullopt;
    }
    auto s = parse_step(j[k].get<std::string>(), error);
    if (!s) {
      error = "element " + std::to_string(k + 1) + ": " + error;
      return std::nullopt;
    }
    steps.push_back(*s);
  }
  return steps;
}

namespace {

PlanResult plan_llm_rounds(const Building& planned, const Building& full, const std::string& instruction, const std::vector<Goal>& goals,
                           const PlanOptions& o) {
  PlanResult r;
  const auto t0 = Clock::now();
  llm::Options llm = o.llm;
  llm.timeout_s = std::min(llm.timeout_s, o.time_limit_s);
  // With structured output the server is held to {"plan": [step, ...]}; parse_llm_plan reads the list.
  const std::string schema =
      R"({"type":"object","properties":{"plan":{"type":"array","items":{"type":"string"}}},"required":["plan"],"additionalProperties":false})";
  std::vector<llm::ChatMessage> messages{{"system", llm_system_prompt()}, {"user", llm_user_prompt(planned, instruction)}};
  r.prompt_chars = messages[0].content.size() + messages[1].content.size();
  const int rounds = o.iterative ? std::max(1, o.max_rounds) : 1;
  for (int round = 1; round <= rounds; ++round) {
    r.rounds = round;
    const llm::Reply answer = llm::chat(llm, messages, schema);
    std::string error = answer.error;
    const std::string& reply = answer.text;
    r.transcript += "--- round " + std::to_string(round) + "\n" + (error.empty() ? reply : "error: " + error) + "\n";
    if (!error.empty()) {
      r.found = false;
      r.timeout = error.find("no reply within") != std::string::npos || error.find("timed out") != std::string::npos;
      r.status = "the endpoint failed: " + error;
      r.code = r.timeout ? msg::PlanStatus::kLimit : msg::PlanStatus::kBackendError;
      break;
    }
    auto steps = parse_llm_plan(reply, error);
    std::string feedback;
    if (!steps) {
      r.parseable = false;
      r.found = false;
      r.status = "unparseable reply: " + error;
      r.code = msg::PlanStatus::kBackendError;
      feedback = "Your answer could not be parsed: " + error + ". Answer with one JSON list of strings only.";
    } else {
      r.parseable = true;
      r.found = true;
      r.steps = *steps;
      r.status = "ok";
      r.code = r.steps.empty() ? msg::PlanStatus::kAlreadySatisfied : msg::PlanStatus::kPlanOk;
      const Execution ex = execute(full, r.steps);
      if (!ex.executable) feedback = ex.reason;
      else if (!goals.empty()) feedback = check_goals(ex.final, goals);
      if (feedback.empty()) break;
      r.status = "ok (not validated: " + feedback + ")";
      r.code = r.steps.empty() ? msg::PlanStatus::kAlreadySatisfied : msg::PlanStatus::kPlanOk;
    }
    messages.push_back({"assistant", reply});
    messages.push_back({"user", "The plan failed: " + feedback + " Answer with the whole corrected plan as one JSON list."});
  }
  r.ms = ms_since(t0);
  return r;
}

}  // namespace

int optimal_plan_length(const Building& b, const std::vector<Goal>& goals) {
  if (!b.agent.holding.empty() || goals.size() > 4 || goals.empty()) return -1;
  for (const auto& g : goals)
    if (g.open_to) return -1;
  // Room distances, one breadth-first search per room the legs start from.
  const Adjacency adj = adjacency(b);
  std::map<std::string, Reached> from;
  auto distance = [&](const std::string& a, const std::string& to) -> int {
    auto it = from.find(a);
    if (it == from.end()) it = from.emplace(a, breadth_first(adj, a)).first;
    auto d = it->second.distance.find(to);
    return d == it->second.distance.end() ? -1 : d->second;
  };
  // Choices for open goals: distinct objects of the class, not named by a concrete goal.
  std::set<std::string> named;
  for (const auto& g : goals)
    if (!g.item.empty()) named.insert(g.item);
  std::vector<std::vector<std::string>> choices;
  for (const auto& g : goals) {
    std::vector<std::string> c;
    if (g.switch_to) c.push_back("");
    else if (!g.item.empty()) c.push_back(g.item);
    else
      for (const auto& i : b.items)
        if (node_class(i.id) == g.item_class && !named.count(i.id)) c.push_back(i.id);
    if (c.empty()) return -1;
    choices.push_back(c);
  }
  int best = -1;
  std::vector<std::size_t> pick(goals.size(), 0);
  for (;;) {
    std::set<std::string> chosen;
    bool distinct = true;
    for (std::size_t k = 0; k < goals.size(); ++k)
      if (!choices[k][pick[k]].empty() && !chosen.insert(choices[k][pick[k]]).second) distinct = false;
    if (distinct) {
      std::vector<std::size_t> order(goals.size());
      for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
      do {
        std::string room = b.agent.room, accessed = b.agent.accessed;
        std::set<std::string> open;
        for (const auto& s : b.assets)
          if (s.open) open.insert(s.id);
        std::map<std::string, std::string> at;
        for (const auto& i : b.items) at[i.id] = i.at;
        int cost = 0;
        bool ok = true;
        auto go = [&](const std::string& to) {
          const int d = distance(room, to);
          if (d < 0) ok = false;
          if (d > 0) {
            cost += d;
            accessed.clear();
          }
          room = to;
        };
        auto reach = [&](const std::string& asset) {  // access and open an asset in the agent's room
          if (accessed != asset) {
            ++cost;
            accessed = asset;
          }
          const Asset* s = b.asset(asset);
          if (s->affordance == Affordance::kOpenable && !open.count(asset)) {
            ++cost;
            open.insert(asset);
          }
        };
        for (std::size_t k : order) {
          const Goal& g = goals[k];
          const Asset* target = b.asset(g.asset);
          if (g.switch_to) {
            if (target->on == *g.switch_to) continue;
            go(target->room);
            if (accessed != g.asset) ++cost;
            accessed = g.asset;
            ++cost;
            continue;
          }
          const std::string item = choices[k][pick[k]];
          if (at[item] == g.asset) continue;
          const Asset* host = b.asset(at[item]);
          go(host ? host->room : at[item]);
          if (host) reach(host->id);
          ++cost;  // pickup
          go(target->room);
          reach(g.asset);
          ++cost;  // release
          at[item] = g.asset;
        }
        if (ok && (best < 0 || cost < best)) best = cost;
      } while (std::next_permutation(order.begin(), order.end()));
    }
    std::size_t k = 0;
    while (k < goals.size() && ++pick[k] == choices[k].size()) pick[k++] = 0;
    if (k == goals.size()) break;
  }
  return best;
}

std::string unreachable(const Building& b, const std::vector<Goal>& goals) {
  const auto seen = breadth_first(adjacency(b), b.agent.room).distance;
  auto why = [&](const std::string& room, const std::string& node) {
    return room + (node.empty() ? "" : " (where " + node + " is)") + " cannot be reached from " + b.agent.room + ": the building is disconnected (" +
           std::to_string(seen.size()) + " of " + std::to_string(b.rooms.size()) + " rooms are reachable)";
  };
  for (const auto& g : goals) {
    if (const Item* i = b.item(g.item); i && !seen.count(b.room_of_item(*i))) return why(b.room_of_item(*i), g.item);
    if (const Asset* s = b.asset(g.asset); s && !seen.count(s->room)) return why(s->room, g.asset);
    if (!g.item_class.empty()) {
      bool any = false;
      for (const auto& i : b.items) any = any || (node_class(i.id) == g.item_class && seen.count(b.room_of_item(i)));
      if (!any) return "no " + words(g.item_class) + " can be reached from " + b.agent.room + ": the building is disconnected (" + std::to_string(seen.size()) + " of " +
                        std::to_string(b.rooms.size()) + " rooms are reachable)";
    }
  }
  return "";
}

PlanResult plan(const Building& b, const std::string& instruction, const PlanOptions& o) {
  // The instruction front end (language.cpp); the symbolic backend needs its goals, the LLM reads the
  // instruction itself and is validated against them when there are some.
  const Reading reading = read_instruction(b, instruction);
  if (o.backend == Backend::kSymbolic && !reading.ok()) {
    PlanResult r;
    r.graph_nodes = r.planned_nodes = b.node_count();
    const bool refused = reading.outcome == Reading::Outcome::kRefused;
    r.status = (refused ? "cannot read the instruction: " : "not possible: ") + reading.reason;
    r.code = refused ? msg::PlanStatus::kBadInput : msg::PlanStatus::kUnsolvable;
    return r;
  }
  return plan_goals(b, reading.goals, instruction, o);
}

PlanResult plan_goals(const Building& b, const std::vector<Goal>& goals, const std::string& instruction, const PlanOptions& o) {
  const auto t0 = Clock::now();
  PlanResult r;
  r.graph_nodes = r.planned_nodes = b.node_count();
  if (o.backend == Backend::kSymbolic && goals.empty()) {
    r.status = "cannot read the instruction: the instruction names no task";
    r.code = msg::PlanStatus::kBadInput;
    return r;
  }
  // The LLM reads instructions the grammar cannot, but an id that is not in the graph is refused before
  // any request.
  for (const auto& w : split_words(lower(instruction)))
    if (looks_like_id(w) && !b.room(w) && !b.asset(w) && !b.item(w)) {
      r.code = msg::PlanStatus::kBadInput;
      r.status = "cannot read the instruction: '" + w + "' is not a node of the scene graph (no room, asset or object has this id)";
      return r;
    }
  if (const std::string u = unreachable(b, goals); !u.empty()) {
    r.status = "no plan: " + u;
    r.code = msg::PlanStatus::kUnsolvable;
    return r;
  }
  // Pruning searches the instruction and the goals' nodes and classes (a front end may have grounded
  // "the table upstairs" to table_27, which the words alone do not name).
  std::string search = instruction;
  for (const auto& g : goals) search += " " + g.item + " " + g.item_class + " " + g.asset;
  std::optional<Pruned> pruned;
  if (o.pruned) pruned = prune(b, search);
  const Building& planned = pruned ? pruned->building : b;
  if (o.backend == Backend::kSymbolic) {
    r = plan_symbolic(planned, goals, o.time_limit_s, o.improve_s);
    // Iterative: execute and validate on the full graph; a plan the pruned graph misled is replanned on
    // the full graph.
    if (o.iterative && o.max_rounds > 1) {
      std::string why;
      if (r.found) {
        const Execution ex = execute(b, r.steps);
        why = ex.executable ? check_goals(ex.final, goals) : ex.reason;
      }
      if ((!r.found || !why.empty()) && pruned) {
        PlanResult again = plan_symbolic(b, goals, o.time_limit_s, o.improve_s);
        again.rounds = r.rounds + 1;
        r = again;
      }
    }
  } else {
    r = plan_llm_rounds(planned, b, instruction, goals, o);
  }
  r.graph_nodes = b.node_count();
  r.planned_nodes = planned.node_count();
  r.ms = ms_since(t0);
  return r;
}

}  // namespace sgflow::building
