// The simulator of DT-Alita's operations and the goal judge (see dt_alita_judge.hpp). The state is where
// each object is (in a container, on a surface, on the table, in the hand) and where the hand is (above
// what the held object hangs over, or at what it approached), read from the dataset's relation codes.
#include "dt_alita_judge.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

namespace sgflow::atomic::dt_alita {

namespace {

// Lower case, punctuation as space, spaces collapsed.
std::string normal(const std::string& s) {
  std::string out;
  bool space = false;
  for (const char c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c))) {
      space = !out.empty();
      continue;
    }
    if (space) out += ' ';
    space = false;
    out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return out;
}

// Things go into these; others are stood on.
bool holds_inside(const std::string& o) { return o == "bowl" || o == "cup" || o == "kettle"; }

struct World {
  std::set<std::string> present;
  std::map<std::string, std::string> where;  // "in bowl", "on plate", "table", "hand"
  std::string hand;                          // what is held
  std::string over;                          // what the hand is over ("" when unknown)
};

World world_of(const SceneRecord& s) {
  World w;
  auto rel = [&](const std::string& a, const std::string& p, const std::string& b) {
    return std::any_of(s.relations.begin(), s.relations.end(), [&](const Triplet& t) { return t.subject == a && t.predicate == p && t.object == b; });
  };
  for (const auto& o : s.objects) {
    if (o.name != "manipulator") w.present.insert(o.name);
  }
  for (const auto& x : w.present) {
    w.where[x] = "table";
    for (const auto& y : w.present) {
      if (rel(x, "in", y) || rel(y, "with", x)) w.where[x] = "in " + y;
      else if ((rel(x, "on", y) || rel(y, "under", x)) && w.where[x] == "table") w.where[x] = "on " + y;
    }
    if (rel("manipulator", "hold", x) || rel(x, "hold", "manipulator")) {
      w.hand = x;
    }
  }
  if (!w.hand.empty()) {
    // Where the held object would land if let go: what it rests on, or where that rests. The dataset's
    // "above" is not a footprint (a lifted object is above nearly everything), so it does not count.
    const std::string& rest = w.where[w.hand];
    if (rest != "table") {
      const std::string under = rest.substr(rest.find(' ') + 1);
      const std::string& below = w.where[under];
      w.over = below != "table" && below != "hand" ? below.substr(below.find(' ') + 1) : under;
    }
    w.where[w.hand] = "hand";
  }
  return w;
}

std::string step_text(const Action& a) { return "<" + a.operation + ", " + a.object + ">"; }

}  // namespace

const std::vector<Goal>* GoalSet::goals_for(const std::string& instruction) const {
  const std::string k = normal(instruction);
  for (const auto& [names, goals] : tasks) {
    for (const auto& n : names) {
      if (normal(n) == k) return &goals;
    }
  }
  return nullptr;
}

GoalSet load_goals(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot be read (the goal file)");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for a number no double holds
    throw std::runtime_error(path + ": not JSON: " + e.what());
  }
  auto bad = [&](const std::string& where, const std::string& what) { return std::runtime_error(path + ": " + where + ": " + what); };
  GoalSet g;
  if (!j.is_object() || !j.contains("tasks") || !j["tasks"].is_array()) throw bad("tasks", "expected a list of tasks");
  if (j.contains("categories")) {
    if (!j["categories"].is_object()) throw bad("categories", "expected an object of lists of classes");
    for (const auto& [k, v] : j["categories"].items()) {
      if (!v.is_array()) throw bad("categories." + k, "expected a list of classes");
      for (std::size_t q = 0; q < v.size(); ++q) {
        if (!v[q].is_string()) throw bad("categories." + k + "[" + std::to_string(q) + "]", "expected a class name");
        g.categories[k].push_back(v[q].get<std::string>());
      }
    }
  }
  for (std::size_t t = 0; t < j["tasks"].size(); ++t) {
    const auto& task = j["tasks"][t];
    const std::string at = "tasks[" + std::to_string(t) + "]";
    if (!task.is_object() || !task.contains("instructions") || !task["instructions"].is_array() || task["instructions"].empty()) throw bad(at + ".instructions", "expected a list of instructions");
    if (!task.contains("goals") || !task["goals"].is_array() || task["goals"].empty()) throw bad(at + ".goals", "expected a list of goal predicates");
    std::vector<std::string> names;
    for (std::size_t q = 0; q < task["instructions"].size(); ++q) {
      if (!task["instructions"][q].is_string()) throw bad(at + ".instructions[" + std::to_string(q) + "]", "expected a string");
      names.push_back(task["instructions"][q].get<std::string>());
    }
    std::vector<Goal> goals;
    for (std::size_t q = 0; q < task["goals"].size(); ++q) {
      const auto& e = task["goals"][q];
      const std::string gat = at + ".goals[" + std::to_string(q) + "]";
      Goal goal;
      if (e.is_object() && e.contains("hand")) {
        if (e["hand"] != "empty") throw bad(gat + ".hand", "the one hand goal is \"empty\"");
        goal.hand_empty = true;
      } else {
        for (const char* k : {"every", "is", "of"}) {
          if (!e.is_object() || !e.contains(k) || !e[k].is_string()) throw bad(gat + "." + k, "expected a string (a goal is {every, is, of} or {hand: empty})");
        }
        goal.every = e["every"];
        goal.relation = e["is"];
        goal.object = e["of"];
        if (goal.relation != "in" && goal.relation != "on") throw bad(gat + ".is", "'" + goal.relation + "': the relations are in and on");
      }
      goals.push_back(goal);
    }
    g.tasks.emplace_back(std::move(names), std::move(goals));
  }
  return g;
}

