// The tabletop instruction grammar, tabletop planning and the planner stages of paper 000 through the harness.
#include "llm_planner.hpp"
#include "scene.hpp"
#include "symbolic.hpp"
#include "testing/canned_llm_server.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <atomic>
#include <cstring>
#include <mutex>
#include <set>
#include <thread>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

using namespace sgflow;
using namespace sgflow::pddl;
using namespace sgflow::planning;

// ---------------------------------------------------------------------------------------------------

namespace {

struct SceneView {
  std::vector<Object> objects;
  std::vector<Relation> relations;
  tabletop::Scene scene;
};

SceneView view_of(const std::string& file) {
  SceneView v;
  v.scene = tabletop::load_scene(std::string(SGFLOW_SOURCE_DIR) + "/examples/scenes/tabletop/" + file);
  for (const auto& o : v.scene.objects) v.objects.push_back(Object{o.name, o.label, o.position.x(), o.position.y(), o.position.z(), {}});
  for (const auto& r : tabletop::relations(v.scene.objects)) v.relations.push_back(Relation{r.subject, r.relation, r.object});
  return v;
}

std::set<Relation> goal_of(const tabletop::Scene& s) {
  std::set<Relation> g;
  for (const auto& r : s.task.goal) g.insert(Relation{r.subject, r.relation, r.object});
  return g;
}

}  // namespace

TEST(Grammar, EveryPhrasingOfEveryTaskGivesTheScenesGoal) {
  for (const char* file : {"task1_stack.yaml", "task1_stack_multi.yaml", "task2_fruit_bowl.yaml", "task2_fruit_bowl_multi.yaml", "task3_microwave.yaml",
                           "task4_tower.yaml", "task5_bowl_next_to_box.yaml"}) {
    const SceneView v = view_of(file);
    for (const auto& text : v.scene.task.instructions) {
      const Goal g = parse_instruction(text, v.objects, v.relations);
      ASSERT_TRUE(g.understood) << file << ": \"" << text << "\": " << g.error;
      const auto want = goal_of(v.scene);
      const auto full = with_derived_under({want.begin(), want.end()});
      EXPECT_EQ(std::set<Relation>(g.relations.begin(), g.relations.end()), std::set<Relation>(full.begin(), full.end())) << file << ": \"" << text << "\"";
    }
  }
}

TEST(Grammar, SaysWhatItDidNotUnderstandAndWhichObjectsAreMissing) {
  const SceneView v = view_of("task3_microwave.yaml");
  const Goal a = parse_instruction("dance with the kiwi", v.objects, v.relations);
  EXPECT_FALSE(a.understood);
  EXPECT_NE(a.error.find("no target for kiwi_1"), std::string::npos) << a.error;
  EXPECT_NE(a.error.find("'dance'"), std::string::npos) << a.error;
  const Goal b = parse_instruction("put the banana in the microwave", v.objects, v.relations);
  EXPECT_FALSE(b.understood);
  EXPECT_NE(b.error.find("'banana'"), std::string::npos) << b.error;
  const SceneView m = view_of("task1_stack_multi.yaml");
  const Goal c = parse_instruction("put the red block on the blue block", m.objects, m.relations);
  EXPECT_FALSE(c.understood);
  EXPECT_NE(c.error.find("ambiguous: red_block_1, red_block_2"), std::string::npos) << c.error;
  EXPECT_FALSE(parse_instruction("", v.objects, v.relations).understood);
}

TEST(TabletopPlanning, OpensTheMicrowaveFirstAndProgressesTheExpectedRelations) {
  const Domain d = load_domain(std::string(SGFLOW_SOURCE_DIR) + "/examples/domains/tabletop.pddl");
  const SceneView v = view_of("task3_microwave.yaml");
  const Plan p = plan_tabletop(d, v.objects, v.relations, {{"kiwi_1", "in", "microwave_1"}});
  ASSERT_EQ(p.status, PlanStatus::kOk) << p.reason;
  ASSERT_EQ(p.subtasks.size(), 2u);
  EXPECT_EQ(subtask_text(p.subtasks[0]), "robot.open(\"microwave_1\")");
  EXPECT_EQ(subtask_text(p.subtasks[1]), "robot.pick_and_place(\"kiwi_1\", \"microwave_1\")");
  ASSERT_EQ(p.subtasks[1].expected.size(), 1u);
  EXPECT_EQ(relation_text(p.subtasks[1].expected[0]), "object.in(\"kiwi_1\", \"microwave_1\")");
}

