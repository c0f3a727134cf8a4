// Atomic-action replanning (paper 003): the simulator's rules, the task phrasings, the planner on the
// paper's tasks and on the interference cases of its Fig. 11, agreement with the annotation protocol on
// generated scenes, bad input, and planner.atomic through the harness.
#include "atomic.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

using namespace sgflow;
using namespace sgflow::atomic;

namespace {

Scene table_scene() {
  Scene s;
  const std::vector<std::pair<std::string, double>> things = {{"plate", -0.4}, {"bowl", -0.2}, {"cup", 0.0}, {"kettle", 0.2}, {"sponge", 0.3}, {"banana", 0.4}, {"apple", 0.5}};
  for (const auto& [id, x] : things) {
    Thing t;
    t.id = id;
    t.x = x;
    t.container = id == "bowl" || id == "cup" || id == "kettle";
    t.color = id == "apple" ? "green" : "yellow";
    t.stiffness = 500;
    s.things.push_back(t);
    s.support[id] = "table";
  }
  s.thing("kettle")->content = "water";
  return s;
}

std::string run(Scene& s, const std::vector<Action>& seq) {
  for (std::size_t k = 0; k < seq.size(); ++k)
    if (const std::string why = apply(s, seq[k]); !why.empty()) return "step " + std::to_string(k + 1) + ": " + why;
  return "";
}

}  // namespace

TEST(Atomic, TheSimulatorChecksEachOperationsPreconditions) {
  Scene s = table_scene();
  EXPECT_EQ(apply(s, {"grasp", "banana"}), "the gripper is not near banana; approach it first");
  EXPECT_EQ(apply(s, {"approach", "banana"}), "");
  EXPECT_EQ(apply(s, {"grasp", "banana"}), "");
  EXPECT_EQ(apply(s, {"place", "banana"}), "the gripper has not moved banana to a place to put it (move_together first)");
  EXPECT_EQ(apply(s, {"approach", "apple"}), "the gripper holds banana; it approaches only with an empty hand");
  EXPECT_EQ(apply(s, {"move_together", "bowl"}), "");
  EXPECT_EQ(apply(s, {"place", "banana"}), "");
  EXPECT_EQ(s.support["banana"], "bowl");
  // The bowl is not empty: no pouring into it, no scrubbing it.
  Scene p = s;
  EXPECT_EQ(run(p, {{"approach", "kettle"}, {"grasp", "kettle"}, {"move_together", "bowl"}, {"pour_into", "bowl"}}), "step 4: bowl is not empty (banana)");
  EXPECT_EQ(apply(s, {"fly", "bowl"}), "unknown operation 'fly'");
  EXPECT_EQ(apply(s, {"approach", "unicorn"}), "unicorn is not in the scene");
  s.in_front.insert({"cup", "kettle"});
  EXPECT_EQ(apply(s, {"approach", "kettle"}), "cup is in front of kettle; push it first");
}

TEST(Atomic, TheTasksPhrasingsParse) {
  std::string error;
  EXPECT_EQ(parse_task("Organize the desktop.", error)->kind, TaskKind::kOrganize);
  auto t = parse_task("put banana onto plate", error);
  EXPECT_EQ(t->object, "banana");
  EXPECT_EQ(t->target, "plate");
  t = parse_task("pour water from cup into bowl", error);
  EXPECT_EQ(t->object, "cup");
  EXPECT_EQ(t->target, "bowl");
  t = parse_task("point water into kettle", error);  // paper 003's spelling of task #8
  EXPECT_EQ(t->kind, TaskKind::kPour);
  EXPECT_EQ(t->object, "");
  EXPECT_TRUE(parse_task("wash the green fruits", error)->green_fruits);
  EXPECT_FALSE(parse_task("juggle the kettle", error));
  EXPECT_NE(error.find("cannot read 'juggle'"), std::string::npos) << error;
}

TEST(Atomic, GetACupOfWaterIsThePapersSequence) {
  Scene s = table_scene();
  const AtomicPlan p = plan(network_of(s), "get a cup of water");
  ASSERT_TRUE(p.ok) << p.status;
  EXPECT_EQ(text(p.actions), "<approach, kettle>, <grasp, kettle>, <move_together, cup>, <pour_into, cup>, <move_together, table>, <place, kettle>");
  EXPECT_EQ(run(s, p.actions), "");
  EXPECT_EQ(s.thing("cup")->content, "water");
}

TEST(Atomic, AnObstacleInTheBowlIsClearedBeforeScrubbing) {
  // Fig. 11/12 case (1): a banana lands in the bowl; it is taken out before <stir, sponge>.
  Scene s = table_scene();
  s.support["banana"] = "bowl";
  const AtomicPlan p = plan(network_of(s), "wash the bowl");
  ASSERT_TRUE(p.ok) << p.status;
  EXPECT_EQ(text(p.actions),
            "<approach, banana>, <grasp, banana>, <move_together, table>, <place, banana>, <approach, sponge>, <grasp, sponge>, <move_together, bowl>, "
            "<stir, sponge>, <move_together, table>, <place, sponge>");
  EXPECT_EQ(run(s, p.actions), "");
  EXPECT_TRUE(s.thing("bowl")->clean);
}