Verdict judge(const SceneRecord& scene, const std::vector<Action>& actions, const GoalSet& goal_set) {
  Verdict v;
  World w = world_of(scene);
  std::string approached;
  bool moved = false;  // the hand has moved since the start: what it hung over no longer counts
  auto fail = [&](std::size_t k, const std::string& why) {
    v.failed_step = static_cast<int>(k);
    v.why = step_text(actions[k]) + " (step " + std::to_string(k + 1) + "): " + why;
    return v;
  };
  for (std::size_t k = 0; k < actions.size(); ++k) {
    const Action& a = actions[k];
    const bool first = k == 0, last = k + 1 == actions.size();
    if (a.operation == "start") {
      if (!first || a.object != "start") return fail(k, "start opens the sequence, as <start, start>");
      continue;
    }
    if (first) return fail(k, "the sequence does not open with <start, start>");
    if (a.operation == "stop") {
      if (!last || a.object != "stop") return fail(k, "stop closes the sequence, as <stop, stop>");
      continue;
    }
    if (last) return fail(k, "the sequence does not close with <stop, stop>");
    if (!w.present.count(a.object)) return fail(k, a.object + " is not in the scene");
    if (a.operation == "movetogether") {
      if (w.hand != a.object) return fail(k, "the hand does not hold " + a.object);
      moved = true;
      approached.clear();
    } else if (a.operation == "approach") {
      if (w.hand == a.object) return fail(k, a.object + " is in the hand");
      if (!w.hand.empty() && (w.where[a.object] == "in " + w.hand || w.where[a.object] == "on " + w.hand)) {
        return fail(k, a.object + " is " + w.where[a.object] + ", which the hand holds");
      }
      approached = a.object;
      moved = true;
    } else if (a.operation == "grasp") {
      if (!w.hand.empty()) return fail(k, "the hand already holds " + w.hand);
      for (const auto& [other, where] : w.where) {
        if (where == "in " + a.object || where == "on " + a.object) return fail(k, other + " is " + where + ": an object that holds or carries another is not grasped");
      }
      w.hand = a.object;
      w.where[a.object] = "hand";
      approached.clear();
      moved = true;
    } else if (a.operation == "place") {
      if (w.hand != a.object) return fail(k, "the hand does not hold " + a.object);
      const std::string to = !approached.empty() ? approached : !moved ? w.over : "";
      w.where[a.object] = to.empty() ? "table" : (holds_inside(to) ? "in " : "on ") + to;
      w.hand.clear();
      approached.clear();
    } else {
      return fail(k, "the operation " + a.operation + " is not simulated here (the dataset's clean-up task uses start, movetogether, approach, grasp, place, stop)");
    }
  }
  v.feasible = true;
  const std::vector<Goal>* goals = goal_set.goals_for(scene.instruction);
  if (goals == nullptr) {
    v.unmet.push_back("no goal for the instruction '" + scene.instruction + "' in the goal file");
    return v;
  }
  for (const Goal& g : *goals) {
    if (g.hand_empty) {
      if (!w.hand.empty()) v.unmet.push_back("the hand still holds " + w.hand);
      continue;
    }
    if (!w.present.count(g.object)) continue;
    std::vector<std::string> subjects;
    const auto c = goal_set.categories.find(g.every);
    if (c != goal_set.categories.end()) subjects = c->second;
    else subjects = {g.every};
    for (const auto& s : subjects) {
      if (!w.present.count(s)) continue;
      if (w.where[s] != g.relation + " " + g.object) v.unmet.push_back(s + " is not " + g.relation + " the " + g.object + " (" + w.where[s] + ")");
    }
  }
  v.goal = v.unmet.empty();
  return v;
}

}  // namespace sgflow::atomic::dt_alita
