// The atomic planner's instruction sets (tasks/*.yaml): each instruction planned from the scenes of
// tasks/scenes.yaml, the plan executed in the simulator (world.cpp), the final state judged by
// judge/atomic_judge.cpp against the goal predicates written beside the instruction; the language front
// end beside the template grammar it replaced and a planner that refuses everything.
#include "eval_instructions.hpp"

#include "judge_glue.hpp"

#include <evaluation.hpp>

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <stdexcept>

namespace sgflow::atomic {

namespace {

std::runtime_error at(const std::string& path, const YAML::Node& n, const std::string& what) {
  const YAML::Mark m = n.IsDefined() ? n.Mark() : YAML::Mark::null_mark();
  return std::runtime_error(path + ":" + std::to_string(m.line < 0 ? 1 : m.line + 1) + ":" + std::to_string(m.column < 0 ? 1 : m.column + 1) + ": " + what);
}

YAML::Node load_yaml(const std::string& path) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw std::runtime_error(path + ": cannot be read");
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) + ": malformed YAML: " + e.msg);
  }
}

std::string scalar(const std::string& path, const YAML::Node& n, const char* key, bool required) {
  const YAML::Node v = n[key];
  if (!v) {
    if (required) throw at(path, n, std::string("'") + key + "' is missing");
    return "";
  }
  if (!v.IsScalar()) throw at(path, v, std::string("'") + key + "' must be a string");
  return v.as<std::string>();
}

}  // namespace

std::map<std::string, Scene> load_scenes(const std::string& path) {
  const YAML::Node root = load_yaml(path);
  if (!root.IsMap() || !root["scenes"] || !root["scenes"].IsMap()) throw at(path, root, "expected 'scenes:', a map of scene names");
  std::map<std::string, Scene> out;
  for (const auto& kv : root["scenes"]) {
    const std::string name = kv.first.as<std::string>();
    const YAML::Node& sn = kv.second;
    if (!sn.IsMap() || !sn["things"] || !sn["things"].IsSequence()) throw at(path, sn, "scene '" + name + "': expected 'things:', a list");
    Scene s;
    for (const auto& tn : sn["things"]) {
      if (!tn.IsMap()) throw at(path, tn, "a thing is a map {id, x, color, on, content, clean}");
      for (const auto& f : tn) {
        const std::string k = f.first.as<std::string>();
        if (k != "id" && k != "x" && k != "color" && k != "on" && k != "content" && k != "clean") throw at(path, f.first, "unknown key '" + k + "' (id, x, color, on, content, clean)");
      }
      Thing t;
      t.id = scalar(path, tn, "id", true);
      if (!kFruits.count(t.id) && !kContainers.count(t.id) && t.id != "plate" && t.id != "sponge" && t.id != "lid")
        throw at(path, tn["id"], "'" + t.id + "' is not a catalogue object");
      if (s.thing(t.id)) throw at(path, tn["id"], "'" + t.id + "' twice in scene '" + name + "'");
      try {
        t.x = std::stod(scalar(path, tn, "x", true));
      } catch (const std::invalid_argument&) {
        throw at(path, tn["x"], "x is not a number");
      }
      t.color = scalar(path, tn, "color", true);
      t.container = kContainers.count(t.id) > 0;
      t.content = scalar(path, tn, "content", false);
      if (!t.content.empty() && (t.content != "water" || !t.container)) throw at(path, tn["content"], "only a container holds water");
      const std::string clean = scalar(path, tn, "clean", false);
      if (!clean.empty() && clean != "true" && clean != "false") throw at(path, tn["clean"], "clean is true or false");
      t.clean = clean == "true";
      const std::string on = scalar(path, tn, "on", false);
      if (!on.empty()) s.support[t.id] = on;
      s.things.push_back(t);
    }
    for (const auto& [id, on] : s.support)
      if (!s.exists(on)) throw at(path, sn, "scene '" + name + "': " + id + " stands on '" + on + "', which is not in it");
    s.holding = scalar(path, sn, "holding", false);
    if (!s.holding.empty() && (!s.thing(s.holding) || s.support.count(s.holding))) throw at(path, sn["holding"], "the held thing must be in the scene and stand on nothing");
    if (const YAML::Node f = sn["in_front"]) {
      if (!f.IsSequence()) throw at(path, f, "in_front is a list of [obstacle, target]");
      for (const auto& p : f) {
        if (!p.IsSequence() || p.size() != 2) throw at(path, p, "in_front is a list of [obstacle, target]");
        const std::string a = p[0].as<std::string>(), b = p[1].as<std::string>();
        if (!s.thing(a) || !s.thing(b) || a == b) throw at(path, p, "in_front names two different things of the scene");
        s.in_front.insert({a, b});
      }
    }
    out[name] = s;
  }
  if (out.empty()) throw at(path, root, "no scene");
  return out;
}