TEST(Atomic, ATaskSwitchMidSequencePutsTheHeldObjectDownFirst) {
  // Fig. 12: switched from task #1 to task #2 while carrying the banana to the plate: <place, banana> first.
  Scene s = table_scene();
  ASSERT_EQ(run(s, {{"approach", "banana"}, {"grasp", "banana"}, {"move_together", "plate"}}), "");
  const AtomicPlan p = plan(network_of(s), "get a cup of water");
  ASSERT_TRUE(p.ok) << p.status;
  ASSERT_FALSE(p.actions.empty());
  EXPECT_EQ(text(p.actions[0]), "<place, banana>");
  EXPECT_EQ(run(s, p.actions), "");
  EXPECT_EQ(s.support["banana"], "plate");
  // Replanning the same task from mid-sequence continues it instead of starting over.
  Scene m = table_scene();
  ASSERT_EQ(run(m, {{"approach", "kettle"}, {"grasp", "kettle"}}), "");
  EXPECT_EQ(text(plan(network_of(m), "get a cup of water").actions), "<move_together, cup>, <pour_into, cup>, <move_together, table>, <place, kettle>");
}

TEST(Atomic, TheUnseenTasksUseTheSameRules) {
  Scene s = table_scene();
  s.things.push_back(Thing{"lid", "silver", 0.25, 5000, false, "", false});
  s.support["lid"] = "kettle";
  s.thing("cup")->content = "water";
  s.thing("kettle")->content.clear();
  const AtomicPlan p = plan(network_of(s), "pour water into kettle");
  ASSERT_TRUE(p.ok) << p.status;
  EXPECT_EQ(text(p.actions),
            "<approach, lid>, <grasp, lid>, <move_together, table>, <place, lid>, <approach, cup>, <grasp, cup>, <move_together, kettle>, "
            "<pour_into, kettle>, <move_together, table>, <place, cup>");
  EXPECT_EQ(p.actions, annotate(s, 8));
}

TEST(Atomic, BadInputIsAStatus) {
  Scene s = table_scene();
  EXPECT_EQ(plan(network_of(s), "put orange into bowl").status, "there is no orange in the scene");
  EXPECT_EQ(plan(network_of(s), "pour water into plate").status, "plate is not a container to pour into");
  s.thing("kettle")->content.clear();
  EXPECT_EQ(plan(network_of(s), "get a cup of water").status, "no container with water to pour into cup");
  SemanticNetwork n = network_of(table_scene());
  n.relations.push_back({"gripper", "holding", "unicorn"});
  EXPECT_EQ(plan(n, "wash the bowl").status, "the gripper holds unicorn, which is not in the network");
  EXPECT_THROW(network_from_json("{\"attributes\": [[\"a\", \"b\"]], \"relations\": []}", "n.json"), std::runtime_error);
  EXPECT_THROW(network_from_json("{\"attributes\": [[\"a\", \"b\", 1e400]], \"relations\": []}", "n.json"), std::runtime_error);  // fuzz_scene_json
}

TEST(Atomic, GeneratedSamplesAgreeWithTheAnnotationAndReachTheGoal) {
  int total = 0, exact = 0, reached = 0;
  for (int task = 1; task <= 8; ++task) {
    for (bool interference : {false, true}) {
      const auto samples = generate_samples(task, 40, 7, interference);
      EXPECT_EQ(samples.size(), 40u) << "task " << task << (interference ? " with interference" : "");
      for (const auto& smp : samples) {
        const AtomicPlan p = plan(network_of(smp.scene), smp.instruction);
        ++total;
        exact += p.ok && p.actions == smp.expected;
        reached += p.ok && reaches_goal(smp.scene, smp.instruction, p.actions);
        EXPECT_EQ(text(p.actions), text(smp.expected)) << "task " << smp.task << " '" << smp.instruction << "' after " << smp.interference << ": " << p.status;
      }
    }
  }
  EXPECT_EQ(reached, total);
  EXPECT_GE(exact, total * 99 / 100);
}

TEST(AtomicStages, PlannerReplansOnSceneChangesAndTaskSwitches) {
  Scene s = table_scene();
  sgflow::testing::StageHarness h("type: planner.atomic\nsync: any\n");
  h.feed("network", network_message(network_of(s)));
  h.feed("instruction", msg::Text{"get a cup of water"});
  // The scene changes: the banana is dropped into the cup.
  s.support["banana"] = "cup";
  h.feed("network", network_message(network_of(s)));
  h.feed("instruction", msg::Text{"put orange into bowl"});
  h.run();
  const auto plans = h.values<msg::StepPlan>("plan");
  ASSERT_EQ(plans.size(), 3u);
  EXPECT_TRUE(plans[0].found);
  EXPECT_EQ(plans[0].steps.front(), "approach(kettle)");
  EXPECT_TRUE(plans[1].found);
  EXPECT_EQ(plans[1].steps.front(), "approach(banana)");  // out of the cup first
  EXPECT_FALSE(plans[2].found);
  EXPECT_EQ(plans[0].code, msg::PlanStatus::kPlanOk);
  EXPECT_EQ(plans[2].code, msg::PlanStatus::kUnsolvable);
  EXPECT_EQ(plans[2].status, "there is no orange in the scene");

  sgflow::testing::StageHarness bad("type: planner.atomic\nsync: any\n");
  msg::SemanticNetwork garbage;
  garbage.json = "[1, 2]";
  bad.feed("network", garbage);
  EXPECT_EQ(bad.run().outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(bad.result().error.find("the network input: no 'attributes' list"), std::string::npos) << bad.result().error;
}
