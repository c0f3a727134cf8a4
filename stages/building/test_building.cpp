// Building scene graphs (paper 001): the JSON form, the simulator's rules, instructions and goals, the
// symbolic and LLM backends (the LLM against a loopback server), pruning, Taskography import, bad input,
// and the stages through the harness.
#include "building.hpp"
#include "judge.hpp"
#include "language.hpp"
#include "tasks.hpp"
#include "testing/canned_llm_server.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <unistd.h>

using namespace sgflow;
using namespace sgflow::building;

namespace {

const std::string kHouse = std::string(SGFLOW_SOURCE_DIR) + "/examples/buildings/house.json";
std::string shared_data(const std::string& rel) { return std::string(SGFLOW_SOURCE_DIR) + "/../shared/data/" + rel; }

std::vector<Step> steps(const std::vector<std::string>& texts) {
  std::vector<Step> out;
  for (const auto& t : texts) {
    std::string error;
    auto s = parse_step(t, error);
    EXPECT_TRUE(s) << error;
    if (s) out.push_back(*s);
  }
  return out;
}

// Executes a plan on b and checks the instruction's goals: "" when valid.
std::string validate(const Building& b, const std::string& instruction, const std::vector<Step>& plan) {
  std::string error;
  const auto goals = parse_instruction(b, instruction, error);
  if (!error.empty()) return "instruction: " + error;
  const Execution ex = execute(b, plan);
  return ex.executable ? check_goals(ex.final, goals) : ex.reason;
}

}  // namespace

TEST(Building, TheJsonFormRoundTrips) {
  const Building b = load(kHouse);
  EXPECT_EQ(b.rooms.size(), 11u);
  EXPECT_EQ(b.assets.size(), 12u);
  EXPECT_EQ(b.items.size(), 8u);
  EXPECT_EQ(b.asset("fridge_16")->affordance, Affordance::kOpenable);
  EXPECT_TRUE(b.adjacent("corridor_7", "staircase_14"));
  EXPECT_FALSE(b.adjacent("corridor_7", "kitchen_11"));
  const Building again = from_json(to_json(b, true), "again");
  EXPECT_EQ(to_json(again), to_json(b));
  EXPECT_EQ(node_class("teddy_bear_32"), "teddy_bear");
  EXPECT_EQ(node_class("kitchen"), "kitchen");
}

