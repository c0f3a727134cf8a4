#include "planner.hpp"

#include <pddl.hpp>
#include <search.hpp>

#include <algorithm>
#include <optional>
#include <set>
#include <sstream>

namespace sgflow::functional {

const std::string& domain_pddl() {
  static const std::string d = R"((define (domain functional-kitchen)
  (:requirements :strips :typing :negative-preconditions)
  (:types node)
  (:predicates
    (adjusts ?k - node ?o - node) (activates ?b - node ?o - node) (controls ?r - node ?o - node)
    (powers ?p - node ?o - node) (opens ?h - node ?o - node) (pairs ?p - node ?s - node)
    (has-door ?o - node) (doorless ?o - node)
    (switched ?o - node) (plugged ?p - node) (powered ?o - node) (open ?o - node) (running ?o - node))
  (:action plug-in :parameters (?p - node ?s - node ?o - node)
    :precondition (and (pairs ?p ?s) (powers ?p ?o) (not (plugged ?p)))
    :effect (and (plugged ?p) (powered ?o)))
  (:action unplug :parameters (?p - node ?o - node)
    :precondition (and (powers ?p ?o) (plugged ?p))
    :effect (and (not (plugged ?p)) (not (powered ?o)) (not (running ?o))))
  (:action knob-on :parameters (?k - node ?o - node)
    :precondition (and (adjusts ?k ?o) (not (switched ?o))) :effect (switched ?o))
  (:action knob-off :parameters (?k - node ?o - node)
    :precondition (and (adjusts ?k ?o) (switched ?o)) :effect (not (switched ?o)))
  (:action press-on :parameters (?b - node ?o - node)
    :precondition (and (activates ?b ?o) (doorless ?o) (not (switched ?o))) :effect (switched ?o))
  (:action press-off :parameters (?b - node ?o - node)
    :precondition (and (activates ?b ?o) (doorless ?o) (switched ?o)) :effect (not (switched ?o)))
  (:action press-start :parameters (?b - node ?o - node)
    :precondition (and (activates ?b ?o) (has-door ?o) (powered ?o) (not (open ?o)) (not (running ?o))) :effect (running ?o))
  (:action press-stop :parameters (?b - node ?o - node)
    :precondition (and (activates ?b ?o) (has-door ?o) (running ?o)) :effect (not (running ?o)))
  (:action remote-on :parameters (?r - node ?o - node)
    :precondition (and (controls ?r ?o) (powered ?o) (not (switched ?o))) :effect (switched ?o))
  (:action remote-off :parameters (?r - node ?o - node)
    :precondition (and (controls ?r ?o) (powered ?o) (switched ?o)) :effect (not (switched ?o)))
  (:action open-door :parameters (?h - node ?o - node)
    :precondition (and (opens ?h ?o) (not (open ?o))) :effect (and (open ?o) (not (running ?o))))
  (:action close-door :parameters (?h - node ?o - node)
    :precondition (and (opens ?h ?o) (open ?o)) :effect (not (open ?o))))
)";
  return d;
}

