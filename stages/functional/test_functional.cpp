// Paper 002 in the simulated kitchen: the world (spatial edges, ambiguity, the state-aware update and
// its contradictions), the language front end (negations, opposites, synonyms, refusals naming the
// words), the planner (plans derived by search from the graph; "not possible" without a power source),
// and the judge (independent of both: a wrong plan fails it; judge.cpp includes neither), the task data
// (size, kinds, split rule, no sentence shared with these tests), and planner.functional in the harness.
#include "functional.hpp"
#include "judge.hpp"
#include "language.hpp"
#include "planner.hpp"
#include "tasks.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

using namespace sgflow;
using namespace sgflow::functional;

namespace {

int ceil_log2(int n) { return static_cast<int>(std::ceil(std::log2(static_cast<double>(n)) - 1e-9)); }

const std::string kTasks = std::string(SGFLOW_SOURCE_DIR) + "/stages/functional/tasks/instructions.yaml";

// Every instruction these tests (and tests/planners/test_conformance.cpp) feed; none may appear in the
// evaluation data.
const std::vector<std::string> kUnitSentences = {
    "please switch the desk lamp on",    "switch the unicorn on",            "sing me a song",
    "please turn the desk lamp off now", "please turn the desk lamp on now", "would you shut the fridge door", "would you open up the fridge door",
    "stop the microwave now",            "start the microwave now",          "frobnicate the zorp lamp",       "kindly power on the wall lamp",
    "put the plant on",                  "switch burner_2 on",               "switch burner_2 off",            "the icebox should not stay closed",
    "power up the rear left burner",     "light the left burner",            "turn on the front right burner now",
    "turn the television on now",        "turn the floor lamp on now",       "turn the desk light on now",     "paint the ceiling",
    "don't start the microwave now"};

KitchenOptions all_off(std::uint64_t seed = 1) {
  KitchenOptions o;
  o.seed = seed;
  o.p_on = 0;
  return o;
}

std::vector<judging::Predicate> predicates(const std::vector<GoalPredicate>& g) {
  std::vector<judging::Predicate> out;
  for (const auto& p : g) out.push_back({p.key(), p.value});
  return out;
}

}  // namespace

TEST(Functional, SpatialEdgesFollowPositions) {
  const std::vector<Node> nodes = {{"b1", "burner", "stove", 0, 1, 0.9, ""}, {"b2", "burner", "stove", 0.3, 1, 0.9, ""}, {"b3", "burner", "stove", 0, 1.3, 0.9, ""},
                                   {"cup", "cup", "", 0.01, 1.02, 0.9, ""},   {"tv", "tv", "", 5, 5, 1, ""}};
  const auto e = spatial_edges(nodes);
  auto has = [&](const Edge& x) { return std::find(e.begin(), e.end(), x) != e.end(); };
  EXPECT_TRUE(has({"b1", "left", "b2"}));
  EXPECT_TRUE(has({"b2", "right", "b1"}));
  EXPECT_TRUE(has({"b1", "front", "b3"}));
  EXPECT_TRUE(has({"b3", "back", "b1"}));
  EXPECT_TRUE(has({"tv", "far", "cup"}));
  EXPECT_FALSE(has({"b1", "left", "b3"}));
}