TEST(Building, InconsistentGraphsAreErrorsNamingTheNode) {
  const std::string base = to_json(load(kHouse));
  auto error_of = [](const std::string& text) {
    try {
      from_json(text, "g.json");
    } catch (const BuildingError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto swap = [](std::string t, const std::string& from, const std::string& to) { return t.replace(t.find(from), from.size(), to); };
  std::string t = swap(base, "\"at\":\"fridge_16\"", "\"at\":\"fridge_99\"");
  EXPECT_EQ(error_of(t), "g.json: object 'apple_25' is at 'fridge_99', which is neither an asset nor a room");
  t = swap(base, "\"corridor_6\"]", "\"attic_1\"]");
  EXPECT_EQ(error_of(t), "g.json: room_connections names 'attic_1', which is not a room");
  EXPECT_NE(error_of("{\"rooms\": [}").find("g.json: not JSON"), std::string::npos);
  EXPECT_EQ(error_of("{\"rooms\": [], \"room_connections\": []}"), "g.json: no 'agent'");
  // Found by fuzz_scene_json: a number too large for a double is nlohmann's out_of_range, not a
  // parse_error, and escaped the importer (as it did parse_llm_plan).
  EXPECT_NE(error_of("{\"floors\": 1e400}").find("g.json: not JSON"), std::string::npos);
  // Found by fuzz_scene_json in CI: a "name" that is not a string was nlohmann's type_error.
  EXPECT_EQ(error_of("{\"name\": [1], \"rooms\": []}"), "g.json: the scene graph.name must be a string");
  std::string why;
  EXPECT_FALSE(parse_llm_plan("Here is the plan: [1e400]", why).has_value());
  EXPECT_NE(why.find("not JSON"), std::string::npos) << why;
  EXPECT_THROW(load("/nonexistent/b.json"), BuildingError);
}

TEST(Building, TheSimulatorAppliesTheRulesOfSection4) {
  const Building b = load(kHouse);
  // Rooms must be adjacent.
  Execution ex = execute(b, steps({"goto(corridor_6)", "goto(corridor_7)"}));
  EXPECT_FALSE(ex.executable);
  EXPECT_EQ(ex.failed_step, 2);
  EXPECT_EQ(ex.reason, "step 2 goto(corridor_7): corridor_6 and corridor_7 are not adjacent! Follow room transition rules.");
  const std::vector<std::string> to_kitchen = {"goto(corridor_6)", "goto(staircase_14)", "goto(corridor_7)", "goto(dining_room_9)", "goto(kitchen_11)"};
  // An object in a closed fridge is out of reach until it is opened.
  auto plan = to_kitchen;
  plan.insert(plan.end(), {"access(fridge_16)", "pickup(apple_25)"});
  ex = execute(b, steps(plan));
  EXPECT_EQ(ex.reason, "step 7 pickup(apple_25): apple_25 is inside fridge_16, which is closed; open(fridge_16) first");
  plan = to_kitchen;
  plan.insert(plan.end(), {"pickup(bowl_27)"});
  EXPECT_EQ(execute(b, steps(plan)).reason, "step 6 pickup(bowl_27): bowl_27 is at table_2, which the agent has not accessed; access(table_2) first");
  plan = to_kitchen;
  plan.insert(plan.end(), {"access(fridge_16)", "open(fridge_16)", "pickup(apple_25)", "access(table_2)", "release(apple_25)", "access(sink_18)", "turn_on(sink_18)"});
  ex = execute(b, steps(plan));
  ASSERT_TRUE(ex.executable) << ex.reason;
  EXPECT_EQ(ex.final.item("apple_25")->at, "table_2");
  EXPECT_TRUE(ex.final.asset("sink_18")->on);
  EXPECT_TRUE(ex.final.asset("fridge_16")->open);
  // One object at a time; release needs an accessed asset; only switchable assets switch.
  plan = to_kitchen;
  plan.insert(plan.end(), {"access(table_2)", "pickup(bowl_27)", "access(fridge_16)", "open(fridge_16)", "pickup(apple_25)"});
  EXPECT_EQ(execute(b, steps(plan)).reason, "step 10 pickup(apple_25): the agent already holds bowl_27");
  EXPECT_EQ(execute(b, steps({"goto(corridor_6)", "access(table_2)"})).reason, "step 2 access(table_2): table_2 is in kitchen_11, not in the agent's room corridor_6");
  plan = to_kitchen;
  plan.insert(plan.end(), {"access(table_2)", "turn_on(table_2)"});
  EXPECT_EQ(execute(b, steps(plan)).reason, "step 7 turn_on(table_2): table_2 cannot be switched (it is passive)");
  // Unknown nodes.
  EXPECT_EQ(execute(b, steps({"goto(attic_1)"})).reason, "step 1 goto(attic_1): attic_1 is not a node of the scene graph");
  EXPECT_EQ(execute(b, steps({"pickup(tv_99)"})).reason, "step 1 pickup(tv_99): tv_99 is not a node of the scene graph");
  std::string error;
  EXPECT_FALSE(parse_step("fly(kitchen_11)", error));
  EXPECT_NE(error.find("unknown action 'fly'"), std::string::npos);
}

TEST(Building, InstructionsGiveConcreteOpenAndSwitchGoals) {
  const Building b = load(kHouse);
  std::string error;
  auto g = parse_instruction(b, "Please go to bedroom_5, pick up tv_39, and place it on couch_28 in living_room_12.", error);
  // "pick up tv_39" names no asset: the clause grammar wants the object and its place in one clause.
  EXPECT_FALSE(error.empty());
  g = parse_instruction(b, "Please move tv_39 to couch_28 in living_room_12, and a book to table_2 in kitchen_11, and then turn on sink_18.", error);
  ASSERT_TRUE(error.empty()) << error;
  ASSERT_EQ(g.size(), 3u);
  EXPECT_EQ(g[0].item, "tv_39");
  EXPECT_EQ(g[0].asset, "couch_28");
  EXPECT_EQ(g[1].item_class, "book");
  EXPECT_EQ(g[1].asset, "table_2");
  EXPECT_EQ(g[2].asset, "sink_18");
  EXPECT_TRUE(*g[2].switch_to);
  g = parse_instruction(b, "Put a teddy bear and cup_29 in fridge_16.", error);
  ASSERT_EQ(g.size(), 2u) << error;
  EXPECT_EQ(g[0].item, "cup_29");
  EXPECT_EQ(g[1].item_class, "teddy_bear");
  // Bad input: rooms and nodes that do not exist, a room that does not hold the asset, unknown classes.
  parse_instruction(b, "Please bring a book to couch_28 in living_room_99.", error);
  EXPECT_EQ(error, "'living_room_99' is not a node of the scene graph (no room, asset or object has this id)");
  parse_instruction(b, "Please bring a book to couch_28 in kitchen_11.", error);
  EXPECT_EQ(error, "couch_28 is in living_room_12, not in kitchen_11");
  parse_instruction(b, "Please bring a unicorn to couch_28.", error);
  EXPECT_EQ(error, "no object of class 'unicorn' in the scene graph");
  parse_instruction(b, "Please bring a book to the kitchen_11.", error);
  EXPECT_EQ(error, "'please bring a book to the kitchen_11.' names the room kitchen_11 but no asset in it to put things at");
  parse_instruction(b, "Please turn on table_2.", error);
  EXPECT_EQ(error, "table_2 cannot be switched (it is passive)");
}

TEST(Building, TheValidatorChecksConcreteAndOpenGoalsWithDistinctObjects) {
  Building b = load(kHouse);
  std::string error;
  const auto two_books = parse_instruction(b, "Put a book and a book on bed_4.", error);
  ASSERT_EQ(two_books.size(), 2u);
  EXPECT_EQ(check_goals(b, two_books), "not enough objects of the asked classes are at their places, replan!");
  b.item("book_30")->at = "bed_4";
  EXPECT_EQ(check_goals(b, two_books), "");
  const auto g = parse_instruction(b, "Please move bowl_27 to chair_20.", error);
  EXPECT_EQ(check_goals(b, g), "bowl_27 is not at chair_20, replan!");
  const auto open = parse_instruction(b, "Please bring a cup to couch_28.", error);
  EXPECT_EQ(check_goals(b, open), "no cup is at couch_28, replan!");
}

TEST(Building, TheSymbolicBackendPlansThePapersExampleAndRespectsAffordances) {
  const Building b = load(kHouse);
  const std::string task = "Please move tv_39 to couch_28 in living_room_12, and apple_25 to table_2 in kitchen_11.";
  PlanOptions o;
  const PlanResult r = plan(b, task, o);
  ASSERT_TRUE(r.found) << r.status;
  EXPECT_EQ(validate(b, task, r.steps), "");
  bool opened = false;
  for (const auto& s : r.steps) opened = opened || step_text(s) == "open(fridge_16)";
  EXPECT_TRUE(opened) << "the apple is in the closed fridge";
  // Pruned: the same validity over fewer nodes.
  o.pruned = true;
  const PlanResult p = plan(b, task, o);
  ASSERT_TRUE(p.found) << p.status;
  EXPECT_EQ(validate(b, task, p.steps), "");
  EXPECT_LT(p.planned_nodes, p.graph_nodes);
  EXPECT_EQ(p.steps.size(), r.steps.size());
}

TEST(Building, PruningKeepsRoomsAndTheRelevantRoomsContents) {
  const Building b = load(kHouse);
  const Pruned p = prune(b, "Please bring a book to table_2 in kitchen_11.");
  EXPECT_EQ(p.building.rooms.size(), b.rooms.size());
  EXPECT_EQ(p.building.connections.size(), b.connections.size());
  // The agent's room, the kitchen, and the two rooms with books.
  EXPECT_EQ(p.relevant_rooms, (std::vector<std::string>{"bedroom_5", "empty_room_10", "kitchen_11", "living_room_12"}));
  EXPECT_EQ(p.building.asset("couch_28") != nullptr, true);
  EXPECT_EQ(p.building.asset("sink_22"), nullptr);
  EXPECT_LT(p.chars_after, p.chars_before);
  EXPECT_EQ(p.nodes_before, b.node_count());
}

TEST(Building, GeneratedTasksParseBackAndAreSolvedOnFullAndPrunedGraphs) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    GenerateOptions g;
    g.seed = seed;
    const Building b = generate(g);
    EXPECT_NO_THROW(b.check("generated"));
    TaskOptions t;
    t.seed = seed;
    t.count = 8;
    const auto tasks = generate_tasks(b, t);
    ASSERT_EQ(tasks.size(), 8u);
    for (const auto& task : tasks) {
      std::string error;
      const auto goals = parse_instruction(b, task.instruction, error);
      ASSERT_TRUE(error.empty()) << task.instruction << ": " << error;
      ASSERT_EQ(goals.size(), task.goals.size()) << task.instruction;
      for (std::size_t k = 0; k < goals.size(); ++k) {
        EXPECT_EQ(goals[k].item, task.goals[k].item) << task.instruction;
        EXPECT_EQ(goals[k].item_class, task.goals[k].item_class) << task.instruction;
        EXPECT_EQ(goals[k].asset, task.goals[k].asset) << task.instruction;
      }
      EXPECT_FALSE(check_goals(b, goals).empty()) << "a generated task must not hold already: " << task.instruction;
      for (bool pruned : {false, true}) {
        PlanOptions o;
        o.pruned = pruned;
        const PlanResult r = plan(b, task.instruction, o);
        ASSERT_TRUE(r.found) << task.instruction << ": " << r.status;
        EXPECT_EQ(validate(b, task.instruction, r.steps), "") << task.instruction;
      }
    }
  }
}