std::vector<InstructionItem> load_instruction_set(const std::string& path, const std::map<std::string, Scene>& scenes) {
  const YAML::Node root = load_yaml(path);
  if (!root.IsMap() || !root["tasks"] || !root["tasks"].IsSequence()) throw at(path, root, "expected 'tasks:', a list");
  std::vector<InstructionItem> out;
  for (const auto& n : root["tasks"]) {
    if (!n.IsMap()) throw at(path, n, "a task is a map {text, goal | refuse, kind, scenes}");
    for (const auto& f : n) {
      const std::string k = f.first.as<std::string>();
      if (k != "text" && k != "goal" && k != "refuse" && k != "words" && k != "kind" && k != "scenes") throw at(path, f.first, "unknown key '" + k + "' (text, goal, refuse, words, kind, scenes)");
    }
    InstructionItem it;
    it.line = n.Mark().line + 1;
    it.split = it.line % 2 == 1 ? "dev" : "test";
    it.text = scalar(path, n, "text", true);
    it.kind = scalar(path, n, "kind", true);
    it.refuse = scalar(path, n, "refuse", false);
    if (!it.refuse.empty() && it.refuse != "unreadable" && it.refuse != "impossible") throw at(path, n["refuse"], "refuse is unreadable or impossible");
    if (it.refuse.empty() == !n["goal"]) throw at(path, n, "a task has either a goal or 'refuse'");
    if (const YAML::Node g = n["goal"]) {
      if (!g.IsSequence() || g.size() == 0) throw at(path, g, "goal is a list of predicate sentences");
      for (const auto& p : g) {
        try {
          it.goal.push_back(generated_judge::parse_predicate(p.as<std::string>()));
        } catch (const std::invalid_argument& e) {
          throw at(path, p, e.what());
        }
      }
      it.goal.push_back(generated_judge::parse_predicate("hand empty"));
    }
    if (const YAML::Node w = n["words"]) {
      if (!w.IsSequence() || it.refuse != "unreadable") throw at(path, w, "words: a list, with refuse: unreadable");
      for (const auto& x : w) it.words.push_back(x.as<std::string>());
    }
    if (const YAML::Node s = n["scenes"]) {
      if (!s.IsSequence() || s.size() == 0) throw at(path, s, "scenes is a list of scene names");
      for (const auto& x : s) {
        const std::string name = x.as<std::string>();
        if (!scenes.count(name)) throw at(path, x, "no scene '" + name + "' in the scenes file");
        it.scenes.push_back(name);
      }
    } else {
      for (const auto& [name, sc] : scenes) it.scenes.push_back(name);
    }
    out.push_back(std::move(it));
  }
  return out;
}

std::string judge_instruction(const InstructionItem& it, const Scene& start, const AtomicPlan& p) {
  if (!it.refuse.empty()) {
    if (p.ok) return "planned " + std::to_string(p.actions.size()) + " steps for a request to refuse";
    if (!p.actions.empty()) return "refused after planning steps";
    if (it.refuse == "impossible") return p.bad_input ? "refused as unreadable (" + p.status + "), expected: the world does not allow it" : "";
    if (!p.bad_input) return "refused as not possible (" + p.status + "), expected: unreadable";
    for (const auto& w : it.words)
      if (p.status.find("'" + w + "'") == std::string::npos) return "the refusal does not name '" + w + "': " + p.status;
    return "";
  }
  if (!p.ok) return "no plan: " + p.status;
  Scene end;
  if (std::string why = execute(start, p.actions, end); !why.empty()) return why;
  std::string out;
  for (const auto& u : generated_judge::unmet(it.goal, describe(start), describe(end))) out += (out.empty() ? "" : "; ") + u;
  return out;
}

