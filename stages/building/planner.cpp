// The building planners: pruning, the symbolic (PDDL) backend, the LLM backend, and plan().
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
