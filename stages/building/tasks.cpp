// The template tasks of the generated buildings (the first version's four templates, kept as the
// instruction sets' baseline and for the generated task lists), and the goal check on a building.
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
// Instructions and goals.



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

}  // namespace sgflow::building