TEST(TabletopPlanning, BuildsTheTowerBottomUpWithTheUnderRelations) {
  const Domain d = load_domain(std::string(SGFLOW_SOURCE_DIR) + "/examples/domains/tabletop.pddl");
  const SceneView v = view_of("task4_tower.yaml");
  const auto goal = goal_of(v.scene);
  const Plan p = plan_tabletop(d, v.objects, v.relations, {goal.begin(), goal.end()});
  ASSERT_EQ(p.status, PlanStatus::kOk) << p.reason;
  ASSERT_EQ(p.subtasks.size(), 2u);
  EXPECT_EQ(p.subtasks[0].arguments, (std::vector<std::string>{"green_block_1", "red_block_1"}));
  EXPECT_EQ(p.subtasks[1].arguments, (std::vector<std::string>{"yellow_block_1", "green_block_1"}));
  const auto& r2 = p.subtasks[1].expected;
  EXPECT_NE(std::find(r2.begin(), r2.end(), Relation{"red_block_1", "under", "yellow_block_1"}), r2.end());
}

TEST(TabletopPlanning, ImpossibleGoalsReturnAStatusThatSaysWhy) {
  const Domain d = load_domain(std::string(SGFLOW_SOURCE_DIR) + "/examples/domains/tabletop.pddl");
  const SceneView v = view_of("task3_microwave.yaml");
  const Plan a = plan_tabletop(d, v.objects, v.relations, {{"microwave_1", "in", "kiwi_1"}});
  EXPECT_FALSE(a.feasible());
  EXPECT_NE(a.reason.find("(in microwave_1 kiwi_1)"), std::string::npos) << a.reason;
  const Plan b = plan_tabletop(d, v.objects, v.relations, {{"banana_1", "on", "kiwi_1"}});
  EXPECT_FALSE(b.feasible());
  EXPECT_NE(b.reason.find("'banana_1', which is not in the scene"), std::string::npos) << b.reason;
  const Plan c = plan_tabletop(d, v.objects, v.relations, {{"kiwi_1", "next_to", "microwave_1"}});
  EXPECT_FALSE(c.feasible());
  EXPECT_NE(c.reason.find("next_to is observed, not planned for"), std::string::npos) << c.reason;
}

TEST(TabletopPlanning, ReplansFromAMisplacedObject) {
  const Domain d = load_domain(std::string(SGFLOW_SOURCE_DIR) + "/examples/domains/tabletop.pddl");
  SceneView v = view_of("task2_fruit_bowl.yaml");
  // The kiwi ended on the yellow block instead of in the bowl.
  v.relations.push_back({"kiwi_1", "on", "yellow_block_1"});
  const Plan p = plan_tabletop(d, v.objects, v.relations, {{"kiwi_1", "in", "bowl_1"}, {"apple_1", "in", "bowl_1"}});
  ASSERT_EQ(p.status, PlanStatus::kOk) << p.reason;
  EXPECT_EQ(p.subtasks.size(), 2u);
  EXPECT_EQ(p.subtasks[0].pddl.find("(pick_and_place_in_from_on kiwi_1 yellow_block_1 bowl_1)") == 0 ||
                p.subtasks[1].pddl.find("(pick_and_place_in_from_on kiwi_1 yellow_block_1 bowl_1)") == 0,
            true);
}

// ---------------------------------------------------------------------------------------------------
// The stages through the harness.

namespace {

msg::UnifiedSceneGraph graph_of(const SceneView& v) {
  msg::UnifiedSceneGraph g;
  for (const auto& o : v.objects) {
    msg::SceneNode n;
    n.name = o.name;
    n.class_name = o.label;
    n.position = {o.x, o.y, o.z};
    g.nodes.push_back(n);
  }
  for (const auto& r : v.relations) g.edges.push_back({r.subject, r.relation, r.object, 1.0});
  return g;
}

// planner.symbolic through the harness, fed an instruction and the scene as its first G*.
std::unique_ptr<sgflow::testing::StageHarness> symbolic_planner(const std::string& instruction, const SceneView& v) {
  auto h = std::make_unique<sgflow::testing::StageHarness>("type: planner.symbolic\nsync: any\nparams: {domain: " + std::string(SGFLOW_SOURCE_DIR) +
                                                           "/examples/domains/tabletop.pddl}\n");
  h->feed("instruction", msg::Text{instruction});
  h->feed("graph", graph_of(v));
  return h;
}

}  // namespace