TEST(Building, ADisconnectedBuildingIsAStatusNotACrash) {
  Building b = load(kHouse);
  b.connections.erase(std::remove(b.connections.begin(), b.connections.end(), std::pair<std::string, std::string>{"staircase_14", "corridor_7"}), b.connections.end());
  b.connections.erase(std::remove(b.connections.begin(), b.connections.end(), std::pair<std::string, std::string>{"staircase_15", "corridor_8"}), b.connections.end());
  const PlanResult r = plan(b, "Please move bowl_27 to bed_4.", {});
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.status, "no plan: kitchen_11 (where bowl_27 is) cannot be reached from empty_room_10: the building is disconnected (3 of 11 rooms are reachable)");
  const PlanResult u = plan(b, "Please move bowl_27 to bed_4 in attic_3.", {});
  EXPECT_EQ(u.status, "cannot read the instruction: 'attic_3' is not a node of the scene graph (no room, asset or object has this id)");
}

TEST(Building, TheLlmBackendParsesRepliesAndReplansFromTheSimulatorsFeedback) {
  const Building b = load(kHouse);
  const std::string task = "Please move bowl_27 to chair_20 in dining_room_9.";
  const std::string bad = R"x(["goto(corridor_6)", "goto(corridor_7)"])x";
  const std::string good =
      "```json\n[\"goto(corridor_6)\", \"goto(staircase_14)\", \"goto(corridor_7)\", \"goto(dining_room_9)\", \"goto(kitchen_11)\", "
      "\"access(table_2)\", \"pickup(bowl_27)\", \"goto(dining_room_9)\", \"access(chair_20)\", \"release(bowl_27)\"]\n```";
  {
    sgflow::testing::CannedServer server({{200, bad, "", 0}, {200, good, "", 0}});
    PlanOptions o;
    o.backend = Backend::kLlm;
    o.iterative = true;
    o.llm.url = server.url();
    const PlanResult r = plan(b, task, o);
    ASSERT_TRUE(r.found) << r.status;
    EXPECT_EQ(r.rounds, 2);
    EXPECT_EQ(validate(b, task, r.steps), "");
    const auto req = server.requests();
    ASSERT_EQ(req.size(), 2u);
    EXPECT_NE(req[0].find("The room adjacencies to strictly follow"), std::string::npos);
    EXPECT_NE(req[0].find("corridor_7: staircase_14 dining_room_9 living_room_12 staircase_15"), std::string::npos);
    EXPECT_NE(req[1].find("step 2 goto(corridor_7): corridor_6 and corridor_7 are not adjacent! Follow room transition rules."), std::string::npos);
  }
  {
    // Single-shot keeps the first reply, however wrong; an unparseable reply is not parseable.
    sgflow::testing::CannedServer server({{200, bad, "", 0}, {200, "I would go to the kitchen first.", "", 0}});
    PlanOptions o;
    o.backend = Backend::kLlm;
    o.llm.url = server.url();
    const PlanResult r = plan(b, task, o);
    EXPECT_TRUE(r.found);
    EXPECT_EQ(r.rounds, 1);
    EXPECT_FALSE(execute(b, r.steps).executable);
    const PlanResult u = plan(b, task, o);
    EXPECT_FALSE(u.found);
    EXPECT_FALSE(u.parseable);
    EXPECT_EQ(u.status, "unparseable reply: the reply holds no JSON list");
  }
  {
    // A reply slower than the time limit is a timeout.
    sgflow::testing::CannedServer server({{200, good, "", 1500}});
    PlanOptions o;
    o.backend = Backend::kLlm;
    o.time_limit_s = 0.3;
    o.llm.url = server.url();
    const PlanResult r = plan(b, task, o);
    EXPECT_FALSE(r.found);
    EXPECT_TRUE(r.timeout) << r.status;
  }
}

