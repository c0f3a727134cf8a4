// The annotation protocol of the generated dataset (paper 003's tasks), kept apart from the planner
// backend (atomic.cpp's plan): one script per task family, written from the tasks' definitions in
// README.md, that acts in the simulator as it writes each step.
#include "atomic.hpp"

#include <algorithm>

namespace sgflow::atomic {

namespace {

// The annotator's protocol, one function per task family, written from the rules of the task
// definitions (README): clear the target (lid, then contents left to right, onto the table) before a
// pour, a scrub or a put into it; push aside what stands in front of an object before approaching it;
// put down first whatever the hand holds that the task does not use (where it was moved to if that is a
// surface, else on the table); several objects left to right; washed fruit goes onto the plate.
struct Annotator {
  Scene s;
  std::vector<Action> seq;
  void act(const std::string& op, const std::string& obj) {
    seq.push_back({op, obj});
    apply(s, seq.back());
  }
  void approach_and_grasp(const std::string& x) {
    std::vector<std::pair<double, std::string>> blockers;
    for (const auto& [o, t] : s.in_front)
      if (t == x) blockers.emplace_back(s.thing(o)->x, o);
    std::sort(blockers.begin(), blockers.end());
    for (const auto& b : blockers) {
      act("approach", b.second);
      act("push", b.second);
    }
    act("approach", x);
    act("grasp", x);
  }
  void put_down_unless(const std::string& keep) {
    if (s.holding.empty() || s.holding == keep) return;
    const std::string h = s.holding;
    if (s.at != "table" && s.at != "plate") act("move_together", "table");
    act("place", h);
  }
  void empty_container(const std::string& y, bool lid_only) {
    for (const auto& o : s.inside(y)) {
      if (lid_only && o != "lid") continue;
      put_down_unless("");
      approach_and_grasp(o);
      act("move_together", "table");
      act("place", o);
    }
  }
  std::string on(const std::string& id) const {
    auto it = s.support.find(id);
    return it == s.support.end() ? "" : it->second;
  }
  void pick_place(const std::string& x, const std::string& d) {
    if (on(x) == d && s.holding != x) return;
    if (kContainers.count(d)) empty_container(d, true);
    put_down_unless(x);
    if (s.holding != x) approach_and_grasp(x);
    if (s.at != d) act("move_together", d);
    act("place", x);
  }
  void pour(const std::string& h, const std::string& y) {
    if (s.thing(y)->content == "water") return put_down_unless("");
    if (!s.inside(y).empty()) {
      put_down_unless("");
      empty_container(y, false);
    }
    put_down_unless(h);
    if (s.holding != h) approach_and_grasp(h);
    if (s.at != y) act("move_together", y);
    if (s.thing(y)->content != "water") act("pour_into", y);
    act("move_together", "table");
    act("place", h);
  }
};

}  // namespace

std::vector<Action> annotate(const Scene& scene, int task) {
  Annotator a{scene, {}};
  auto fruits = [&](bool green) {
    std::vector<std::pair<double, std::string>> v;
    for (const auto& t : a.s.things)
      if (kFruits.count(t.id) && (!green || t.color == "green")) v.emplace_back(t.x, t.id);
    std::sort(v.begin(), v.end());
    return v;
  };
  switch (task) {
    case 1:
      for (const auto& f : fruits(false)) a.pick_place(f.second, "plate");
      break;
    case 4: a.pick_place("banana", "plate"); break;
    case 7: a.pick_place("orange", "bowl"); break;
    case 2: a.pour("kettle", "cup"); break;
    case 5: a.pour("cup", "bowl"); break;
    case 8: a.pour("cup", "kettle"); break;
    case 3:
      if (!a.s.thing("bowl")->clean || a.s.holding == "sponge") {
        if (!a.s.inside("bowl").empty()) {
          a.put_down_unless("");
          a.empty_container("bowl", false);
        }
        a.put_down_unless("sponge");
        if (a.s.holding != "sponge") a.approach_and_grasp("sponge");
        if (!a.s.thing("bowl")->clean) {
          if (a.s.at != "bowl") a.act("move_together", "bowl");
          a.act("stir", "sponge");
        }
        a.act("move_together", "table");
        a.act("place", "sponge");
      }
      break;
    case 6:
      for (const auto& f : fruits(true)) {
        const std::string& id = f.second;
        if (a.s.thing(id)->clean && a.s.holding != id) continue;
        a.put_down_unless(id);
        if (a.s.holding != id) a.approach_and_grasp(id);
        if (!a.s.thing(id)->clean) {
          if (a.s.at != "basin") a.act("move_together", "basin");
          a.act("hold", id);
        }
        a.act("move_together", "plate");
        a.act("place", id);
      }
      break;
    default: break;
  }
  a.put_down_unless("");
  return a.seq;
}

}  // namespace sgflow::atomic