TEST(PlannerStage, PlansTheInstructionOverTheFirstGraphAndReplansOnAReport) {
  const SceneView v = view_of("task2_fruit_bowl.yaml");
  auto h = symbolic_planner("put the kiwi and the apple in the bowl", v);
  msg::ValidationReport rep;
  for (const auto& n : graph_of(v).nodes) rep.objects.push_back(n);
  rep.observed.push_back({"kiwi_1", "in", "bowl_1", 1.0});
  h->feed("replan", rep);
  h->run();
  const auto plans = h->values<msg::TaskPlan>("plan");
  ASSERT_EQ(plans.size(), 2u);
  EXPECT_TRUE(plans[0].feasible) << plans[0].status;
  EXPECT_EQ(plans[0].subtasks.size(), 2u);
  EXPECT_EQ(plans[1].revision, 1u);
  ASSERT_EQ(plans[1].subtasks.size(), 1u);  // the kiwi is already in: only the apple is left
  EXPECT_EQ(plans[1].subtasks[0].arguments[0], "apple_1");
}

TEST(PlannerStage, AnInstructionOutsideTheGrammarGivesAnInfeasiblePlanWithTheReason) {
  const SceneView v = view_of("task2_fruit_bowl.yaml");
  auto h = symbolic_planner("juggle the apples", v);
  h->run();
  const auto plans = h->values<msg::TaskPlan>("plan");
  ASSERT_EQ(plans.size(), 1u);
  EXPECT_FALSE(plans[0].feasible);
  EXPECT_NE(plans[0].status.find("not understood"), std::string::npos) << plans[0].status;
}

TEST(PlannerStage, AMissingDomainFailsAtOpenNamingTheFile) {
  sgflow::testing::StageHarness h("type: planner.symbolic\nsync: any\nparams: {domain: /nonexistent/tabletop.pddl}\n");
  h.feed("instruction", msg::Text{"put the kiwi in the bowl"});
  try {
    const auto& r = h.run();
    EXPECT_EQ(r.outcome, sgflow::RunResult::Outcome::kFailed);
    EXPECT_NE(r.error.find("/nonexistent/tabletop.pddl"), std::string::npos) << r.error;
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/tabletop.pddl"), std::string::npos) << e.what();
  }
}

TEST(SequencerStage, SendsTheFirstSubTaskThenExpectsItsRelationsAfterTheResult) {
  msg::TaskPlan p;
  p.feasible = true;
  p.instruction = "put the kiwi in the bowl";
  msg::SubTask st;
  st.action = "pick_and_place";
  st.arguments = {"kiwi_1", "bowl_1"};
  st.expected = {{"kiwi_1", "in", "bowl_1", 1.0}};
  p.subtasks = {st};
  p.goal = st.expected;
  msg::SceneNode kiwi, bowl;
  kiwi.name = "kiwi_1";
  kiwi.class_name = "kiwi";
  bowl.name = "bowl_1";
  bowl.class_name = "bowl";
  bowl.position = {0.6, 0.0, 0.0};
  p.objects = {kiwi, bowl};
  sgflow::testing::StageHarness h("type: planner.sequencer\nsync: any\n");
  h.feed("plan", p);
  msg::ActionResult r;
  r.executed = true;
  r.success = true;
  r.outcome = "success";
  r.action = "pick_and_place";
  r.step = 1;
  h.feed("results", r);
  msg::ValidationReport ok;
  ok.step = 1;
  ok.final_validation = true;
  ok.success = true;
  ok.objects = p.objects;
  h.feed("report", ok);
  h.run();
  const auto actions = h.values<msg::ActionCommand>("actions");
  ASSERT_EQ(actions.size(), 2u);
  EXPECT_EQ(actions[0].action, "pick_and_place");
  EXPECT_TRUE(actions[1].done);
  const auto ex = h.values<msg::Expectation>("expected");
  ASSERT_EQ(ex.size(), 1u);
  EXPECT_TRUE(ex[0].final_validation);
  EXPECT_EQ(ex[0].step, 1u);
  EXPECT_EQ(ex[0].moved, "kiwi_1");
  EXPECT_DOUBLE_EQ(ex[0].moved_to.x, 0.6);
  const auto out = h.values<msg::Text>("outcome");
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].text.rfind("outcome: success", 0), 0u) << out[0].text;
}

// ---------------------------------------------------------------------------------------------------
// planner.llm against a loopback HTTP server with canned replies.

using sgflow::testing::CannedServer;