TEST(Building, TaskographyProblemsImportWithNaturalLanguageIds) {
  const std::string dom = shared_data("taskography/taskographyv2tiny1.pddl");
  if (!std::filesystem::exists(dom)) GTEST_SKIP() << "../shared/data/taskography is absent (a clone without the shared data)";
  const Imported im = import_taskography(dom, shared_data("taskography/taskographyv2tiny1/problem0.pddl"));
  const Building& b = im.building;
  EXPECT_NE(b.room("kitchen_20"), nullptr);
  EXPECT_NE(b.asset("refrigerator_58"), nullptr);
  EXPECT_EQ(b.asset("refrigerator_58")->affordance, Affordance::kOpenable);
  EXPECT_EQ(b.asset("sink_54")->affordance, Affordance::kSwitchable);
  EXPECT_NE(b.item("book_59"), nullptr);
  EXPECT_EQ(im.instruction.rfind("Please move potted_plant_38 on chair_12 in ", 0), 0u) << im.instruction;
  const PlanResult r = plan(b, im.instruction, {});
  ASSERT_TRUE(r.found) << r.status;
  EXPECT_EQ(validate(b, im.instruction, r.steps), "");
}

// A Taskography-style domain and problem of this repository (stages/building/testdata), then the input
// fuzz_taskography found: a domain declaring placeinroom with one parameter made the import read past
// the atom's arguments (a heap overflow under ASan); now it is a BuildingError naming the predicate.
TEST(Building, TaskographyImportChecksThePredicatesItReads) {
  const std::string dir = std::string(SGFLOW_SOURCE_DIR) + "/stages/building/testdata/";
  const Imported im = import_taskography(dir + "taskography_tiny_domain.pddl", dir + "taskography_tiny_problem.pddl");
  EXPECT_NE(im.building.room("kitchen_1"), nullptr);
  ASSERT_NE(im.building.asset("fridge_5"), nullptr);
  EXPECT_EQ(im.building.asset("fridge_5")->affordance, Affordance::kOpenable);
  ASSERT_EQ(im.goals.size(), 1u);
  EXPECT_EQ(im.goals[0].item, "apple_7");

  std::ifstream in(dir + "taskography_tiny_domain.pddl");
  std::stringstream text;
  text << in.rdbuf();
  std::string domain = text.str();
  const std::string binary = "(placeinroom ?p - place ?r - room)";
  ASSERT_NE(domain.find(binary), std::string::npos);
  domain.replace(domain.find(binary), binary.size(), "(placeinroom ?p - place)");
  const auto tmp = std::filesystem::temp_directory_path() / ("sgflow_taskography_" + std::to_string(::getpid()));
  std::filesystem::create_directories(tmp);
  std::ofstream(tmp / "domain.pddl") << domain;
  std::ofstream(tmp / "problem.pddl") << "(define (problem p) (:domain tiny_building) (:objects place1 - place room1_kitchen - room)\n"
                                         "  (:init (placeinroom place1)) (:goal (and)))\n";
  try {
    (void)import_taskography((tmp / "domain.pddl").string(), (tmp / "problem.pddl").string());
    ADD_FAILURE() << "a domain whose placeinroom takes one argument was imported";
  } catch (const BuildingError& e) {
    EXPECT_NE(std::string(e.what()).find("predicate placeinroom takes 1 arguments; a Taskography domain gives it 2"), std::string::npos) << e.what();
  }
  // Also found by fuzz_taskography: std::regex recursed once per character of an object name and a long
  // one overflowed the stack; a name longer than Taskography's keeps its name.
  std::ifstream pin(dir + "taskography_tiny_problem.pddl");
  std::stringstream ptext;
  ptext << pin.rdbuf();
  std::string problem = ptext.str();
  const std::string long_name = "receptacle9_" + std::string(200000, 'x');
  for (std::size_t at; (at = problem.find("receptacle6_desk")) != std::string::npos;) problem.replace(at, 16, long_name);
  std::ofstream(tmp / "problem.pddl") << problem;
  const Imported long_im = import_taskography(dir + "taskography_tiny_domain.pddl", (tmp / "problem.pddl").string());
  EXPECT_NE(long_im.building.asset(long_name), nullptr);
  std::filesystem::remove_all(tmp);
}

