// Helpers shared by the building family's world (world.cpp), template tasks (tasks.cpp) and planner
// (planner.cpp). Internal: not installed, included by those three files only.
#pragma once

#include "building.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace sgflow::building::detail {

using Clock = std::chrono::steady_clock;
inline double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

template <class V>
auto find_id(V& v, const std::string& id) -> decltype(&v[0]) {
  for (auto& x : v)
    if (x.id == id) return &x;
  return nullptr;
}

inline bool looks_like_id(const std::string& w) {
  static const std::regex re("[a-z][a-z_]*_[0-9]+");
  return std::regex_match(w, re);
}

// Room adjacency (both directions) and breadth-first search over it: every room reached from `from`
// with the room it was reached from ("" for `from`) and its distance in gotos.
using Adjacency = std::map<std::string, std::vector<std::string>>;
inline Adjacency adjacency(const Building& b) {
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
inline Reached breadth_first(const Adjacency& adj, const std::string& from) {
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

inline std::string words(const std::string& cls) {  // potted_plant -> "potted plant"
  std::string s = cls;
  std::replace(s.begin(), s.end(), '_', ' ');
  return s;
}

inline const char* article(const std::string& cls) { return std::string("aeiou").find(cls.empty() ? 'x' : cls[0]) != std::string::npos ? "an" : "a"; }

// The template phrasing of a goal list, for Taskography imports and the generated tasks.

inline std::string phrase_goal(const Building& b, const Goal& g) {
  const Asset* s = b.asset(g.asset);
  const std::string room = s ? " in " + s->room : "";
  if (g.switch_to) return std::string("turn ") + (*g.switch_to ? "on " : "off ") + g.asset + room;
  if (g.open_to) return std::string(*g.open_to ? "open " : "close ") + g.asset + room;
  const std::string prep = s && s->affordance == Affordance::kOpenable ? " in " : " on ";
  const std::string what = g.item.empty() ? std::string(article(g.item_class)) + " " + words(g.item_class) : g.item;
  return what + prep + g.asset + room;
}

inline std::string phrase_task(const Building& b, const std::vector<Goal>& goals, int verb) {
  static const char* verbs[] = {"Please move", "Please bring", "Put", "Please place"};
  std::string s;
  for (std::size_t k = 0; k < goals.size(); ++k) {
    if (k == 0) s += goals[k].state_goal() ? "Please " : std::string(verbs[verb % 4]) + " ";
    else s += goals[k].state_goal() ? ", and then " : ", and ";
    s += phrase_goal(b, goals[k]);
  }
  return s + ".";
}

// Words and clauses of an instruction, for the template tasks and the pruning.

inline std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

inline std::vector<std::string> split_words(const std::string& s) {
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

inline std::vector<std::string> split_clauses(std::string s) {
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

}  // namespace sgflow::building::detail
