// The planner backend: the instruction's tasks decomposed into macros (put X on D, pour H into Y, empty
// H, wash a container, wash a fruit), each expanded over the planner's model of the scene, which every
// emitted action updates. The language front end is language.cpp; the world is world.cpp.
#include "atomic.hpp"

#include <algorithm>
#include <chrono>

namespace sgflow::atomic {

std::vector<std::string> fruits_by_x(const Scene& s, bool green_only) {
  std::vector<const Thing*> v;
  for (const auto& t : s.things)
    if (kFruits.count(t.id) && (!green_only || t.color == "green")) v.push_back(&t);
  std::sort(v.begin(), v.end(), [](const Thing* a, const Thing* b) { return a->x < b->x; });
  std::vector<std::string> out;
  for (const Thing* t : v) out.push_back(t->id);
  return out;
}

namespace {

std::string water_source(const Scene& s, const std::string& target, const std::set<std::string>& avoid = {}) {
  std::vector<const Thing*> v;
  for (const auto& t : s.things)
    if (t.container && t.content == "water" && t.id != target && !avoid.count(t.id)) v.push_back(&t);
  std::sort(v.begin(), v.end(), [](const Thing* a, const Thing* b) { return (a->id == "kettle") > (b->id == "kettle") || ((a->id == "kettle") == (b->id == "kettle") && a->x < b->x); });
  return v.empty() ? "" : v.front()->id;
}

}  // namespace

namespace {

// The fruits of a colour ("" any), left to right.
std::vector<std::string> fruits_of(const Scene& s, const std::string& color) {
  std::vector<std::string> v = fruits_by_x(s, false);
  if (!color.empty()) v.erase(std::remove_if(v.begin(), v.end(), [&](const std::string& f) { return s.thing(f)->color != color; }), v.end());
  return v;
}
std::string fruit_color(const Task& t) { return t.green_fruits ? "green" : t.color; }

std::string support_of(const Scene& s, const std::string& id) {
  const auto it = s.support.find(id);
  return it == s.support.end() ? std::string() : it->second;
}

// The task's own goal, without the hand.
std::string task_unmet(const Scene& s, const Task& t) {
  switch (t.kind) {
    case TaskKind::kOrganize: {
      const std::string dest = t.target.empty() ? "plate" : t.target;
      for (const auto& f : fruits_of(s, t.color))
        if (!t.except.count(f) && support_of(s, f) != dest) return f + " is not on or in the " + dest;
      break;
    }
    case TaskKind::kPut:
      if (support_of(s, t.object) != t.target) return t.object + " is not on or in " + t.target;
      break;
    case TaskKind::kKeepOff:
      if (support_of(s, t.object) == t.target) return t.object + " is still on or in " + t.target;
      break;
    case TaskKind::kGetWater:
    case TaskKind::kPour:
      if (!s.thing(t.target) || s.thing(t.target)->content != "water") return t.target + " holds no water";
      break;
    case TaskKind::kEmpty:
      if (!s.thing(t.object) || !s.thing(t.object)->content.empty()) return t.object + " still holds water";
      if (!s.inside(t.object).empty()) return t.object + " still holds " + s.inside(t.object).front();
      break;
    case TaskKind::kWash:
      if (t.object.empty()) {
        for (const auto& f : fruits_of(s, fruit_color(t)))
          if (!t.except.count(f) && (!s.thing(f)->clean || support_of(s, f).empty())) return f + " is not washed and put down";
      } else if (!s.thing(t.object) || !s.thing(t.object)->clean) {
        return t.object + " is not clean";
      }
      break;
    case TaskKind::kNothing:
      break;
  }
  return "";
}

}  // namespace

std::string goal_unmet(const Scene& s, const Task& t) { return goal_unmet(s, std::vector<Task>{t}); }

std::string goal_unmet(const Scene& s, const std::vector<Task>& tasks) {
  for (const auto& t : tasks)
    if (std::string why = task_unmet(s, t); !why.empty()) return why;
  if (!s.holding.empty()) return "the gripper still holds " + s.holding;
  return "";
}

bool reaches_goal(const Scene& start, const std::string& instruction, const std::vector<Action>& actions) {
  std::string error;
  const auto tasks = read_instruction(instruction, error);
  if (!tasks) return false;
  Scene s = start;
  for (const auto& a : actions)
    if (!apply(s, a).empty()) return false;
  return goal_unmet(s, *tasks).empty();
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
  bool reach(const std::string& x) { return clear_front(x, 0) && emit("approach", x) && emit("grasp", x); }
  // Pushes aside what stands in front of x, and first what stands in front of that (a chain of
  // obstacles; a cycle is refused by the depth bound).
  bool clear_front(const std::string& x, int depth) {
    if (depth > 16) {
      if (error_.empty()) error_ = "the objects in front of " + x + " block each other";
      return false;
    }
    std::vector<std::string> obstacles;
    for (const auto& [o, t] : s_.in_front)
      if (t == x) obstacles.push_back(o);
    std::sort(obstacles.begin(), obstacles.end(), [&](const auto& a, const auto& b) { return s_.thing(a)->x < s_.thing(b)->x; });
    for (const auto& o : obstacles)
      if (!clear_front(o, depth + 1) || !emit("approach", o) || !emit("push", o)) return false;
    return true;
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
  // Takes out what is in `h` (onto the table), then pours its water down the basin.
  bool empty(const std::string& h) {
    if (!s_.inside(h).empty() && (!free_hand("") || !clear(h, false))) return false;
    if (s_.thing(h)->content.empty()) return free_hand("");
    if (!free_hand(h)) return false;
    if (s_.holding != h && !reach(h)) return false;
    if (s_.at != "basin" && !emit("move_together", "basin")) return false;
    return emit("pour_into", "basin") && emit("move_together", "table") && emit("place", h);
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

AtomicPlan plan(const SemanticNetwork& n, const std::string& instruction) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string error;
  const auto tasks = read_instruction(instruction, error);
  AtomicPlan r;
  if (!tasks) {
    r.status = error;
    r.bad_input = true;
  } else {
    r = plan_tasks(n, *tasks);
  }
  r.us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

AtomicPlan plan_tasks(const SemanticNetwork& n, const std::vector<Task>& tasks) {
  const auto t0 = std::chrono::steady_clock::now();
  AtomicPlan r;
  auto done = [&](bool ok, std::string status, bool bad_input = false) {
    r.ok = ok;
    r.bad_input = bad_input;
    r.status = std::move(status);
    r.us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    if (!ok && !bad_input) r.actions.clear();  // a request that cannot be done touches nothing
    return r;
  };
  Scene scene;
  try {
    scene = scene_of(n);
  } catch (const std::exception& e) {
    return done(false, e.what(), true);
  }
  for (const auto& t : scene.things)
    if (t.id == "gripper") return done(false, "the network names an object 'gripper', the robot's own name", true);
  if (!scene.holding.empty() && !scene.thing(scene.holding)) return done(false, "the gripper holds " + scene.holding + ", which is not in the network", true);
  std::string error;
  auto need = [&](const std::string& id) -> bool {
    if (scene.thing(id) || id == "table") return true;
    error = "there is no " + id + " in the scene";
    return false;
  };
  auto container = [&](const std::string& id) { return scene.thing(id) != nullptr && scene.thing(id)->container; };
  // Every task is checked against the scene before anything is planned, so a request that cannot be
  // done is refused whole.
  for (const auto& t : tasks) {
    // "the green apple" where the apple is red: not the object asked for.
    if (!t.object.empty() && !t.color.empty() && scene.thing(t.object) && scene.thing(t.object)->color != t.color)
      return done(false, "the " + t.object + " is " + scene.thing(t.object)->color + ", not " + t.color);
    switch (t.kind) {
      case TaskKind::kOrganize:
        if (!need(t.target.empty() ? "plate" : t.target)) return done(false, error);
        if (!t.color.empty() && fruits_of(scene, t.color).empty()) return done(false, "there is no " + t.color + " fruit in the scene");
        if (!t.target.empty() && !kSurfaces.count(t.target) && !container(t.target))
          return done(false, t.target + " is not a place to put fruit");
        break;
      case TaskKind::kPut:
        if (!need(t.object) || !need(t.target)) return done(false, error);
        if (t.object == t.target) return done(false, "cannot put " + t.object + " onto itself");
        if (t.object == "table") return done(false, "the table does not move");
        if (!kSurfaces.count(t.target) && !container(t.target) && !(t.object == "lid" && t.target == "kettle"))
          return done(false, t.target + " is not a place to put " + t.object);
        break;
      case TaskKind::kKeepOff:
        if (!need(t.object) || (t.target != "table" && !need(t.target))) return done(false, error);
        if (t.target == "table") return done(false, "everything not held stands on the table or on something on it");
        break;
      case TaskKind::kGetWater:
      case TaskKind::kPour:
        if (!need(t.target)) return done(false, error);
        if (!container(t.target)) return done(false, t.target + " is not a container to pour into");
        if (!t.object.empty()) {
          if (!need(t.object)) return done(false, error);
          if (!container(t.object)) return done(false, t.object + " is not a container to pour from");
          if (t.object == t.target) return done(false, "cannot pour " + t.object + " into itself");
        }
        break;
      case TaskKind::kEmpty:
        if (!need(t.object)) return done(false, error);
        if (!container(t.object)) return done(false, t.object + " is not a container to empty");
        break;
      case TaskKind::kWash:
        if (t.object.empty() && !fruit_color(t).empty() && fruits_of(scene, fruit_color(t)).empty()) return done(false, "there is no " + fruit_color(t) + " fruit in the scene");
        if (t.object.empty()) break;
        if (!need(t.object)) return done(false, error);
        if (!kFruits.count(t.object) && !container(t.object)) return done(false, t.object + " is neither a container nor a fruit to wash");
        if (!kFruits.count(t.object) && !need("sponge")) return done(false, error);
        break;
      case TaskKind::kNothing:
        break;
    }
  }
  Expander e(scene);
  bool ok = true;
  for (const auto& t : tasks) {
    if (!ok) break;
    switch (t.kind) {
      case TaskKind::kOrganize:
        for (const auto& f : fruits_of(e.s_, t.color))
          if (!t.except.count(f)) ok = ok && e.put(f, t.target.empty() ? "plate" : t.target);
        break;
      case TaskKind::kPut:
        ok = e.put(t.object, t.target);
        break;
      case TaskKind::kKeepOff:
        if (support_of(e.s_, t.object) == t.target || e.s_.holding == t.object) ok = e.put(t.object, "table");
        break;
      case TaskKind::kGetWater:
      case TaskKind::kPour: {
        const Thing* target = e.s_.thing(t.target);
        if (target->content == "water") break;  // done but for the hand
        std::string source = t.object;
        const Thing* held = e.s_.thing(e.s_.holding);
        if (source.empty()) source = held && held->content == "water" && held->id != t.target && !t.except.count(held->id) ? e.s_.holding : water_source(e.s_, t.target, t.except);
        if (source.empty()) return done(false, "no container with water to pour into " + t.target + (t.except.empty() ? "" : " but what is to be left alone"));
        if (e.s_.thing(source)->content != "water") return done(false, source + " holds no water");
        ok = e.pour(source, t.target);
        break;
      }
      case TaskKind::kEmpty:
        ok = e.empty(t.object);
        break;
      case TaskKind::kWash:
        if (t.object.empty()) {
          for (const auto& f : fruits_of(e.s_, fruit_color(t)))
            if (!t.except.count(f)) ok = ok && e.wash_fruit(f);
        } else if (kFruits.count(t.object)) {
          ok = e.wash_fruit(t.object);
        } else {
          ok = e.wash_container(t.object);
        }
        break;
      case TaskKind::kNothing:
        break;
    }
  }
  if (ok) ok = e.free_hand("");
  r.actions = e.out_;
  if (!ok) return done(false, e.error_.empty() ? "no plan" : e.error_);
  if (const std::string unmet = goal_unmet(e.s_, tasks); !unmet.empty()) return done(false, "the plan leaves the goal unmet: " + unmet);
  return done(true, "ok");
}

}  // namespace sgflow::atomic
