// The judge of Table I (goal_check.hpp) on hand-made final states of the task scenes: the goal's own
// relations pass, a swapped stack, the opposite relation, a missing relation or a missing object fail,
// and same-class objects may stand in for one another.
#include "goal_check.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

using namespace sgflow;

namespace {

const std::string kScenes = std::string(SGFLOW_SOURCE_DIR) + "/examples/scenes/tabletop/";

msg::UnifiedSceneGraph graph(const std::vector<std::pair<std::string, std::string>>& nodes,
                             const std::vector<std::vector<std::string>>& edges) {
  msg::UnifiedSceneGraph g;
  for (const auto& [name, cls] : nodes) {
    msg::SceneNode n;
    n.name = name;
    n.class_name = cls;
    g.nodes.push_back(n);
  }
  for (const auto& e : edges) {
    msg::Triplet x;
    x.subject = e[0];
    x.relation = e[1];
    x.object = e[2];
    g.edges.push_back(x);
  }
  return g;
}

}  // namespace

TEST(GoalCheck, TheGoalsRelationsPassAndTheOppositeOrAMissingOneFails) {
  const auto scene = tabletop::load_scene(kScenes + "task1_stack_multi.yaml");
  ASSERT_EQ(scene.task.goal.size(), 2u);  // red_block_1 on blue_block_1, red_block_2 on blue_block_2
  const std::vector<std::pair<std::string, std::string>> blocks = {
      {"red_block_1", "red_block"}, {"red_block_2", "red_block"}, {"blue_block_1", "blue_block"}, {"blue_block_2", "blue_block"}};
  EXPECT_TRUE(tools::goal_done(scene, graph(blocks, {{"red_block_1", "on", "blue_block_1"}, {"red_block_2", "on", "blue_block_2"}})));
  // Same-class objects stand in for one another: each red block on some blue block.
  EXPECT_TRUE(tools::goal_done(scene, graph(blocks, {{"red_block_1", "on", "blue_block_2"}, {"red_block_2", "on", "blue_block_1"}})));
  // The stack the other way up (the opposite action), one block left beside, or both reds on one blue.
  EXPECT_FALSE(tools::goal_done(scene, graph(blocks, {{"blue_block_1", "on", "red_block_1"}, {"blue_block_2", "on", "red_block_2"}})));
  EXPECT_FALSE(tools::goal_done(scene, graph(blocks, {{"red_block_1", "on", "blue_block_1"}, {"red_block_2", "next_to", "blue_block_2"}})));
  EXPECT_FALSE(tools::goal_done(scene, graph(blocks, {{"red_block_1", "on", "blue_block_1"}, {"red_block_2", "on", "red_block_1"}})));
  EXPECT_FALSE(tools::goal_done(scene, graph(blocks, {{"red_block_1", "on", "blue_block_1"}})));
  EXPECT_FALSE(tools::goal_done(scene, graph(blocks, {})));
}

TEST(GoalCheck, AnObjectMissingFromTheWorldFailsTheGoal) {
  const auto scene = tabletop::load_scene(kScenes + "task3_microwave.yaml");
  ASSERT_FALSE(scene.task.goal.empty());
  std::vector<std::pair<std::string, std::string>> nodes;
  std::vector<std::vector<std::string>> edges;
  for (const auto& g : scene.task.goal) {
    for (const auto* n : {&g.subject, &g.object}) nodes.emplace_back(*n, n->substr(0, n->rfind('_')));
    edges.push_back({g.subject, g.relation, g.object});
  }
  EXPECT_TRUE(tools::goal_done(scene, graph(nodes, edges)));
  auto without = graph({nodes.begin() + 1, nodes.end()}, {});  // the goal's subject is gone
  EXPECT_FALSE(tools::goal_done(scene, without));
}