TEST(BuildingStages, WorldPlannerExecuteThroughTheHarness) {
  sgflow::testing::StageHarness world("type: building.world\nparams: {source: json, path: " + kHouse +
                              ", instructions: [\"Please move tv_39 to couch_28 in living_room_12.\", \"Please bring a unicorn to bed_4.\"]}\n");
  world.run();
  const auto graph = world.values<msg::BuildingGraph>("graph");
  const auto instructions = world.values<msg::Text>("instruction");
  ASSERT_EQ(graph.size(), 1u);
  ASSERT_EQ(instructions.size(), 2u);
  EXPECT_EQ(graph[0].floors, 2u);
  EXPECT_EQ(graph[0].rooms, 11u);
  EXPECT_EQ(from_json(graph[0].json, "g").rooms.size(), 11u);

  sgflow::testing::StageHarness planner("type: planner.building\nsync: any\nparams: {pruned: true}\n");
  for (const auto& i : instructions) planner.feed("instruction", i);
  planner.feed("graph", graph[0]);
  planner.run();
  const auto plans = planner.values<msg::StepPlan>("plan");
  ASSERT_EQ(plans.size(), 2u);
  EXPECT_TRUE(plans[0].found) << plans[0].status;
  EXPECT_EQ(plans[0].configuration, "single-shot, pruned");
  EXPECT_LT(plans[0].planned_nodes, plans[0].graph_nodes);
  EXPECT_EQ(plans[0].code, msg::PlanStatus::kPlanOk);
  EXPECT_FALSE(plans[1].found);
  EXPECT_EQ(plans[1].code, msg::PlanStatus::kBadInput);
  EXPECT_EQ(plans[1].status, "cannot read the instruction: could not read 'unicorn'");

  sgflow::testing::StageHarness exec("type: building.execute\nsync: any\n");
  exec.feed("graph", graph[0]);
  for (const auto& p : plans) exec.feed("plan", p);
  exec.run();
  const auto outcomes = exec.values<msg::StepOutcome>("outcome");
  ASSERT_EQ(outcomes.size(), 2u);
  EXPECT_TRUE(outcomes[0].valid) << outcomes[0].reason;
  EXPECT_FALSE(outcomes[1].executable);
  EXPECT_NE(outcomes[1].reason.find("no plan: "), std::string::npos);

  sgflow::testing::StageHarness bad("type: planner.building\nsync: any\n");
  msg::BuildingGraph broken;
  broken.json = "{\"rooms\": 3}";
  bad.feed("graph", broken);
  EXPECT_EQ(bad.run().outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(bad.result().error.find("the graph input: 'rooms' must be a list"), std::string::npos) << bad.result().error;
}

TEST(Building, TheLlmBackendRefusesUnknownNodesBeforeAnyRequest) {
  const Building b = load(kHouse);
  PlanOptions o;
  o.backend = Backend::kLlm;
  o.llm.url = "http://127.0.0.1:9/v1/chat/completions";
  o.llm.backoff_s = 0.01;
  const PlanResult r = plan(b, "Please put unicorn_1 in microwave_17 in kitchen_11.", o);
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.status, "cannot read the instruction: 'unicorn_1' is not a node of the scene graph (no room, asset or object has this id)");
}

TEST(Building, ShortestPlanLengthsBoundThePlannersFromBelow) {
  const Building b = load(kHouse);
  std::string error;
  // The paper's example task: 7 rooms to the bedroom, pickup, 6 rooms back, access, release.
  EXPECT_EQ(optimal_plan_length(b, parse_instruction(b, "Please move tv_39 to couch_28 in living_room_12.", error)), 15);
  // The fridge must be opened: 5 rooms, access, open, pickup, access the table, release.
  EXPECT_EQ(optimal_plan_length(b, parse_instruction(b, "Please move apple_25 to table_2.", error)), 10);
  for (std::uint64_t seed : {4u, 5u}) {
    GenerateOptions g;
    g.seed = seed;
    const Building gb = generate(g);
    TaskOptions t;
    t.seed = seed;
    for (const auto& task : generate_tasks(gb, t)) {
      const int best = optimal_plan_length(gb, task.goals);
      ASSERT_GT(best, 0) << task.instruction;
      const PlanResult r = plan(gb, task.instruction, {});
      ASSERT_TRUE(r.found) << r.status;
      EXPECT_GE(static_cast<int>(r.steps.size()), best) << task.instruction;
    }
  }
}

// Issue 25: an evaluation rerun with a reply cache costs nothing. The LLM backend plans the same generated
// tasks twice with a cache folder: the first pass asks the server once per task, the second not at all,
// and both give the same plans.
TEST(Building, AnLlmEvaluationRerunWithACacheSendsNoRequest) {
  const Building b = generate(GenerateOptions{});
  TaskOptions t;
  t.count = 4;
  t.seed = 3;
  const auto tasks = generate_tasks(b, t);
  ASSERT_EQ(tasks.size(), 4u);
  sgflow::testing::CannedServer server({{200, "[\"goto(kitchen_1)\"]", "", 0}});
  PlanOptions o;
  o.backend = Backend::kLlm;
  o.llm.url = server.url();
  o.llm.cache_dir = (std::filesystem::temp_directory_path() / ("sgflow_building_cache_" + std::to_string(::getpid()))).string();
  std::filesystem::remove_all(o.llm.cache_dir);
  std::vector<std::string> first, second;
  auto text = [](const std::vector<Step>& steps) {
    std::string out;
    for (const auto& s : steps) out += step_text(s) + " ";
    return out;
  };
  for (const auto& task : tasks) first.push_back(text(plan(b, task.instruction, o).steps));
  const std::size_t sent = server.requests().size();
  EXPECT_EQ(sent, tasks.size());
  for (const auto& task : tasks) second.push_back(text(plan(b, task.instruction, o).steps));
  EXPECT_EQ(server.requests().size(), sent);
  EXPECT_EQ(first, second);
  std::filesystem::remove_all(o.llm.cache_dir);
}