namespace {

const char* kGoodReply =
    "robot.open(\"microwave_1\")\n"
    "expect: \n"
    "robot.pick_and_place(\"kiwi_1\", \"microwave_1\")\n"
    "expect: object.in(\"kiwi_1\", \"microwave_1\")\n"
    "goal: object.in(\"kiwi_1\", \"microwave_1\")\n";

}  // namespace

TEST(Llm, AWellFormedReplyBecomesThePlanAndThePromptCarriesTheScene) {
  CannedServer server({{200, kGoodReply, "", 0}});
  const SceneView v = view_of("task3_microwave.yaml");
  LlmOptions o;
  o.client.url = server.url();
  const LlmPlanResult r = plan_llm(o, "put the kiwi in the microwave", v.objects, v.relations);
  ASSERT_EQ(r.plan.status, PlanStatus::kOk) << r.plan.reason;
  ASSERT_EQ(r.plan.subtasks.size(), 2u);
  EXPECT_EQ(subtask_text(r.plan.subtasks[1]), "robot.pick_and_place(\"kiwi_1\", \"microwave_1\")");
  EXPECT_EQ(r.plan.subtasks[1].expected, (std::vector<Relation>{{"kiwi_1", "in", "microwave_1"}}));
  EXPECT_EQ(r.plan.goal, (std::vector<Relation>{{"kiwi_1", "in", "microwave_1"}}));
  const auto req = server.requests();
  ASSERT_EQ(req.size(), 1u);
  EXPECT_NE(req[0].find("Instruction: put the kiwi in the microwave"), std::string::npos);
  EXPECT_NE(req[0].find("Detected objects: microwave_1, kiwi_1, lemon_1, red_block_1"), std::string::npos) << req[0];
}

TEST(Llm, AMalformedReplyIsAskedAgainWithTheError) {
  CannedServer server({{200, "Sure! First I would open the microwave.", "", 0},
                       {200, "robot.pick_and_place(\"banana_1\", \"microwave_1\")\ngoal: object.in(\"banana_1\", \"microwave_1\")", "", 0},
                       {200, kGoodReply, "", 0}});
  const SceneView v = view_of("task3_microwave.yaml");
  LlmOptions o;
  o.client.url = server.url();
  const LlmPlanResult r = plan_llm(o, "put the kiwi in the microwave", v.objects, v.relations);
  EXPECT_EQ(r.plan.status, PlanStatus::kOk) << r.plan.reason;
  EXPECT_EQ(r.attempts, 3);
  const auto req = server.requests();
  ASSERT_EQ(req.size(), 3u);
  EXPECT_NE(req[1].find("is neither a robot line"), std::string::npos);
  EXPECT_NE(req[2].find("'banana_1' in"), std::string::npos);
  EXPECT_NE(req[2].find("is not a detected object"), std::string::npos);
}

TEST(Llm, GarbageEveryTimeEndsWithAStatusNotAnException) {
  CannedServer server({{200, "", "this is not json", 0}});
  const SceneView v = view_of("task3_microwave.yaml");
  LlmOptions o;
  o.client.url = server.url();
  const LlmPlanResult a = plan_llm(o, "put the kiwi in the microwave", v.objects, v.relations);
  EXPECT_FALSE(a.plan.feasible());
  EXPECT_NE(a.plan.reason.find("not a chat completion"), std::string::npos) << a.plan.reason;
  CannedServer words({{200, "I cannot help with that.", "", 0}});
  o.client.url = words.url();
  o.max_attempts = 2;
  const LlmPlanResult b = plan_llm(o, "put the kiwi in the microwave", v.objects, v.relations);
  EXPECT_FALSE(b.plan.feasible());
  EXPECT_EQ(b.attempts, 2);
  EXPECT_NE(b.plan.reason.find("malformed after 2 attempt(s)"), std::string::npos) << b.plan.reason;
  CannedServer error({{500, "", "{\"error\": \"model not loaded\"}", 0}});
  o.client.url = error.url();
  o.client.max_retries = 1;
  o.client.backoff_s = 0.01;
  const LlmPlanResult c = plan_llm(o, "put the kiwi in the microwave", v.objects, v.relations);
  EXPECT_NE(c.plan.reason.find("HTTP 500"), std::string::npos) << c.plan.reason;
}

