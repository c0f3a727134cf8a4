// Conformance of every planner backend, each through the stage harness on the same three small problems
// rendered in its own world: a fruit into a container (solvable), the same with an object the world does
// not have (a "unicorn"), and an instruction that is not a task. Each backend must plan the first (a plan
// its world's simulator or validator accepts, the same plan when asked twice), refuse the second naming
// the unknown object, refuse the third with a reason, and never fail the run. The LLM backends get their
// replies from a loopback server.
#include "atomic.hpp"
#include "building.hpp"
#include "functional.hpp"
#include "testing/canned_llm_server.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <functional>

using namespace sgflow;

namespace {

struct Outcome {
  bool found = false;
  msg::PlanStatus code = msg::PlanStatus::kBadInput;  // the typed status on the wire
  std::string status;
  std::vector<std::string> steps;
  bool accepted = false;  // the world's simulator or validator accepts the plan
};

// The one StepPlan a harness run gave, as an Outcome (accepted is the caller's to decide).
Outcome outcome_of(const std::vector<msg::StepPlan>& plans) {
  Outcome o;
  if (plans.size() != 1) return o;
  o.found = plans[0].found;
  o.code = plans[0].code;
  o.status = plans[0].status;
  o.steps = plans[0].steps;
  return o;
}

struct Backend {
  std::string name;
  std::vector<std::string> problems;  // solvable, unknown object, not a task
  std::function<Outcome(const std::string& instruction, int problem)> run;
};

const std::string kHouse = std::string(SGFLOW_SOURCE_DIR) + "/examples/buildings/house.json";

msg::UnifiedSceneGraph tabletop_graph() {
  msg::UnifiedSceneGraph g;
  const std::vector<std::tuple<std::string, std::string, double>> nodes = {{"apple_1", "apple", 0.1}, {"bowl_1", "bowl", -0.2}, {"kiwi_1", "kiwi", 0.3}};
  for (const auto& [name, cls, x] : nodes) {
    msg::SceneNode n;
    n.name = name;
    n.class_name = cls;
    n.position = {x, 0.5, 0.05};
    g.nodes.push_back(n);
    g.edges.push_back({name, "on", "table", 1.0});
  }
  return g;
}

Outcome tabletop(const std::string& type, const std::string& params, const std::string& instruction) {
  sgflow::testing::StageHarness h("type: " + type + "\nsync: any\nparams: {" + params + "}\n");
  h.feed("instruction", msg::Text{instruction});
  h.feed("graph", tabletop_graph());
  EXPECT_EQ(h.run().outcome, RunResult::Outcome::kCompleted) << h.result().error;
  const auto plans = h.values<msg::TaskPlan>("plan");
  Outcome o;
  if (plans.size() != 1) return o;
  o.found = plans[0].feasible;
  o.code = plans[0].code;
  o.status = plans[0].status;
  for (const auto& s : plans[0].subtasks) {
    std::string t = s.action + "(";
    for (std::size_t k = 0; k < s.arguments.size(); ++k) t += (k ? ", " : "") + s.arguments[k];
    o.steps.push_back(t + ")");
  }
  // The validator of the tabletop loop: R* must hold the instruction's relation.
  for (const auto& g : plans[0].goal) o.accepted = o.accepted || (g.subject == "apple_1" && g.relation == "in" && g.object == "bowl_1");
  return o;
}

Outcome building_plan(const std::string& params, const std::string& instruction) {
  const building::Building b = building::load(kHouse);
  sgflow::testing::StageHarness h("type: planner.building\nsync: any\nparams: {" + params + "}\n");
  h.feed("graph", building::graph_message(b));
  h.feed("instruction", msg::Text{instruction});
  EXPECT_EQ(h.run().outcome, RunResult::Outcome::kCompleted) << h.result().error;
  const auto plans = h.values<msg::StepPlan>("plan");
  Outcome o = outcome_of(plans);
  if (plans.size() != 1) return o;
  // The scene-graph simulator and the goal validator, through building.execute.
  sgflow::testing::StageHarness ex("type: building.execute\nsync: any\n");
  ex.feed("graph", building::graph_message(b));
  ex.feed("plan", plans[0]);
  ex.run();
  const auto out = ex.values<msg::StepOutcome>("outcome");
  o.accepted = out.size() == 1 && out[0].valid;
  return o;
}

atomic::Scene atomic_scene() {
  atomic::Scene s;
  for (const auto& [id, x] : std::vector<std::pair<std::string, double>>{{"plate", -0.3}, {"bowl", -0.1}, {"cup", 0.1}, {"orange", 0.3}, {"sponge", 0.4}}) {
    atomic::Thing t;
    t.id = id;
    t.x = x;
    t.container = id == "bowl" || id == "cup";
    t.color = "orange";
    s.things.push_back(t);
    s.support[id] = "table";
  }
  return s;
}

Outcome atomic_plan(const std::string& instruction) {
  const atomic::Scene scene = atomic_scene();
  sgflow::testing::StageHarness h("type: planner.atomic\nsync: any\n");
  h.feed("network", atomic::network_message(atomic::network_of(scene)));
  h.feed("instruction", msg::Text{instruction});
  EXPECT_EQ(h.run().outcome, RunResult::Outcome::kCompleted) << h.result().error;
  Outcome o = outcome_of(h.values<msg::StepPlan>("plan"));
  std::vector<atomic::Action> actions;
  for (const auto& step : o.steps) {
    const auto open = step.find('(');
    actions.push_back({step.substr(0, open), step.substr(open + 1, step.size() - open - 2)});
  }
  o.accepted = o.found && atomic::reaches_goal(scene, instruction, actions);
  return o;
}

Outcome functional_plan(const std::string& instruction) {
  sgflow::testing::StageHarness h("type: planner.functional\nparams: {seed: 2}\n");
  h.feed("instruction", msg::Text{instruction});
  EXPECT_EQ(h.run().outcome, RunResult::Outcome::kCompleted) << h.result().error;
  Outcome o = outcome_of(h.values<msg::StepPlan>("plan"));
  o.accepted = o.found;  // found = the kitchen's state reached the goal, nothing else left changed
  return o;
}

std::vector<Backend> backends() {
  std::vector<Backend> b;
  const std::vector<std::string> tabletop_problems = {"put the apple in the bowl", "put the unicorn in the bowl", "sing a song"};
  b.push_back({"planner.symbolic (paper 000)", tabletop_problems, [](const std::string& i, int) {
                 return tabletop("planner.symbolic", "domain: " + std::string(SGFLOW_SOURCE_DIR) + "/examples/domains/tabletop.pddl", i);
               }});
  b.push_back({"planner.llm (paper 000)", tabletop_problems, [](const std::string& i, int problem) {
                 // The endpoint answers the solvable problem correctly; for the others it names an object
                 // the scene does not have, or says nothing usable, and the backend must refuse the reply.
                 const std::string good = "robot.pick_and_place(\"apple_1\", \"bowl_1\")\nexpect: object.in(\"apple_1\", \"bowl_1\")\ngoal: object.in(\"apple_1\", \"bowl_1\")\n";
                 const std::string unknown = "robot.pick_and_place(\"unicorn_1\", \"bowl_1\")\nexpect: object.in(\"unicorn_1\", \"bowl_1\")\ngoal: object.in(\"unicorn_1\", \"bowl_1\")\n";
                 const std::string& reply = problem == 0 ? good : problem == 1 ? unknown : std::string("La la la.");
                 sgflow::testing::CannedServer server({{200, reply, "", 0}, {200, reply, "", 0}, {200, reply, "", 0}});
                 return tabletop("planner.llm", "url: \"" + server.url() + "\"", i);
               }});
  const std::vector<std::string> building_problems = {"Please put apple_25 in microwave_17 in kitchen_11.", "Please put unicorn_1 in microwave_17 in kitchen_11.",
                                                      "Sing a song."};
  b.push_back({"planner.building symbolic (paper 001)", building_problems, [](const std::string& i, int) { return building_plan("pruned: true", i); }});
  b.push_back({"planner.building llm (paper 001)", building_problems, [](const std::string& i, int problem) {
                 const std::string good =
                     "[\"goto(corridor_6)\", \"goto(staircase_14)\", \"goto(corridor_7)\", \"goto(dining_room_9)\", \"goto(kitchen_11)\", \"access(fridge_16)\", "
                     "\"open(fridge_16)\", \"pickup(apple_25)\", \"access(microwave_17)\", \"open(microwave_17)\", \"release(apple_25)\"]";
                 sgflow::testing::CannedServer server({{200, problem == 0 ? good : "I cannot sing.", "", 0}});
                 return building_plan("backend: llm, url: \"" + server.url() + "\"", i);
               }});
  b.push_back({"planner.atomic (paper 003)", {"put orange into bowl", "put unicorn into bowl", "sing a song"}, [](const std::string& i, int) { return atomic_plan(i); }});
  b.push_back({"planner.functional (paper 002)", {"please switch the desk lamp on", "switch the unicorn on", "sing me a song"}, [](const std::string& i, int) { return functional_plan(i); }});
  return b;
}

}  // namespace