// ---------------------------------------------------------------------------------------------------
// The instruction front end (language.cpp), the judge (judge/judge.cpp) and the instruction set.
// None of the sentences below is in tasks/instructions.yaml (a test checks it).

namespace {

const std::string kTower = std::string(SGFLOW_SOURCE_DIR) + "/stages/building/tasks/tower.json";
const std::string kInstructions = std::string(SGFLOW_SOURCE_DIR) + "/stages/building/tasks/instructions.yaml";

judging::State plain_state(const Building& b) {
  judging::State s;
  for (const auto& i : b.items) s.where[i.id] = i.at;
  for (const auto& a : b.assets)
    s.assets[a.id] = a.affordance == Affordance::kOpenable ? (a.open ? "open" : "closed") : a.affordance == Affordance::kSwitchable ? (a.on ? "on" : "off") : "";
  s.holding = b.agent.holding;
  return s;
}

judging::Predicate at(const std::string& object, const std::string& place) {
  judging::Predicate p;
  p.objects = {object};
  p.places = {place};
  return p;
}
judging::Predicate state(const std::string& asset, const std::string& value) {
  judging::Predicate p;
  p.placement = false;
  p.asset = asset;
  p.value = value;
  return p;
}

// Reads, plans (symbolic, full graph), executes; the final building.
Building run_instruction(const Building& b, const std::string& text, Reading* reading_out = nullptr) {
  const Reading reading = read_instruction(b, text);
  if (reading_out) *reading_out = reading;
  if (!reading.ok()) return b;
  const PlanResult r = plan_goals(b, reading.goals, text, PlanOptions{});
  EXPECT_TRUE(r.found) << text << ": " << r.status;
  const Execution ex = execute(b, r.steps);
  EXPECT_TRUE(ex.executable) << ex.reason;
  return ex.final;
}

}  // namespace

TEST(BuildingLanguage, OppositeSwitchEndsInTheAskedStateAndTheJudgeAgrees) {
  Building b = load(kHouse);
  b.asset("sink_22")->on = true;  // the bathroom sink starts on, so "off" needs acting
  for (const auto& [text, asked] : std::vector<std::pair<std::string, std::string>>{{"switch the bathroom sink off", "off"}, {"switch the bathroom sink on", "on"},
                                                                                    {"please turn off the tap in the bathroom", "off"}}) {
    const Building final = run_instruction(b, text);
    EXPECT_EQ(final.asset("sink_22")->on, asked == "on") << text;
    const auto v = judging::judge_goal(plain_state(b), plain_state(final), {state("sink_22", asked)});
    EXPECT_TRUE(v.pass) << text << ": " << v.reason;
    const auto wrong = judging::judge_goal(plain_state(b), plain_state(final), {state("sink_22", asked == "on" ? "off" : "on")});
    EXPECT_FALSE(wrong.pass) << text;
  }
  // A negated state asks for the other state; a negated action is refused, never silently flipped.
  Reading r = read_instruction(b, "please ensure the bathroom sink is not on");
  ASSERT_TRUE(r.ok()) << r.reason;
  ASSERT_EQ(r.goals.size(), 1U);
  EXPECT_EQ(r.goals[0].asset, "sink_22");
  EXPECT_FALSE(*r.goals[0].switch_to);
  r = read_instruction(b, "never switch off the bathroom sink");
  EXPECT_EQ(r.outcome, Reading::Outcome::kRefused);
  EXPECT_NE(r.reason.find("nothing to be done"), std::string::npos) << r.reason;
}