TEST(Llm, ADownOrSlowEndpointIsABoundedWaitWithAClearStatus) {
  const SceneView v = view_of("task3_microwave.yaml");
  LlmOptions o;
  o.client.backoff_s = 0.01;  // a refused connection is retried: keep the test short
  int port = 0;
  {
    CannedServer s({{200, kGoodReply, "", 0}});
    port = std::stoi(s.url().substr(17, 5));
  }
  o.client.url = "http://127.0.0.1:" + std::to_string(port) + "/v1/chat/completions";  // closed: nothing listens
  const LlmPlanResult down = plan_llm(o, "put the kiwi in the microwave", v.objects, v.relations);
  EXPECT_FALSE(down.plan.feasible());
  EXPECT_NE(down.plan.reason.find("cannot connect to 127.0.0.1"), std::string::npos) << down.plan.reason;
  CannedServer slow({{200, kGoodReply, "", 1500}});
  o.client.url = slow.url();
  o.client.timeout_s = 0.3;
  const auto t0 = std::chrono::steady_clock::now();
  const LlmPlanResult late = plan_llm(o, "put the kiwi in the microwave", v.objects, v.relations);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.2);
  EXPECT_FALSE(late.plan.feasible());
  EXPECT_NE(late.plan.reason.find("no reply within"), std::string::npos) << late.plan.reason;
  o.client.url = "ftp://127.0.0.1/v1/chat/completions";
  EXPECT_NE(plan_llm(o, "x", v.objects, v.relations).plan.reason.find("only http:// and https://"), std::string::npos);
}

TEST(Llm, TheReplanPromptCarriesTheFailure) {
  CannedServer server({{200, kGoodReply, "", 0}});
  const SceneView v = view_of("task3_microwave.yaml");
  LlmOptions o;
  o.client.url = server.url();
  plan_llm(o, "put the kiwi in the microwave", v.objects, v.relations, {{"kiwi_1", "on", "microwave_1"}}, {{"kiwi_1", "in", "microwave_1"}});
  const auto req = server.requests();
  ASSERT_EQ(req.size(), 1u);
  EXPECT_NE(req[0].find("Wrong result: kiwi_1 is on microwave_1."), std::string::npos) << req[0];
  EXPECT_NE(req[0].find("Fail reason: kiwi_1 is not in microwave_1."), std::string::npos) << req[0];
}

TEST(LlmStage, PlansThroughTheEndpointAndReportsADownEndpointInThePlan) {
  CannedServer server({{200, kGoodReply, "", 0}});
  const SceneView v = view_of("task3_microwave.yaml");
  sgflow::testing::StageHarness h("type: planner.llm\nsync: any\nparams: {url: \"" + server.url() + "\"}\n");
  h.feed("instruction", msg::Text{"put the kiwi in the microwave"});
  h.feed("graph", graph_of(v));
  h.run();
  const auto plans = h.values<msg::TaskPlan>("plan");
  ASSERT_EQ(plans.size(), 1u);
  EXPECT_TRUE(plans[0].feasible) << plans[0].status;
  EXPECT_EQ(plans[0].subtasks.size(), 2u);
  sgflow::testing::StageHarness down("type: planner.llm\nsync: any\nparams: {url: \"http://127.0.0.1:9/v1/chat/completions\", connect_timeout: 0.5, max_retries: 0}\n");
  down.feed("instruction", msg::Text{"put the kiwi in the microwave"});
  down.feed("graph", graph_of(v));
  down.run();
  const auto none = down.values<msg::TaskPlan>("plan");
  ASSERT_EQ(none.size(), 1u);
  EXPECT_FALSE(none[0].feasible);
  EXPECT_NE(none[0].status.find("cannot connect"), std::string::npos) << none[0].status;
}

TEST(PlannerStage, AnObjectWhoseCarryWasBlockedIsMovedAsideFirst) {
  const SceneView v = view_of("task3_microwave.yaml");
  auto h = symbolic_planner("put the kiwi in the microwave", v);
  msg::ValidationReport rep;
  rep.objects = graph_of(v).nodes;
  for (auto& o : rep.objects) {
    if (o.name == "microwave_1") o.attributes = {"open"};
  }
  rep.blocked = {"kiwi_1"};
  h->feed("replan", rep);
  h->run();
  const auto plans = h->values<msg::TaskPlan>("plan");
  ASSERT_EQ(plans.size(), 2u);
  ASSERT_EQ(plans[1].subtasks.size(), 2u);
  EXPECT_EQ(plans[1].subtasks[0].arguments, (std::vector<std::string>{"kiwi_1", "table"}));
  EXPECT_EQ(plans[1].subtasks[1].arguments, (std::vector<std::string>{"kiwi_1", "microwave_1"}));
}