namespace {

std::string at(const std::map<std::string, std::string>& s, const std::string& k) {
  const auto it = s.find(k);
  return it == s.end() ? std::string() : it->second;
}

bool has_edge_into(const Graph& g, const std::string& relation, const std::string& to) {
  for (const auto& e : g.functional)
    if (e.relation == relation && e.to == to) return true;
  return g.hypothesis(relation, to) != nullptr;
}

// The PDDL goal literals a predicate asks for: alternatives (power off: switched off, or unpowered).
std::vector<std::vector<std::string>> literals(const Graph& g, const GoalPredicate& p) {
  const std::string& n = p.node;
  if (p.attribute == "power" && p.value == "on") {
    std::vector<std::string> l{"(switched " + n + ")"};
    if (has_edge_into(g, "power_by", n)) l.push_back("(powered " + n + ")");
    return {l};
  }
  if (p.attribute == "power" && p.value == "off") return {{"(not (switched " + n + "))"}, {"(not (powered " + n + "))"}};
  if (p.attribute == "switch") return {{p.value == "on" ? "(switched " + n + ")" : "(not (switched " + n + "))"}};
  if (p.attribute == "powered") return {{p.value == "on" ? "(powered " + n + ")" : "(not (powered " + n + "))"}};
  if (p.attribute == "running") return {{p.value == "on" ? "(running " + n + ")" : "(not (running " + n + "))"}};
  if (p.attribute == "door") return {{p.value == "open" ? "(open " + n + ")" : "(not (open " + n + "))"}};
  return {};
}

std::string problem_pddl(const Graph& g, const std::map<std::string, std::string>& st, const std::vector<std::string>& goal) {
  std::ostringstream o;
  o << "(define (problem task) (:domain functional-kitchen)\n  (:objects";
  for (const auto& n : g.nodes) o << " " << n.id;
  o << " - node)\n  (:init";
  static const std::map<std::string, std::string> rel = {{"adjust", "adjusts"}, {"activate", "activates"}, {"control", "controls"},
                                                         {"power_by", "powers"}, {"open_or_close", "opens"},  {"pair_with", "pairs"}};
  std::set<std::string> doors, activated, powered;
  for (const auto& e : g.functional) {
    const auto r = rel.find(e.relation);
    if (r == rel.end()) continue;
    o << " (" << r->second << " " << e.from << " " << e.to << ")";
    if (e.relation == "open_or_close") doors.insert(e.to);
    if (e.relation == "activate") activated.insert(e.to);
    if (e.relation == "power_by" && at(st, e.from + ".plugged") == "plugged") powered.insert(e.to);
  }
  for (const auto& n : activated) o << (doors.count(n) ? " (has-door " : " (doorless ") << n << ")";
  for (const auto& n : g.nodes) {
    const std::string& id = n.id;
    if (at(st, id + ".plugged") == "plugged") o << " (plugged " << id << ")";
    if (at(st, id + ".switch") == "on" || (n.cls == "burner" && at(st, id + ".power") == "on")) o << " (switched " << id << ")";
    if (powered.count(id) || at(st, id + ".power") == "on" || at(st, id + ".running") == "on") o << " (powered " << id << ")";
    if (at(st, id + ".door") == "open") o << " (open " << id << ")";
    if (at(st, id + ".running") == "on") o << " (running " << id << ")";
  }
  o << ")\n  (:goal (and";
  for (const auto& l : goal) o << " " << l;
  o << ")))\n";
  return o.str();
}

std::string world_step(const pddl::Step& s) {
  const std::string& a = s.arguments.at(0);
  if (s.action == "plug-in") return "plug_in(" + a + ")";
  if (s.action == "unplug") return "unplug(" + a + ")";
  if (s.action == "knob-on") return "turn_on(" + a + ")";
  if (s.action == "knob-off") return "turn_off(" + a + ")";
  if (s.action == "open-door" || s.action == "close-door") return "pull(" + a + ")";
  return "press(" + a + ")";  // press-on/off, press-start/stop, remote-on/off
}

}  // namespace