TEST(BuildingLanguage, UnreadableInstructionIsRefusedNamingTheWords) {
  const Building b = load(kHouse);
  Reading r;
  const Building final = run_instruction(b, "please zorble the wibbly sink", &r);
  EXPECT_EQ(r.outcome, Reading::Outcome::kRefused);
  EXPECT_NE(r.reason.find("'zorble'"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("'wibbly'"), std::string::npos) << r.reason;
  EXPECT_EQ(r.unread, (std::vector<std::string>{"zorble", "wibbly"}));
  EXPECT_TRUE(judging::judge_untouched(plain_state(b), plain_state(final)).pass);
  // An unknown noun is named too, not matched by its neighbours.
  r = read_instruction(b, "carry the apple onto the gramophone");
  EXPECT_EQ(r.outcome, Reading::Outcome::kRefused);
  EXPECT_NE(r.reason.find("'gramophone'"), std::string::npos) << r.reason;
}

TEST(BuildingLanguage, ReferencesSynonymsAmbiguityAndImpossibility) {
  const Building t = load(kTower);
  // Relational: the mug at the sink; the fridge upstairs; the chairs on the second floor.
  Reading r = read_instruction(t, "carry the mug beside the sink onto the upstairs kitchen table");
  ASSERT_TRUE(r.ok()) << r.reason;
  ASSERT_EQ(r.goals.size(), 1U);
  EXPECT_EQ(r.goals[0].item, "mug_41");
  EXPECT_EQ(r.goals[0].asset, "table_27");
  r = read_instruction(t, "place the laptop on a chair on the second floor");
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_EQ(r.goals[0].item, "laptop_50");
  EXPECT_TRUE(std::set<std::string>({"chair_29", "chair_34", "chair_38"}).count(r.goals[0].asset)) << r.goals[0].asset;
  // Ambiguous definite references are refused naming the candidates.
  r = read_instruction(t, "place the apple in the microwave");
  EXPECT_EQ(r.outcome, Reading::Outcome::kRefused);
  for (const char* id : {"apple_44", "apple_45", "apple_46"}) EXPECT_NE(r.reason.find(id), std::string::npos) << r.reason;
  // Synonyms and doors.
  r = read_instruction(t, "shut the icebox upstairs");
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_EQ(r.goals[0].asset, "fridge_25");
  EXPECT_FALSE(*r.goals[0].open_to);
  // Read and grounded, but not possible.
  EXPECT_EQ(read_instruction(t, "switch on the bed").outcome, Reading::Outcome::kImpossible);
  EXPECT_EQ(read_instruction(t, "carry the wardrobe to the lobby couch").outcome, Reading::Outcome::kRefused);  // no couch in the lobby
  EXPECT_EQ(read_instruction(t, "carry the wardrobe to the couch").outcome, Reading::Outcome::kImpossible);
  // The template sentences still read back to their goals.
  for (std::uint64_t seed : {3U, 4U}) {
    GenerateOptions g;
    g.seed = seed;
    const Building gb = generate(g);
    TaskOptions o;
    o.seed = seed;
    o.count = 8;
    for (const auto& task : generate_tasks(gb, o)) {
      const Reading back = read_instruction(gb, task.instruction);
      ASSERT_TRUE(back.ok()) << task.instruction << ": " << back.reason;
      ASSERT_EQ(back.goals.size(), task.goals.size()) << task.instruction;
      for (std::size_t k = 0; k < back.goals.size(); ++k) {
        EXPECT_EQ(back.goals[k].item, task.goals[k].item) << task.instruction;
        EXPECT_EQ(back.goals[k].item_class, task.goals[k].item_class) << task.instruction;
        EXPECT_EQ(back.goals[k].asset, task.goals[k].asset) << task.instruction;
      }
    }
  }
}

TEST(BuildingJudge, WrongPlansFail) {
  const Building b = load(kHouse);
  const judging::State before = plain_state(b);
  // The right plan for "apple_25 at table_2 and sink_18 on".
  const std::vector<judging::Predicate> goal{at("apple_25", "table_2"), state("sink_18", "on")};
  const auto right = steps({"goto(corridor_6)", "goto(staircase_14)", "goto(corridor_7)", "goto(dining_room_9)", "goto(kitchen_11)", "access(fridge_16)", "open(fridge_16)",
                            "pickup(apple_25)", "access(table_2)", "release(apple_25)", "access(sink_18)", "turn_on(sink_18)"});
  const Execution ok = execute(b, right);
  ASSERT_TRUE(ok.executable) << ok.reason;
  EXPECT_TRUE(judging::judge_goal(before, plain_state(ok.final), goal).pass);
  // A swapped step: pickup before open stops the simulator there; the judge sees the state it reached.
  auto swapped = right;
  std::swap(swapped[6], swapped[7]);
  const Execution sw = execute(b, swapped);
  EXPECT_FALSE(sw.executable);
  EXPECT_FALSE(judging::judge_goal(before, plain_state(sw.final), goal).pass);
  // The opposite action.
  auto opposite = right;
  opposite.back() = steps({"turn_off(sink_18)"})[0];
  const Execution op = execute(b, opposite);
  const auto v_op = judging::judge_goal(before, plain_state(op.final), goal);
  EXPECT_FALSE(v_op.pass);
  // A missing step: no release.
  auto missing = right;
  missing.erase(missing.begin() + 9);
  const Execution mi = execute(b, missing);
  EXPECT_FALSE(judging::judge_goal(before, plain_state(mi.final), goal).pass);
  // A side effect: the right goal, and the bathroom sink switched on besides.
  judging::State extra = plain_state(ok.final);
  extra.assets["sink_22"] = "on";
  const auto v_extra = judging::judge_goal(before, extra, goal);
  EXPECT_FALSE(v_extra.pass);
  EXPECT_NE(v_extra.reason.find("sink_22"), std::string::npos) << v_extra.reason;
  // Open goals need distinct objects.
  judging::Predicate some_book;
  some_book.object_class = "book";
  some_book.places = {"shelf_21"};
  EXPECT_TRUE(judging::judge_goal(before, before, {some_book}).pass);
  EXPECT_FALSE(judging::judge_goal(before, before, {some_book, some_book}).pass);
  // Refusals: the world untouched.
  EXPECT_TRUE(judging::judge_untouched(before, before).pass);
  EXPECT_FALSE(judging::judge_untouched(before, plain_state(ok.final)).pass);
}

TEST(BuildingJudge, AnOpenableLeftOpenFailsUnlessSomethingWasTakenFromOrPutInIt) {
  judging::State before;
  before.where = {{"apple_1", "fridge_1"}, {"cup_1", "table_1"}};
  before.assets = {{"fridge_1", "closed"}, {"wardrobe_1", "closed"}, {"table_1", ""}};
  // The apple taken out of the fridge: opening the fridge is a means.
  judging::State after = before;
  after.where["apple_1"] = "table_1";
  after.assets["fridge_1"] = "open";
  const std::vector<judging::Predicate> goal{at("apple_1", "table_1")};
  EXPECT_TRUE(judging::judge_goal(before, after, goal).pass);
  // The wardrobe opened too, with nothing taken from or put in it.
  after.assets["wardrobe_1"] = "open";
  auto v = judging::judge_goal(before, after, goal);
  EXPECT_FALSE(v.pass);
  EXPECT_EQ(v.reason, "wardrobe_1 was left open (not asked, and nothing was taken from or put in it)");
}

TEST(BuildingJudge, SharesNoCodeWithTheSolver) {
  for (const std::string file : {"judge/judge.cpp", "judge/tasks.cpp", "judge/judge.hpp", "judge/tasks.hpp"}) {
    std::ifstream in(std::string(SGFLOW_SOURCE_DIR) + "/stages/building/" + file);
    ASSERT_TRUE(in) << file;
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("#include", 0) != 0) continue;
      const bool ok = line == "#include \"judge.hpp\"" || line == "#include \"tasks.hpp\"" || line == "#include <yaml-cpp/yaml.h>" ||
                      (line.find('<') != std::string::npos && line.find(".h") == std::string::npos);
      EXPECT_TRUE(ok) << file << ": " << line;
    }
  }
}