TEST(Functional, TheKitchenIsAmbiguousUntilObserved) {
  Kitchen k(KitchenOptions{});
  const Graph g = k.perceived();
  ASSERT_NE(g.hypothesis("adjust", "burner_1"), nullptr);
  EXPECT_EQ(g.hypothesis("adjust", "burner_1")->candidates.size(), 4u);
  EXPECT_EQ(g.hypothesis("power_by", "lamp_1")->candidates.size(), 4u);
  EXPECT_EQ(g.hypothesis("power_by", "lamp_2")->candidates.size(), 4u);
  EXPECT_EQ(g.hypothesis("control", "tv_1")->candidates.size(), 2u);
  EXPECT_EQ(g.source("open_or_close", "fridge_1"), "handle_1");
  EXPECT_EQ(g.source("power_by", "lamp_3"), "cord_3");  // the wall lamp's cord, which pairs with no socket
  EXPECT_EQ(g.node("handle_1")->parent, "fridge_1");     // part-level node
  EXPECT_EQ(g.node("lamp_2")->label, "floor");
  for (const char* plain : {"cup_1", "chair_1", "plant_1"}) {
    ASSERT_NE(g.node(plain), nullptr);
    for (const auto& e : g.functional) EXPECT_TRUE(e.from != plain && e.to != plain) << plain << " has no functional edge";
  }
  EXPECT_NE(k.lamp_plug("lamp_1"), k.lamp_plug("lamp_2"));
  EXPECT_EQ(k.lamp_plug("lamp_3"), "");
  // The JSON form round-trips.
  EXPECT_EQ(to_json(graph_from_json(to_json(g), "g")), to_json(g));
  EXPECT_THROW(graph_from_json("{\"nodes\": [], \"functional\": [[\"a\", \"adjust\", \"b\"]]}", "g.json"), std::runtime_error);
  EXPECT_THROW(graph_from_json("{\"nodes\": [1e400]}", "g.json"), std::runtime_error);  // out_of_range while parsing (fuzz_scene_json)
}

TEST(Functional, TheUpdatePrunesHypothesesAndPropagatesOneToOne) {
  KitchenOptions o = all_off();
  o.burners = 2;
  Kitchen k(o);
  Graph g = k.perceived();
  const std::string knob = k.knob_of("burner_1");
  Observation obs;
  obs.before = k.state();
  ASSERT_EQ(k.step("turn_on(" + knob + ")"), "");
  obs.steps = {"turn_on(" + knob + ")"};
  obs.after = k.state();
  ASSERT_EQ(update(g, obs), "");
  EXPECT_EQ(g.source("adjust", "burner_1"), knob);
  EXPECT_EQ(g.source("adjust", "burner_2"), knob == "knob_1" ? "knob_2" : "knob_1");  // the other one, by the bijection
  EXPECT_EQ(g.hypotheses.size(), 3u);  // the two lamps' plugs and the TV's remote remain
  // A plug that goes in while a lamp is switched off says nothing about that lamp.
  Graph h = k.perceived();
  Observation dark;
  dark.before = k.state();
  ASSERT_EQ(k.step("plug_in(plug_1)"), "");
  dark.steps = {"plug_in(plug_1)"};
  dark.after = k.state();
  ASSERT_EQ(update(h, dark), "");
  EXPECT_EQ(h.hypothesis("power_by", "lamp_1")->candidates.size(), 4u);
}

TEST(Functional, TheStateAloneSettlesWhatItShows) {
  Kitchen k(all_off());
  ASSERT_EQ(k.step("press(button_1)"), "");  // the desk lamp switched on, dark
  for (const char* p : {"plug_1", "plug_2", "plug_3", "plug_4"})
    if (p != k.lamp_plug("lamp_1")) {
      ASSERT_EQ(k.step(std::string("plug_in(") + p + ")"), "");
    }
  Graph g = k.perceived();
  ASSERT_EQ(prune_by_state(g, k.state()), "");
  EXPECT_EQ(g.source("power_by", "lamp_1"), k.lamp_plug("lamp_1"));  // the only plug still out
}

TEST(Functional, ContradictoryObservationsAreAStatus) {
  Kitchen k(all_off());
  Graph g = k.perceived();
  const std::string before = to_json(g);
  Observation obs;
  obs.before = k.state();
  obs.after = obs.before;
  obs.steps = {"turn_on(knob_1)", "turn_on(knob_2)"};
  obs.after["burner_3.power"] = "on";  // two knobs turned on, one burner lit
  const std::string why = update(g, obs);
  EXPECT_NE(why.find("contradictory observation"), std::string::npos) << why;
  EXPECT_EQ(to_json(g), before) << "a contradiction leaves the graph as it was";
  // A broken burner in the world gives the same status from a whole episode, without a crash.
  KitchenOptions o = all_off();
  o.broken = "burner_2";
  Kitchen broken(o);
  const Episode ep = run(broken, "switch burner_2 on");
  EXPECT_FALSE(ep.reached);
  EXPECT_NE(ep.status.find("contradictory observation"), std::string::npos) << ep.status;
}

