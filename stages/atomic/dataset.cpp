// The generated dataset: random scenes with the paper's interference cases, annotated by annotator.cpp.
#include "atomic.hpp"

#include <algorithm>
#include <random>

namespace sgflow::atomic {

const std::map<int, std::string>& task_instructions() {
  static const std::map<int, std::string> t = {{1, "organize the desktop"},        {2, "get a cup of water"},
                                               {3, "wash the bowl"},               {4, "put banana onto plate"},
                                               {5, "pour water from cup into bowl"}, {6, "wash the green fruits"},
                                               {7, "put orange into bowl"},        {8, "pour water into kettle"}};
  return t;
}

namespace {

Scene random_scene(std::mt19937_64& rng, int task) {
  auto chance = [&](double p) { return std::uniform_real_distribution<double>(0, 1)(rng) < p; };
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  Scene s;
  std::vector<std::string> ids = {"plate", "bowl", "cup", "kettle", "sponge"};
  if (chance(0.6)) ids.push_back("lid");
  std::vector<std::string> fruit_pool = {"banana", "apple", "orange", "pear", "lime"};
  std::shuffle(fruit_pool.begin(), fruit_pool.end(), rng);
  const int n_fruits = 1 + static_cast<int>(rng() % 4);
  for (int k = 0; k < n_fruits; ++k) ids.push_back(fruit_pool[static_cast<std::size_t>(k)]);
  // Each task's objects are there.
  auto ensure = [&](const std::string& id) {
    if (std::find(ids.begin(), ids.end(), id) == ids.end()) ids.push_back(id);
  };
  if (task == 4) ensure("banana");
  if (task == 7) ensure("orange");
  if (task == 6 && std::none_of(ids.begin(), ids.end(), [](const std::string& i) { return i == "pear" || i == "lime" || i == "apple"; })) ensure("pear");
  // Distinct x positions.
  std::vector<double> xs;
  for (std::size_t k = 0; k < ids.size(); ++k) xs.push_back(-0.5 + static_cast<double>(k) * (1.0 / static_cast<double>(ids.size())) + uniform(0, 0.02));
  std::shuffle(xs.begin(), xs.end(), rng);
  for (std::size_t k = 0; k < ids.size(); ++k) {
    Thing t;
    t.id = ids[k];
    t.x = xs[k];
    t.container = kContainers.count(t.id) > 0;
    static const std::map<std::string, std::string> colors = {{"plate", "white"}, {"bowl", "blue"}, {"cup", "red"}, {"kettle", "silver"}, {"sponge", "yellow"},
                                                              {"lid", "silver"}, {"banana", "yellow"}, {"orange", "orange"}, {"pear", "green"}, {"lime", "green"}};
    t.color = t.id == "apple" ? (chance(0.5) ? "green" : "red") : colors.at(t.id);
    t.stiffness = kFruits.count(t.id) ? uniform(300, 900) : t.id == "sponge" ? uniform(30, 80) : uniform(2000, 8000);
    s.things.push_back(t);
    s.support[t.id] = "table";
  }
  if (task == 6 && std::none_of(s.things.begin(), s.things.end(), [](const Thing& t) { return kFruits.count(t.id) && t.color == "green"; }))
    s.thing(std::find_if(s.things.begin(), s.things.end(), [](const Thing& t) { return kFruits.count(t.id) > 0; })->id)->color = "green";
  // Water: the kettle for #2, the cup for #5 and #8, sometimes elsewhere.
  s.thing("kettle")->content = (task == 2 || (task != 8 && chance(0.5))) ? "water" : "";
  s.thing("cup")->content = (task == 5 || task == 8) ? "water" : (task == 2 ? "" : chance(0.3) ? "water" : "");
  if (task == 5) s.thing("bowl")->content.clear();
  // Fruit already on the plate; something dropped in a container; the lid on the kettle.
  for (auto& t : s.things)
    if (kFruits.count(t.id) && chance(0.3)) s.support[t.id] = "plate";
  if (task == 4) s.support["banana"] = "table";
  if (task == 7) s.support["orange"] = chance(0.5) ? "table" : "plate";
  if (s.thing("lid") && chance(0.5)) s.support["lid"] = "kettle";
  if (chance(0.3)) {
    std::vector<std::string> smalls;
    for (const auto& t : s.things)
      if ((kFruits.count(t.id) || t.id == "sponge") && !(task == 4 && t.id == "banana") && !(task == 7 && t.id == "orange")) smalls.push_back(t.id);
    if (!smalls.empty()) {
      const std::string o = smalls[rng() % smalls.size()];
      const std::string c = chance(0.6) ? "bowl" : "cup";
      if (!(o == "sponge" && task == 3)) s.support[o] = c;
    }
  }
  // An obstacle in front of an object on the table.
  if (chance(0.25)) {
    const Thing& a = s.things[rng() % s.things.size()];
    const Thing& b = s.things[rng() % s.things.size()];
    if (a.id != b.id && s.support[a.id] == "table" && s.support[b.id] == "table" && a.id != "lid") s.in_front.insert({a.id, b.id});
  }
  return s;
}

// Whether the world allows the task at all: its objects are there, water is where a pour needs it (or the
// target already holds some), there is a green fruit to wash. A fact of the world, asked of the world:
// whether the annotator reaches the goal is not asked, so samples are kept either way and the protocol is
// measured on the scenes it fails too.
bool feasible(const Scene& s, int task) {
  auto water = [&](const std::string& id) { return s.thing(id) != nullptr && s.thing(id)->content == "water"; };
  auto water_besides = [&](const std::string& id) {
    return std::any_of(s.things.begin(), s.things.end(), [&](const Thing& t) { return t.id != id && t.container && t.content == "water"; });
  };
  switch (task) {
    case 1: return s.thing("plate") != nullptr;
    case 2: return s.thing("cup") != nullptr && (water("cup") || water_besides("cup"));
    case 3: return s.thing("bowl") != nullptr && s.thing("sponge") != nullptr;
    case 4: return s.thing("banana") != nullptr && s.thing("plate") != nullptr;
    case 5: return s.thing("bowl") != nullptr && (water("bowl") || water("cup"));
    case 6: return !fruits_by_x(s, true).empty();
    case 7: return s.thing("orange") != nullptr && s.thing("bowl") != nullptr;
    case 8: return s.thing("kettle") != nullptr && (water("kettle") || water_besides("kettle"));
    default: return false;
  }
}

}  // namespace

std::vector<Sample> generate_samples(int task, int count, std::uint64_t seed, bool interference) {
  std::mt19937_64 rng(seed * 1000003ULL + static_cast<std::uint64_t>(task));
  std::vector<Sample> out;
  for (int tries = 0; static_cast<int>(out.size()) < count && tries < count * 100; ++tries) {
    Scene s = random_scene(rng, task);
    if (!feasible(s, task)) continue;
    Sample smp;
    smp.task = task;
    smp.instruction = task_instructions().at(task);
    if (interference) {
      // Run part of the annotated sequence, then change the scene or the task.
      const std::vector<Action> seq = annotate(s, task);
      const std::size_t k = 1 + rng() % std::max<std::size_t>(1, seq.size() - 1);
      for (std::size_t i = 0; i < k && i < seq.size(); ++i) apply(s, seq[i]);
      const int kind = static_cast<int>(rng() % 5);
      std::vector<std::string> loose;
      for (const auto& t : s.things)
        if ((kFruits.count(t.id) || t.id == "sponge") && t.id != s.holding) loose.push_back(t.id);
      if (kind == 0 && !loose.empty()) {
        const std::string o = loose[rng() % loose.size()];
        const std::string c = rng() % 2 ? "bowl" : "cup";
        s.support[o] = c;
        smp.interference = o + " dropped into " + c;
      } else if (kind == 1 && s.thing("lid") && s.holding != "lid") {
        s.support["lid"] = "kettle";
        smp.interference = "lid put on the kettle";
      } else if (kind == 2 && s.things.size() > 2) {
        const Thing& a = s.things[rng() % s.things.size()];
        const Thing& b = s.things[rng() % s.things.size()];
        if (a.id != b.id && a.id != s.holding && b.id != s.holding && a.id != "lid" && s.support.count(a.id) && s.support.count(b.id)) {
          s.in_front.insert({a.id, b.id});
          smp.interference = a.id + " moved in front of " + b.id;
        }
      } else if (kind == 3) {
        int other = 1 + static_cast<int>(rng() % 6);
        if (other == task) other = other % 6 + 1;
        if (feasible(s, other)) {
          smp.task = other;
          smp.instruction = task_instructions().at(other);
          smp.interference = "task switched from #" + std::to_string(task) + " to #" + std::to_string(other);
        }
      } else if (kind == 4) {
        for (const std::string f : {"banana", "apple", "orange", "pear", "lime"}) {
          if (s.thing(f)) continue;
          Thing t;
          t.id = f;
          t.x = std::uniform_real_distribution<double>(-0.55, 0.55)(rng);
          t.color = f == "apple" ? "green" : f == "banana" ? "yellow" : f == "orange" ? "orange" : "green";
          t.stiffness = 500;
          s.things.push_back(t);
          s.support[f] = "table";
          smp.interference = "a " + f + " appeared";
          break;
        }
      }
      if (smp.interference.empty() || !feasible(s, smp.task)) continue;
    }
    smp.scene = s;
    smp.expected = annotate(s, smp.task);
    out.push_back(std::move(smp));
  }
  return out;
}

}  // namespace sgflow::atomic
