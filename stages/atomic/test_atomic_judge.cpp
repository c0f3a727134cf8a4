// The generated samples' judge (judge/atomic_judge.cpp): it agrees with the simulator's own goal check on
// every generated sample's plan and on perturbed plans, and it fails a swapped step, the opposite action
// and a missing step; its goal file's errors name the JSON path.
#include "atomic.hpp"
#include "judge_glue.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

using namespace sgflow::atomic;

namespace {

const generated_judge::Goals& goals() {
  static const generated_judge::Goals g = generated_judge::load(std::string(SGFLOW_SOURCE_DIR) + "/stages/atomic/judge/data/atomic_goals.json");
  return g;
}

}  // namespace

TEST(AtomicJudge, AgreesWithTheSimulatorsGoalCheckOnPlansAndPerturbedPlans) {
  int plans = 0, perturbed = 0, failed_perturbed = 0;
  for (int task = 1; task <= 8; ++task) {
    for (bool interference : {false, true}) {
      for (const Sample& smp : generate_samples(task, 25, 3, interference)) {
        const AtomicPlan p = plan(network_of(smp.scene), smp.instruction);
        ASSERT_TRUE(p.ok) << smp.instruction << ": " << p.status;
        const auto unmet = judge_plan(goals(), smp.task, smp.scene, p.actions);
        EXPECT_EQ(unmet.empty(), reaches_goal(smp.scene, smp.instruction, p.actions)) << smp.instruction << ": " << (unmet.empty() ? "" : unmet.front());
        ++plans;
        // Every plan without one of its steps, and with two neighbours swapped.
        for (std::size_t k = 0; k < p.actions.size(); ++k) {
          std::vector<Action> cut = p.actions;
          cut.erase(cut.begin() + static_cast<long>(k));
          const bool judge_ok = judge_plan(goals(), smp.task, smp.scene, cut).empty();
          EXPECT_EQ(judge_ok, reaches_goal(smp.scene, smp.instruction, cut)) << smp.instruction << " without step " << k + 1;
          ++perturbed;
          failed_perturbed += !judge_ok;
          if (k + 1 < p.actions.size() && !(p.actions[k] == p.actions[k + 1])) {
            std::vector<Action> swapped = p.actions;
            std::swap(swapped[k], swapped[k + 1]);
            const bool judge_swapped = judge_plan(goals(), smp.task, smp.scene, swapped).empty();
            EXPECT_EQ(judge_swapped, reaches_goal(smp.scene, smp.instruction, swapped)) << smp.instruction << " with steps " << k + 1 << ", " << k + 2 << " swapped";
            ++perturbed;
            failed_perturbed += !judge_swapped;
          }
        }
      }
    }
  }
  EXPECT_EQ(plans, 400);
  // Nearly every perturbation breaks the plan (a few steps are redundant after interference).
  EXPECT_GT(failed_perturbed, perturbed * 9 / 10) << failed_perturbed << " of " << perturbed;
}

TEST(AtomicJudge, FailsASwappedStepTheOppositeActionAndAMissingStep) {
  Scene s;
  for (const auto& [id, x] : std::vector<std::pair<std::string, double>>{{"plate", -0.3}, {"bowl", 0.0}, {"banana", 0.3}}) {
    Thing t;
    t.id = id;
    t.x = x;
    t.container = id == "bowl";
    t.color = "yellow";
    s.things.push_back(t);
    s.support[id] = "table";
  }
  const AtomicPlan p = plan(network_of(s), "put banana onto plate");
  ASSERT_TRUE(p.ok) << p.status;
  ASSERT_EQ(text(p.actions), "<approach, banana>, <grasp, banana>, <move_together, plate>, <place, banana>");
  EXPECT_TRUE(judge_plan(goals(), 4, s, p.actions).empty());
  // Swapped: grasp before approach is infeasible.
  std::vector<Action> swapped = p.actions;
  std::swap(swapped[0], swapped[1]);
  EXPECT_EQ(judge_plan(goals(), 4, s, swapped).at(0).rfind("step 1 <grasp, banana>: ", 0), 0u);
  // The opposite destination: into the bowl instead of onto the plate.
  std::vector<Action> opposite = p.actions;
  opposite[2] = {"move_together", "bowl"};
  EXPECT_EQ(judge_plan(goals(), 4, s, opposite), std::vector<std::string>{"banana.on is 'bowl', the goal says 'plate'"});
  // Missing the last step: the banana is still in the hand.
  std::vector<Action> missing(p.actions.begin(), p.actions.end() - 1);
  const auto m = judge_plan(goals(), 4, s, missing);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0], "banana.on is '', the goal says 'plate'");
  EXPECT_EQ(m[1], "the gripper holds 'banana', the goal says ''");
}

TEST(AtomicJudge, ABadGoalFileIsRefusedWithItsJsonPath) {
  const auto file = std::filesystem::temp_directory_path() / "sgflow_atomic_goals_bad.json";
  std::ofstream(file) << R"({"tasks": {"1": [{"every": "fruit", "property": "colour", "value": "red"}]}})";
  try {
    (void)generated_judge::load(file.string());
    ADD_FAILURE() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("tasks.1[0]: property 'colour' (things: on, content, clean; the gripper: holding)"), std::string::npos) << e.what();
  }
  std::ofstream(file) << R"({"tasks": {"one": [{"subject": "cup", "property": "content", "value": "water"}]}})";
  EXPECT_THROW((void)generated_judge::load(file.string()), std::runtime_error);
  std::filesystem::remove(file);
  EXPECT_EQ(generated_judge::unmet(goals(), 9, {}), std::vector<std::string>{"the goal file defines no task #9"});
}