TEST(FunctionalLanguage, NegationsOppositesAndSynonyms) {
  Kitchen k(all_off());
  const Graph g = k.perceived();
  auto goal = [&](const std::string& s) {
    const Reading r = read_instruction(g, s);
    EXPECT_TRUE(r.understood) << s << ": " << r.refusal;
    return r.goal;
  };
  EXPECT_EQ(goal("please turn the desk lamp off now"), (std::vector<GoalPredicate>{{"lamp_1", "power", "off"}}));
  EXPECT_EQ(goal("please turn the desk lamp on now"), (std::vector<GoalPredicate>{{"lamp_1", "power", "on"}}));
  EXPECT_EQ(goal("would you shut the fridge door"), (std::vector<GoalPredicate>{{"fridge_1", "door", "closed"}}));
  EXPECT_EQ(goal("would you open up the fridge door"), (std::vector<GoalPredicate>{{"fridge_1", "door", "open"}}));
  EXPECT_EQ(goal("the icebox should not stay closed"), (std::vector<GoalPredicate>{{"fridge_1", "door", "open"}}));
  EXPECT_EQ(goal("stop the microwave now"), (std::vector<GoalPredicate>{{"microwave_1", "running", "off"}}));
  EXPECT_EQ(goal("switch burner_2 off"), (std::vector<GoalPredicate>{{"burner_2", "power", "off"}}));
  // Spatial references go through the spatial edges.
  const std::vector<GoalPredicate> rear_left = goal("power up the rear left burner");
  ASSERT_EQ(rear_left.size(), 1u);
  EXPECT_EQ(k.state().at(rear_left[0].node + ".place"), "back_left");
  // Refusals name what they could not read or ground.
  const Reading odd = read_instruction(g, "frobnicate the zorp lamp");
  EXPECT_FALSE(odd.understood);
  EXPECT_EQ(odd.unknown_words, (std::vector<std::string>{"frobnicate", "zorp"}));
  EXPECT_EQ(odd.refusal, "could not read 'frobnicate', 'zorp'");
  EXPECT_NE(read_instruction(g, "light the left burner").refusal.find("which burner"), std::string::npos);
  EXPECT_NE(read_instruction(g, "don't start the microwave now").refusal.find("nothing to be done"), std::string::npos);
  // The keyword baseline reads the opposite instruction as its keyword's "on" state.
  EXPECT_EQ(keyword_baseline(g, "please turn the desk lamp off now").goal, (std::vector<GoalPredicate>{{"lamp_1", "power", "on"}}));
}

TEST(FunctionalLanguage, TheOppositeInstructionEndsInTheAskedStateAndTheJudgeAgrees) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    KitchenOptions o;
    o.seed = seed;  // random initial states: the lamp, the fridge, the microwave start either way
    for (const auto& [on, off, key, on_value, off_value] :
         std::vector<std::tuple<std::string, std::string, std::string, std::string, std::string>>{
             {"please turn the desk lamp on now", "please turn the desk lamp off now", "lamp_1.power", "on", "off"},
             {"would you open up the fridge door", "would you shut the fridge door", "fridge_1.door", "open", "closed"},
             {"start the microwave now", "stop the microwave now", "microwave_1.running", "on", "off"}}) {
      for (const auto& [text, want] : {std::pair{on, on_value}, std::pair{off, off_value}}) {
        Kitchen k(o);
        const auto initial = k.state();
        const Episode ep = run(k, text);
        EXPECT_TRUE(ep.reached) << seed << " '" << text << "': " << ep.status;
        EXPECT_EQ(k.state().at(key), want) << seed << " '" << text << "'";
        const auto v = judging::judge_goal(initial, k.state(), {{key, want}});
        EXPECT_TRUE(v.pass) << seed << " '" << text << "': " << v.reason;
        EXPECT_FALSE(judging::judge_goal(initial, k.state(), {{key, want == on_value ? off_value : on_value}}).pass) << "the judge tells the opposite apart";
      }
    }
  }
}

