// DT-Alita's annotation protocol as general rules (the solver of `sgflow eval atomic --dataset`). It reads
// only the semantic network (dt_alita.cpp's import) and the instruction; the judge (dt_alita_judge.cpp)
// shares nothing with it but the dataset's names.
//
// The rules, written from the dataset's even-numbered scenes (the odd ones are the test split):
//   - "clean up the desktop" (and its paraphrases below): every fruit goes into the bowl, the cup onto the
//     plate; an object whose goal relation already holds is not moved (a held one is let go in place).
//   - The sequence opens with <start, start> and ends with <stop, stop>.
//   - First the held object: onto its goal when the goal is free (the bowl always, the plate when nothing
//     stands on it) as <movetogether, X>, <approach, goal>, <place, X>, or <place, X> alone when X already
//     rests on something in the goal; otherwise (no goal, or the goal occupied) it is put down in place:
//     <movetogether, X>, <place, X>.
//   - Then every fruit not yet in the bowl, left to right (x ascending; objects without a position after
//     the others, in file order): <grasp, F>, <approach, bowl>, <place, F>.
//   - Then the cup, if it is not on the plate and nothing but fruits bound for the bowl stands there:
//     <grasp, cup>, <approach, plate>, <place, cup>.
#include "dt_alita.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <set>
#include <sstream>

namespace sgflow::atomic::dt_alita {

namespace {

bool related(const SemanticNetwork& n, const std::string& s, const std::string& p, const std::string& o) {
  return std::any_of(n.relations.begin(), n.relations.end(), [&](const Triplet& t) { return t.subject == s && t.predicate == p && t.object == o; });
}
// X in Y: written as <X, in, Y> or <Y, with, X>.
bool inside(const SemanticNetwork& n, const std::string& x, const std::string& y) { return related(n, x, "in", y) || related(n, y, "with", x); }
// X on Y: <X, on, Y> or <Y, under, X>.
bool resting_on(const SemanticNetwork& n, const std::string& x, const std::string& y) { return related(n, x, "on", y) || related(n, y, "under", x); }
// X is already at Y: it rests on Y or on something in or on Y (the banana held on the apple in the bowl).
// The dataset's "above" and "below" are not used: a lifted object is above nearly everything.
bool at_goal(const SemanticNetwork& n, const std::string& x, const std::string& y) {
  if (resting_on(n, x, y) || inside(n, x, y)) return true;
  for (const auto& z : n.entities()) {
    if (z != x && z != y && resting_on(n, x, z) && (inside(n, z, y) || resting_on(n, z, y))) return true;
  }
  return false;
}

// The instruction's words: the phrasings of "clean up the desktop" this protocol reads.
bool reads(const std::string& instruction, std::string& why) {
  static const std::set<std::string> verbs = {"clean", "tidy", "clear", "organize", "organise", "sort"};
  static const std::set<std::string> places = {"desktop", "desk", "table", "tabletop"};
  static const std::set<std::string> fillers = {"up", "the", "my", "this", "please"};
  std::string lowered;
  for (const char c : instruction) lowered += std::isalnum(static_cast<unsigned char>(c)) ? static_cast<char>(std::tolower(static_cast<unsigned char>(c))) : ' ';
  std::istringstream in(lowered);
  bool verb = false, place = false;
  std::vector<std::string> unread;
  for (std::string w; in >> w;) {
    if (verbs.count(w)) verb = true;
    else if (places.count(w)) place = true;
    else if (!fillers.count(w)) unread.push_back(w);
  }
  if (!unread.empty()) {
    why = "cannot read";
    for (std::size_t k = 0; k < unread.size(); ++k) why += (k ? ", '" : " '") + unread[k] + "'";
    why += " in '" + instruction + "' (this protocol reads the dataset's task: clean up / tidy / clear / organize the desktop)";
    return false;
  }
  if (!verb || !place) {
    why = "'" + instruction + "' names no task: expected a verb (clean up, tidy, clear, organize) and a place (desktop, desk, table)";
    return false;
  }
  return true;
}

}  // namespace

AtomicPlan plan_protocol(const SemanticNetwork& n, const std::string& instruction) {
  const auto t0 = std::chrono::steady_clock::now();
  AtomicPlan p;
  std::string why;
  if (!reads(instruction, why)) {
    p.status = why;
    p.bad_input = true;
    return p;
  }
  const std::vector<std::string> all = n.entities();
  auto present = [&](const std::string& c) { return std::find(all.begin(), all.end(), c) != all.end(); };
  auto category = [&](const std::string& e) { return n.attribute(e, "category"); };
  // The goal of each object, and whether it holds.
  auto goal_of = [&](const std::string& e) -> std::string {
    if (category(e) == "fruit" && present("bowl")) return "bowl";
    if (e == "cup" && present("plate")) return "plate";
    return "";
  };
  auto done = [&](const std::string& e) {
    const std::string g = goal_of(e);
    return g.empty() || (g == "bowl" ? inside(n, e, g) : resting_on(n, e, g));
  };
  const std::string held = n.object_of("gripper", "holding");
  std::set<std::string> moved;  // handled by an earlier rule
  p.actions.push_back({"start", "start"});
  if (!held.empty()) {
    const std::string g = goal_of(held);
    bool free = !g.empty();
    if (g == "plate") {
      for (const auto& e : all) {
        if (e != held && resting_on(n, e, "plate")) free = false;
      }
    }
    if (free && at_goal(n, held, g)) {
      p.actions.push_back({"place", held});
    } else if (free) {
      p.actions.push_back({"movetogether", held});
      p.actions.push_back({"approach", g});
      p.actions.push_back({"place", held});
    } else {
      p.actions.push_back({"movetogether", held});
      p.actions.push_back({"place", held});
    }
    if (free) moved.insert(held);
  }
  // The fruits, left to right.
  std::vector<std::pair<std::string, double>> fruits;
  std::vector<std::string> unplaced;
  for (const auto& e : all) {
    if (category(e) != "fruit" || moved.count(e) || done(e)) continue;
    const std::string x = n.attribute(e, "x");
    if (x.empty()) unplaced.push_back(e);
    else fruits.emplace_back(e, std::stod(x));
  }
  std::stable_sort(fruits.begin(), fruits.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  for (const auto& e : unplaced) fruits.emplace_back(e, 0.0);
  for (const auto& [f, x] : fruits) {
    p.actions.push_back({"grasp", f});
    p.actions.push_back({"approach", "bowl"});
    p.actions.push_back({"place", f});
  }
  // The plate is free for the cup when what stands on it has been moved to the bowl.
  bool plate_free = true;
  for (const auto& e : all) {
    if (e != "cup" && resting_on(n, e, "plate") && !(category(e) == "fruit" && present("bowl"))) plate_free = false;
  }
  if (present("cup") && !moved.count("cup") && !done("cup") && plate_free) {
    p.actions.push_back({"grasp", "cup"});
    p.actions.push_back({"approach", "plate"});
    p.actions.push_back({"place", "cup"});
  }
  p.actions.push_back({"stop", "stop"});
  p.ok = true;
  p.status = "ok";
  p.us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  return p;
}

}  // namespace sgflow::atomic::dt_alita
