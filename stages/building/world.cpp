// The building world: the scene graph, its JSON form, the Taskography importer, the generator, and the
// simulator that executes plans (the world the planners plan in and the judge's evaluations execute in).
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
#include "building_internal.hpp"

namespace sgflow::building {

using nlohmann::json;
using namespace detail;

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
  b.name = str(j, "name", "the scene graph", false);  // j.value() threw json's type_error for a non-string (fuzz_scene_json)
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

}  // namespace sgflow::building