AtomicPlan plan_with(const std::string& system, const Scene& s, const std::string& instruction) {
  if (system == "language") return plan(network_of(s), instruction);
  AtomicPlan r;
  if (system == "do nothing") return plan_tasks(network_of(s), {Task{TaskKind::kNothing, "", "", false, false, {}, ""}});  // puts down what it holds
  if (system == "refuse all") {
    r.bad_input = true;
    r.status = "refused";
    return r;
  }
  std::string error;
  const auto t = parse_template(instruction, error);
  if (!t) {
    r.bad_input = true;
    r.status = error;
    return r;
  }
  return plan_tasks(network_of(s), {*t});
}

int eval_instruction_sets(const std::vector<std::string>& files, const std::string& scenes_file, int show_failures) {
  std::map<std::string, Scene> scenes;
  std::vector<std::pair<std::string, std::vector<InstructionItem>>> sets;
  try {
    scenes = load_scenes(evaluation::project_file(scenes_file));
    for (const auto& f : files) sets.emplace_back(f, load_instruction_set(evaluation::project_file(f), scenes));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sgflow eval atomic: %s\n", e.what());
    return 1;
  }
  const std::vector<std::string> kinds = {"plain", "synonym", "paraphrase", "negation", "opposite", "exclusion", "multi", "refusal", "impossible"};
  for (const auto& [file, items] : sets) {
    std::printf("\nInstruction set %s (%zu instructions; scenes %s): an instruction succeeds when, from every scene it names, the plan executed "
                "in the simulator ends in a state where judge/atomic_judge.cpp finds every goal predicate of the file (and the hand empty), or, for a "
                "request to refuse, the planner refuses it as the file says (naming the unreadable words; touching nothing). dev = odd lines, "
                "test = even lines. Baselines: the template grammar the front end replaced; doing nothing but putting down what the gripper holds (what a "
                "goal already met in every scene lets pass); refusing everything as unreadable.\n",
                file.c_str(), items.size(), scenes_file.c_str());
    std::printf("%-5s %-18s", "split", "front end");
    for (const auto& k : kinds) std::printf(" %12s", k.c_str());
    std::printf(" %14s  judge\n", "overall");
    std::vector<std::string> failures;
    for (const char* split : {"dev", "test"}) {
      for (const char* system : {"language", "template grammar", "do nothing", "refuse all"}) {
        std::map<std::string, std::pair<int, int>> by_kind;  // ok, n
        int ok = 0, n = 0;
        for (const auto& it : items) {
          if (it.split != split) continue;
          std::string why;
          for (const auto& sc : it.scenes) {
            const Scene& s = scenes.at(sc);
            const std::string w = judge_instruction(it, s, plan_with(system, s, it.text));
            if (!w.empty()) {
              why = "scene " + sc + ": " + w;
              break;
            }
          }
          auto& [k_ok, k_n] = by_kind[it.kind];
          ++k_n;
          ++n;
          if (why.empty()) {
            ++k_ok;
            ++ok;
          } else if (std::string(system) == "language") {
            failures.push_back(std::string(split) + " line " + std::to_string(it.line) + " [" + it.kind + "] '" + it.text + "': " + why);
          }
        }
        std::printf("%-5s %-18s", split, system);
        for (const auto& k : kinds) {
          const auto f = by_kind.find(k);
          if (f == by_kind.end()) {
            std::printf(" %12s", "-");
          } else {
            char cell[32];
            std::snprintf(cell, sizeof cell, "%.1f%% (%d)", 100.0 * f->second.first / f->second.second, f->second.second);
            std::printf(" %12s", cell);
          }
        }
        char all[32];
        std::snprintf(all, sizeof all, "%.1f%% (%d)", n ? 100.0 * ok / n : 0.0, n);
        std::printf(" %14s  judge/atomic_judge.cpp\n", all);
      }
    }
    std::printf("Failures of the language front end (%zu)%s\n", failures.size(), failures.empty() ? "." : ":");
    for (std::size_t k = 0; k < failures.size() && static_cast<int>(k) < std::max(show_failures, 50); ++k) std::printf("  %s\n", failures[k].c_str());
  }
  return 0;
}

}  // namespace sgflow::atomic