TEST(FunctionalLanguage, AnUnreadableInstructionIsRefusedNamingTheWords) {
  Kitchen k(KitchenOptions{});
  const auto initial = k.state();
  const Episode ep = run(k, "frobnicate the zorp lamp");
  EXPECT_FALSE(ep.understood);
  EXPECT_NE(ep.status.find("'frobnicate'"), std::string::npos) << ep.status;
  EXPECT_NE(ep.status.find("'zorp'"), std::string::npos) << ep.status;
  EXPECT_TRUE(ep.steps.empty());
  EXPECT_EQ(k.state(), initial);
}

TEST(FunctionalPlanner, PlansComeFromTheGraphBySearch) {
  // The microwave unplugged with its door open: the plan plugs it in and closes the door before the
  // start button (preconditions from power_by and open_or_close), and the judge accepts the result.
  KitchenOptions o = all_off();
  Kitchen k(o);
  ASSERT_EQ(k.step("pull(handle_2)"), "");
  const auto initial = k.state();
  Graph g = k.perceived();
  const Plan p = plan(g, k.state(), {{"microwave_1", "running", "on"}});
  ASSERT_TRUE(p.found) << p.reason;
  ASSERT_EQ(p.steps.size(), 3u);
  EXPECT_EQ(p.steps.back(), "press(button_2)");
  EXPECT_TRUE(std::find(p.steps.begin(), p.steps.end(), "plug_in(plug_mw)") != p.steps.end());
  EXPECT_TRUE(std::find(p.steps.begin(), p.steps.end(), "pull(handle_2)") != p.steps.end());
  for (const auto& s : p.steps) ASSERT_EQ(k.step(s), "");
  EXPECT_TRUE(judging::judge_goal(initial, k.state(), {{"microwave_1.running", "on"}}).pass);
  // Without the power_by edge in the graph there is no plan: it is derived from the edges, not a table.
  Graph cut = g;
  cut.functional.erase(std::remove(cut.functional.begin(), cut.functional.end(), Edge{"plug_mw", "power_by", "microwave_1"}), cut.functional.end());
  Kitchen fresh(o);
  ASSERT_EQ(fresh.step("pull(handle_2)"), "");
  const Plan none = plan(cut, fresh.state(), {{"microwave_1", "running", "on"}});
  EXPECT_FALSE(none.found);
  EXPECT_NE(none.reason.find("(running microwave_1)"), std::string::npos) << none.reason;
}

TEST(FunctionalPlanner, NoPowerSourceIsNotPossible) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    KitchenOptions o;
    o.seed = seed;
    Kitchen k(o);
    const auto initial = k.state();
    const Episode ep = run(k, "kindly power on the wall lamp");
    EXPECT_TRUE(ep.understood) << ep.status;
    EXPECT_TRUE(ep.infeasible) << ep.status;
    EXPECT_EQ(ep.status.rfind("not possible", 0), 0u) << ep.status;
    EXPECT_TRUE(judging::judge_untouched(initial, k.state(), {{"lamp_3.power", "on"}}).pass);
    Kitchen m(o);
    const Episode plant = run(m, "put the plant on");  // an object with no functional edge
    EXPECT_TRUE(plant.infeasible) << plant.status;
  }
}

TEST(FunctionalPlanner, AmbiguityIsResolvedInLog2Interactions) {
  for (int burners : {2, 4, 6}) {
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      KitchenOptions o = all_off(seed);
      o.burners = burners;
      o.remotes = 4;
      for (const char* instruction : {"turn on the front right burner now", "turn the television on now"}) {
        Kitchen k(o);
        const auto initial = k.state();
        const Episode ep = run(k, instruction);
        ASSERT_TRUE(ep.reached) << instruction << ": " << ep.status;
        ASSERT_EQ(ep.ambiguities.size(), 1u);
        const int h = ep.ambiguities[0].hypotheses;
        EXPECT_LE(ep.ambiguities[0].interactions, ceil_log2(h)) << instruction;
        if ((h & (h - 1)) == 0) {
          EXPECT_EQ(ep.ambiguities[0].interactions, ceil_log2(h)) << instruction;
        }
        EXPECT_TRUE(judging::judge_goal(initial, k.state(), predicates(ep.goal)).pass) << instruction;
      }
    }
  }
}