Plan plan(const Graph& g, const std::map<std::string, std::string>& state, const std::vector<GoalPredicate>& goal) {
  Plan best;
  // Predicates that hold already need nothing; the others, each with its alternatives.
  std::vector<std::vector<std::vector<std::string>>> open;
  for (const auto& p : goal) {
    if (at(state, p.key()) == p.value) continue;
    auto alt = literals(g, p);
    if (alt.empty()) {
      best.reason = "nothing in this world has a state " + p.key();
      return best;
    }
    open.push_back(alt);
  }
  if (open.empty()) {
    best.found = true;
    return best;
  }
  static const pddl::Domain domain = pddl::parse_domain(domain_pddl(), "functional.pddl");
  std::vector<std::size_t> pick(open.size(), 0);
  for (bool more = true; more;) {
    std::vector<std::string> lits;
    for (std::size_t i = 0; i < open.size(); ++i) lits.insert(lits.end(), open[i][pick[i]].begin(), open[i][pick[i]].end());
    const pddl::Problem problem = pddl::parse_problem(domain, problem_pddl(g, state, lits), "functional_task.pddl");
    pddl::SearchOptions so;
    so.algorithm = pddl::SearchOptions::Algorithm::kWeightedAStar;
    so.weight = 1.0;
    so.time_limit_s = 5.0;
    const pddl::PlanOutcome out = pddl::plan(domain, problem, so);
    if (out.status == pddl::SearchStatus::kSolved) {
      if (!best.found || out.plan.size() < best.steps.size()) {
        best.found = true;
        best.steps.clear();
        for (const auto& s : out.plan) best.steps.push_back(world_step(s));
      }
    } else if (best.reason.empty()) {
      std::string goal_text;
      for (const auto& l : lits) goal_text += (goal_text.empty() ? "" : " ") + l;
      best.reason = "no plan reaches " + goal_text + " over the graph's functional edges (" + out.reason + ")";
    }
    more = false;
    for (std::size_t i = 0; i < open.size() && !more; ++i) {
      if (++pick[i] < open[i].size()) more = true;
      else pick[i] = 0;
    }
  }
  if (best.found) best.reason.clear();
  return best;
}

namespace {

struct Engage {
  const char* verb;
  const char* undo;      // "" when a test is not undone (a toggle: the plan starts from what it left)
  const char* prereq;    // the attribute that must be on for the change to be visible ("switch", "powered", "")
};
std::optional<Engage> engage(const std::string& relation) {
  if (relation == "adjust") return Engage{"turn_on", "turn_off", ""};
  if (relation == "power_by") return Engage{"plug_in", "unplug", "switch"};
  if (relation == "control") return Engage{"press", "", "powered"};
  return std::nullopt;
}

}  // namespace

Episode run(Kitchen& k, const std::string& instruction, const PlannerOptions& o, Graph* graph) {
  const Graph g = graph && !graph->nodes.empty() ? *graph : k.perceived();
  const Reading r = o.front == Front::kKeywords ? keyword_baseline(g, instruction) : read_instruction(g, instruction);
  if (!r.understood) {
    Episode ep;
    ep.status = r.refusal;
    return ep;
  }
  return run_goal(k, r.goal, o, graph);
}