TEST(BuildingTasks, TheInstructionSet) {
  const judging::TaskSet set = judging::load_tasks(kInstructions);
  ASSERT_GE(set.tasks.size(), 100U);
  int hard = 0, refuse = 0, infeasible = 0, relational = 0, multi = 0;
  std::set<std::string> splits;
  for (const auto& t : set.tasks) {
    hard += t.kind == "paraphrase" || t.kind == "negation" || t.kind == "opposite";
    refuse += t.refuse;
    infeasible += t.infeasible;
    relational += t.kind == "relational";
    multi += t.kind == "multi";
    EXPECT_EQ(t.split, t.line % 2 ? "dev" : "test");
    splits.insert(t.split);
    // The data names nodes of its building.
    const Building b = load(std::string(SGFLOW_SOURCE_DIR) + "/" + set.buildings.at(t.building));
    for (const auto& p : t.goal) {
      if (!p.placement) {
        EXPECT_TRUE(b.asset(p.asset)) << t.line << ": " << p.asset;
      }
      for (const auto& o : p.objects) EXPECT_TRUE(b.item(o)) << t.line << ": " << o;
      for (const auto& a : p.places) EXPECT_TRUE(b.asset(a)) << t.line << ": " << a;
    }
  }
  EXPECT_GE(3 * hard, static_cast<int>(set.tasks.size()));
  EXPECT_GE(refuse, 10);
  EXPECT_GE(infeasible, 5);
  EXPECT_GE(relational, 10);
  EXPECT_GE(multi, 5);
  EXPECT_EQ(splits.size(), 2U);
  // No sentence of the file is in a unit test source (this family's, and the cross-family conformance test).
  for (const std::string file : {"/stages/building/test_building.cpp", "/tests/planners/test_conformance.cpp"}) {
    std::ifstream in(std::string(SGFLOW_SOURCE_DIR) + file);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string source = ss.str();
    ASSERT_GT(source.size(), 1000U) << file;
    for (const auto& t : set.tasks) EXPECT_EQ(source.find("\"" + t.text + "\""), std::string::npos) << file << ", line " << t.line << ": " << t.text;
  }
}

TEST(BuildingTasks, ReaderErrorsNameFileLineAndColumn) {
  const std::string head = "buildings: {house: examples/buildings/house.json}\ntasks:\n";
  auto error = [&](const std::string& body) {
    try {
      judging::parse_tasks(head + body, "t.yaml");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(judging::parse_tasks(head + "  - {text: \"x\", building: house, goal: [{at: [a_1, b_2]}], kind: plain}\n", "t.yaml").tasks.size(), 1U);
  EXPECT_EQ(error("  - {text: \"x\", building: house, gaol: [{at: [a_1, b_2]}], kind: plain}\n").rfind("t.yaml:3:", 0), 0U)
      << error("  - {text: \"x\", building: house, gaol: [{at: [a_1, b_2]}], kind: plain}\n");
  EXPECT_NE(error("  - {text: \"x\", building: house, gaol: [], kind: plain}\n").find("unknown key 'gaol'"), std::string::npos);
  EXPECT_EQ(error("  - {text: \"x\", building: house, refuse: true, kind: refuse}\n  - {text: \"y\", building: castle, refuse: true, kind: refuse}\n").rfind("t.yaml:4:", 0), 0U);
  EXPECT_NE(error("  - {text: \"x\", building: house, goal: [{state: [sink_18, lukewarm]}], kind: plain}\n").find("lukewarm"), std::string::npos);
  EXPECT_NE(error("  - {text: \"x\", building: house, goal: [{at: [a_1]}], kind: plain}\n").find("[OBJECT, PLACE]"), std::string::npos);
  EXPECT_NE(error("  - {text: \"x\", building: house, refuse: true, goal: [{at: [a_1, b_2]}], kind: refuse}\n").find("exactly one"), std::string::npos);
  EXPECT_EQ(error("  - {text: \"x\", building: house, goal: [{at: [a_1, b_2]}], kind: plain\n").rfind("t.yaml:", 0), 0U);  // malformed YAML
  EXPECT_THROW(judging::load_tasks("/nonexistent/tasks.yaml"), std::runtime_error);
}