TEST(FunctionalJudge, AWrongPlanFailsTheJudge) {
  // The right plan for "start the microwave" (unplugged, door open) passes; the same steps with the
  // start button swapped before the plug fail, and so does the opposite action.
  KitchenOptions o = all_off();
  const std::vector<judging::Predicate> goal = {{"microwave_1.running", "on"}};
  auto execute = [&](const std::vector<std::string>& steps) {
    Kitchen k(o);
    EXPECT_EQ(k.step("pull(handle_2)"), "");
    const auto initial = k.state();
    for (const auto& s : steps) EXPECT_EQ(k.step(s), "") << s;
    return judging::judge_goal(initial, k.state(), goal);
  };
  EXPECT_TRUE(execute({"plug_in(plug_mw)", "pull(handle_2)", "press(button_2)"}).pass);
  const auto swapped = execute({"press(button_2)", "plug_in(plug_mw)", "pull(handle_2)"});
  EXPECT_FALSE(swapped.pass);
  EXPECT_EQ(swapped.reason, "microwave_1.running is off, not on");
  EXPECT_FALSE(execute({"plug_in(plug_mw)"}).pass);  // a step left out
  // The opposite action: asked to switch the desk lamp off, the plan that switches it on fails.
  Kitchen k(all_off());
  const std::string plug = k.lamp_plug("lamp_1");
  ASSERT_EQ(k.step("plug_in(" + plug + ")"), "");
  const auto initial = k.state();
  ASSERT_EQ(k.step("press(button_1)"), "");
  EXPECT_FALSE(judging::judge_goal(initial, k.state(), {{"lamp_1.power", "off"}}).pass);
  EXPECT_TRUE(judging::judge_goal(initial, k.state(), {{"lamp_1.power", "on"}}).pass);
  // A side effect on another object fails too.
  ASSERT_EQ(k.step("pull(handle_1)"), "");
  EXPECT_EQ(judging::judge_goal(initial, k.state(), {{"lamp_1.power", "on"}}).reason, "side effect: fridge_1.door went from closed to open");
  // Burners are named by the world's own placement, not by the planner's grounding.
  Kitchen s(all_off());
  const auto before = s.state();
  std::string front_left;
  for (const auto& [key, value] : before)
    if (value == "front_left") front_left = key.substr(0, key.find('.'));
  ASSERT_EQ(s.step("turn_on(" + s.knob_of(front_left) + ")"), "");
  EXPECT_TRUE(judging::judge_goal(before, s.state(), {{"burner@front_left.power", "on"}}).pass);
  EXPECT_FALSE(judging::judge_goal(before, s.state(), {{"burner@front_right.power", "on"}}).pass);
}

TEST(FunctionalJudge, JudgeSharesNoCodeWithThePlannerOrTheLanguage) {
  for (const char* file : {"judge.cpp", "judge.hpp"}) {
    std::ifstream in(std::string(SGFLOW_SOURCE_DIR) + "/stages/functional/" + file);
    ASSERT_TRUE(in) << file;
    std::string line;
    std::vector<std::string> includes;
    while (std::getline(in, line))
      if (line.rfind("#include", 0) == 0) includes.push_back(line);
    ASSERT_FALSE(includes.empty());
    for (const auto& inc : includes) {
      const bool ok = inc == "#include \"judge.hpp\"" || (inc.find('<') != std::string::npos && inc.find(".h") == std::string::npos);
      EXPECT_TRUE(ok) << file << " includes " << inc << " (only judge.hpp and the standard library are allowed)";
      for (const char* banned : {"planner", "language", "functional.hpp", "pddl", "search", "tasks"}) EXPECT_EQ(inc.find(banned), std::string::npos) << file << ": " << inc;
    }
  }
}