Episode run_goal(Kitchen& k, const std::vector<GoalPredicate>& goal, const PlannerOptions& o, Graph* graph) {
  Episode ep;
  ep.understood = true;
  ep.goal = goal;
  Graph g = graph && !graph->nodes.empty() ? *graph : k.perceived();
  struct Keep {  // the updated graph goes back to the caller however the episode ends
    Graph* out;
    Graph& g;
    ~Keep() {
      if (out) *out = g;
    }
  } keep{graph, g};
  std::set<std::string> nodes;
  for (const auto& p : goal) nodes.insert(p.node);
  auto act = [&](const std::string& s) {
    ep.steps.push_back(s);
    return k.step(s);
  };
  if (std::string why = prune_by_state(g, k.state()); !why.empty()) {
    ep.status = why;
    return ep;
  }
  Graph planning = g;  // kGuess: the first candidate of each hypothesis into the goal taken as the edge
  if (o.probe == Probe::kGuess) {
    for (const auto& h : g.hypotheses)
      if (nodes.count(h.to)) planning.functional.push_back({h.candidates.front(), h.relation, h.to});
  }
  std::vector<std::string> prerequisites;
  for (int round = 0; round < 8; ++round) {
    if (o.probe == Probe::kGuess) planning.spatial = g.spatial;
    else planning = g;
    const Plan p = plan(planning, k.state(), goal);
    if (p.found) {
      for (const auto& s : p.steps)
        if (const std::string why = act(s); !why.empty()) {
          ep.status = s + ": " + why;
          return ep;
        }
      ep.plan = prerequisites;  // what made the tests observable is part of the plan; the tests are not
      ep.plan.insert(ep.plan.end(), p.steps.begin(), p.steps.end());
      const auto st = k.state();
      for (const auto& q : goal)
        if (at(st, q.key()) != q.value) {
          ep.status = "after the plan, " + q.key() + " is " + at(st, q.key()) + ", not " + q.value;
          return ep;
        }
      ep.reached = true;
      ep.status = "ok";
      return ep;
    }
    // No plan over the confirmed edges. If none exists even with every candidate edge assumed, no test
    // can help: say so without touching the world (testing would change states and leave them changed).
    {
      Graph optimistic = planning;
      for (const auto& h : g.hypotheses)
        for (const auto& c : h.candidates) optimistic.functional.push_back({c, h.relation, h.to});
      if (!plan(optimistic, k.state(), goal).found) {
        ep.infeasible = true;
        ep.status = "not possible: " + p.reason;
        return ep;
      }
    }
    // Resolve the open hypotheses into the goal's nodes, then replan.
    const Hypothesis* open = nullptr;
    if (o.probe != Probe::kGuess)
      for (const auto& h : g.hypotheses)
        if (nodes.count(h.to) && h.candidates.size() >= 2 && engage(h.relation)) {
          open = &h;
          break;
        }
    if (!open) {
      ep.infeasible = true;
      ep.status = "not possible: " + p.reason;
      return ep;
    }
    const Hypothesis h = *open;
    Engage e = *engage(h.relation);
    // A node that is on is tested the other way: knobs turned off, plugs pulled, until it goes off.
    if (h.relation == "adjust" && at(k.state(), h.to + ".power") == "on") e = Engage{"turn_off", "turn_on", ""};
    if (h.relation == "power_by" && at(k.state(), h.to + ".power") == "on") e = Engage{"unplug", "plug_in", ""};
    // The prerequisite that makes the change visible (the lamp switched on, the TV powered), by search.
    if (*e.prereq) {
      const Plan pre = plan(g, k.state(), {GoalPredicate{h.to, e.prereq, "on"}});
      if (!pre.found) {
        ep.infeasible = true;
        ep.status = "not possible: the " + h.relation + " edge into " + h.to + " cannot be tested: " + pre.reason;
        return ep;
      }
      if (!pre.steps.empty()) {
        for (const auto& s : pre.steps) act(s);
        prerequisites.insert(prerequisites.end(), pre.steps.begin(), pre.steps.end());
        if (std::string why = prune_by_state(g, k.state()); !why.empty()) {
          ep.status = why;
          return ep;
        }
        continue;  // plan again from what the prerequisite changed (it may have reached the goal)
      }
    }
    Ambiguity amb{h.to + " " + h.relation, static_cast<int>(g.hypothesis(h.relation, h.to) ? g.hypothesis(h.relation, h.to)->candidates.size() : 1), 0};
    while (const Hypothesis* cur = g.hypothesis(h.relation, h.to)) {
      const std::size_t n = o.probe == Probe::kHalving ? (cur->candidates.size() + 1) / 2 : 1;
      const std::vector<std::string> subset(cur->candidates.begin(), cur->candidates.begin() + static_cast<long>(n));
      Observation obs;
      obs.before = k.state();
      for (const auto& c : subset) {
        const std::string s = std::string(e.verb) + "(" + c + ")";
        if (const std::string why = act(s); !why.empty()) {
          ep.status = s + ": " + why;
          return ep;
        }
        obs.steps.push_back(s);
      }
      obs.after = k.state();
      ++amb.interactions;
      if (*e.undo)
        for (const auto& c : subset) act(std::string(e.undo) + "(" + c + ")");
      if (const std::string why = update(g, obs); !why.empty()) {
        ep.status = why;
        ep.ambiguities.push_back(amb);
        return ep;
      }
    }
    ep.ambiguities.push_back(amb);
    if (std::string why = prune_by_state(g, k.state()); !why.empty()) {
      ep.status = why;
      return ep;
    }
  }
  ep.status = "gave up after 8 rounds of tests";
  return ep;
}

}  // namespace sgflow::functional