TEST(PlannerConformance, EveryBackendPlansRefusesAndExplainsTheSameProblems) {
  for (const Backend& b : backends()) {
    SCOPED_TRACE(b.name);
    const Outcome solvable = b.run(b.problems[0], 0);
    EXPECT_TRUE(solvable.found) << solvable.status;
    EXPECT_EQ(solvable.code, msg::PlanStatus::kPlanOk);
    EXPECT_FALSE(solvable.steps.empty());
    EXPECT_TRUE(solvable.accepted) << "the world rejects the plan";
    const Outcome again = b.run(b.problems[0], 0);
    EXPECT_EQ(again.steps, solvable.steps) << "the same problem gives the same plan";
    const Outcome unknown = b.run(b.problems[1], 1);
    EXPECT_FALSE(unknown.found);
    EXPECT_NE(unknown.code, msg::PlanStatus::kPlanOk);
    EXPECT_NE(unknown.code, msg::PlanStatus::kAlreadySatisfied);
    EXPECT_NE(unknown.status.find("unicorn"), std::string::npos) << "the refusal names the unknown object: " << unknown.status;
    const Outcome nonsense = b.run(b.problems[2], 2);
    EXPECT_FALSE(nonsense.found);
    EXPECT_NE(nonsense.code, msg::PlanStatus::kPlanOk);
    EXPECT_FALSE(nonsense.status.empty());
  }
}