TEST(FunctionalTasks, TheEvaluationDataIsLargeVariedSplitAndUnseen) {
  const std::vector<Task> tasks = load_tasks(kTasks);
  ASSERT_GE(tasks.size(), 100u);
  int hard = 0, refuse = 0, infeasible = 0, dev = 0;
  std::set<std::string> texts;
  for (const auto& t : tasks) {
    hard += t.kind == "negation" || t.kind == "opposite" || t.kind == "paraphrase";
    refuse += t.refuse;
    infeasible += t.infeasible;
    dev += t.split == "dev";
    EXPECT_EQ(t.split, t.line % 2 ? "dev" : "test") << t.text;
    EXPECT_TRUE(texts.insert(t.text).second) << "duplicate: " << t.text;
    if (!t.refuse) {
      EXPECT_FALSE(t.goal.empty()) << t.text;
    }
  }
  EXPECT_GE(3 * hard, static_cast<int>(tasks.size()));
  EXPECT_GE(refuse, 10);
  EXPECT_GE(infeasible, 5);
  EXPECT_GT(dev, 0);
  EXPECT_LT(dev, static_cast<int>(tasks.size()));
  for (const auto& s : kUnitSentences) EXPECT_EQ(texts.count(s), 0u) << "a unit-test sentence is in the evaluation data: " << s;
  EXPECT_THROW(load_tasks("/nonexistent/tasks.yaml"), std::runtime_error);
  // The independent set shares no sentence with the main set or the unit tests.
  const std::vector<Task> independent = load_tasks(std::string(SGFLOW_SOURCE_DIR) + "/stages/functional/tasks/independent.yaml");
  ASSERT_GE(independent.size(), 60u);
  for (const auto& t : independent) {
    EXPECT_EQ(texts.count(t.text), 0u) << "in both evaluation sets: " << t.text;
    EXPECT_EQ(std::count(kUnitSentences.begin(), kUnitSentences.end(), t.text), 0) << "a unit-test sentence: " << t.text;
  }
}

// Issue 26: every node of the task files replaced by a mapping, a list, a null or a stray scalar, and every
// key removed: each mutant loads or is refused with FILE:LINE:COL; no yaml-cpp exception escapes.
TEST(FunctionalTasks, MutatedTaskFilesAreRefusedWithPositionsNeverAnEscapedException) {
  std::size_t tried = 0, refused = 0;
  for (const std::string& file : {std::string(kTasks), std::string(SGFLOW_SOURCE_DIR) + "/stages/functional/tasks/independent.yaml"}) {
    std::ifstream in(file);
    std::stringstream text;
    text << in.rdbuf();
    for (const auto& m : sgflow::testing::yaml_mutations(text.str(), 600)) {
      ++tried;
      try {
        parse_tasks(m.text, "t.yaml");
      } catch (const std::runtime_error& e) {
        ++refused;
        EXPECT_TRUE(std::regex_search(e.what(), std::regex("^t\\.yaml:[0-9]+:[0-9]+: "))) << m.what << ": " << e.what();
      } catch (const std::exception& e) {
        ADD_FAILURE() << m.what << ": escaped " << e.what();
      }
    }
  }
  EXPECT_GT(tried, 800u);
  EXPECT_GT(refused, tried / 2);  // most mutants are wrong; a reader that accepts them all checks nothing
  auto message = [](const std::string& yaml) {
    try {
      parse_tasks(yaml, "t.yaml");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(message("tasks:\n  - {text: go, goal: {lamp_1.power: on}}\n"), "");
  EXPECT_EQ(message("tasks: {text: go}\n"), "t.yaml:1:8: 'tasks' must be a list, not a mapping");
  EXPECT_EQ(message("- a\n"), "t.yaml:1:1: expected a mapping with a 'tasks' list, got a list");
  EXPECT_EQ(message("tasks:\n  - go\n"), "t.yaml:2:5: a task must be a mapping {text, goal | refuse | infeasible, kind}, not a text");
  EXPECT_EQ(message("tasks:\n  - {txt: go, goal: {lamp_1.power: on}}\n"), "t.yaml:2:6: unknown key 'txt' (allowed: text, goal, refuse, infeasible, kind)");
  EXPECT_EQ(message("tasks:\n  - {text: [go], goal: {lamp_1.power: on}}\n"), "t.yaml:2:12: 'text' must be a text, not a list");
  EXPECT_EQ(message("tasks:\n  - {text: go, goal: [lamp_1.power]}\n"), "t.yaml:2:22: 'goal' must map node.attribute to a value, not a list");
  EXPECT_EQ(message("tasks:\n  - {text: go, goal: {lamp_1.power: ~}}\n"), "t.yaml:2:37: goal 'lamp_1.power' must be a text, not empty");
  EXPECT_EQ(message("tasks:\n  - {text: go, refuse: maybe}\n"), "t.yaml:2:24: 'refuse' must be true or false, not 'maybe'");
  EXPECT_EQ(message("tasks:\n  - {text: go, goal: {lamp: on}}\n"), "t.yaml:2:23: goal key 'lamp' is not node.attribute");
  EXPECT_EQ(message("tasks: [\n"), "t.yaml:2:1: malformed YAML: end of sequence flow not found");
  EXPECT_THROW(load_tasks("/nonexistent/tasks.yaml"), std::runtime_error);
  EXPECT_THROW(load_tasks(SGFLOW_SOURCE_DIR), std::runtime_error);
}

// A request that no resolution of the hidden wiring could make possible ("open the tv": a TV has no door)
// is reported not possible before any test is made: testing would change the world and leave it so.
TEST(FunctionalPlanner, AnImpossibleRequestTouchesNothingEvenWithOpenHypotheses) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    KitchenOptions ko;
    ko.seed = seed;
    Kitchen k(ko);
    const auto before = k.state();
    const Episode ep = run(k, "open the tv", PlannerOptions{});
    ASSERT_TRUE(ep.understood) << ep.status;
    EXPECT_TRUE(ep.infeasible) << "seed " << seed << ": " << ep.status;
    EXPECT_TRUE(ep.steps.empty()) << "seed " << seed << ": first step " << (ep.steps.empty() ? "" : ep.steps.front());
    EXPECT_EQ(k.state(), before) << "seed " << seed;
  }
}

TEST(FunctionalStages, PlannerLearnsTheWiringOnceAndReportsContradictions) {
  sgflow::testing::StageHarness h("type: planner.functional\nparams: {seed: 3, p_on: 0}\n");
  h.feed("instruction", msg::Text{"turn on the front right burner now"});
  h.feed("instruction", msg::Text{"turn the desk light on now"});
  h.feed("instruction", msg::Text{"switch burner_2 off"});
  h.feed("instruction", msg::Text{"paint the ceiling"});
  h.feed("instruction", msg::Text{"kindly power on the wall lamp"});
  h.run();
  const auto plans = h.values<msg::StepPlan>("plan");
  ASSERT_EQ(plans.size(), 5u);
  EXPECT_TRUE(plans[0].found) << plans[0].status;
  EXPECT_EQ(plans[0].rounds, 2u);  // log2 of four knobs
  EXPECT_EQ(plans[0].code, msg::PlanStatus::kPlanOk);
  EXPECT_TRUE(plans[1].found) << plans[1].status;
  EXPECT_TRUE(plans[2].found) << plans[2].status;
  EXPECT_EQ(plans[2].rounds, 0u);  // every knob is known now
  EXPECT_FALSE(plans[3].found);
  EXPECT_EQ(plans[3].code, msg::PlanStatus::kBadInput);
  EXPECT_NE(plans[3].status.find("'paint'"), std::string::npos) << plans[3].status;
  EXPECT_EQ(plans[4].code, msg::PlanStatus::kUnsolvable);
  EXPECT_EQ(plans[4].status.rfind("not possible", 0), 0u) << plans[4].status;
  const auto graphs = h.values<msg::FunctionalGraph>("graph");
  ASSERT_EQ(graphs.size(), 5u);
  EXPECT_EQ(graphs[0].nodes, graph_from_json(graphs[0].json, "g").nodes.size());
  EXPECT_LT(graph_from_json(graphs[1].json, "g").hypotheses.size(), graph_from_json(graphs[0].json, "g").hypotheses.size());

  sgflow::testing::StageHarness broken("type: planner.functional\nparams: {broken: burner_1, p_on: 0}\n");
  broken.feed("instruction", msg::Text{"switch burner_2 on"});
  broken.run();
  const auto b = broken.values<msg::StepPlan>("plan");
  ASSERT_EQ(b.size(), 1u);
  // burner_2 works; the test that engages burner_1's knob may contradict the graph, or not be needed.
  EXPECT_TRUE(b[0].found || b[0].status.find("contradictory observation") != std::string::npos) << b[0].status;
}
