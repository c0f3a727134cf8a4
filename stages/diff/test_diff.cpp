// The diff: tensors, wrong results and fail reasons, grounding by class and position, and the stage.
#include "diff.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>

using namespace sgflow;

namespace {

msg::SceneNode node(const std::string& name, const std::string& cls, double x, double y, std::uint32_t id = 0) {
  msg::SceneNode n;
  n.name = name;
  n.class_name = cls;
  n.position = {x, y, 0.0};
  n.id = id;
  return n;
}

msg::Expectation expect_kiwi_in_microwave() {
  msg::Expectation ex;
  ex.step = 2;
  ex.subtask = 2;
  ex.expected = {{"kiwi_1", "in", "microwave_1", 1.0}};
  ex.objects = {node("kiwi_1", "kiwi", 0.36, 0.24), node("microwave_1", "microwave", 0.78, -0.2), node("lemon_1", "lemon", 0.52, 0.36)};
  ex.moved = "kiwi_1";
  ex.moved_to = {0.78, -0.2, 0.0};
  return ex;
}

bool has(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

}  // namespace

TEST(Diff, AnObjectOnInsteadOfInIsAWrongResultAndAFailReason) {
  msg::UnifiedSceneGraph g;
  g.step = 2;
  // G* names its nodes by its own count; the diff grounds them by class and position.
  g.nodes = {node("microwave_3", "microwave", 0.79, -0.21, 7), node("kiwi_4", "kiwi", 0.78, -0.19, 9), node("lemon_2", "lemon", 0.52, 0.36, 3)};
  g.edges = {{"kiwi_4", "on", "microwave_3", 0.9}, {"lemon_2", "next_to", "kiwi_4", 0.8}};
  const msg::ValidationReport r = diff::validate(expect_kiwi_in_microwave(), g);
  EXPECT_FALSE(r.success);
  ASSERT_EQ(r.wrong_results.size(), 1u);
  EXPECT_EQ(r.wrong_results[0].relation, "on");
  ASSERT_EQ(r.fail_reasons.size(), 1u);
  EXPECT_EQ(r.fail_reasons[0].relation, "in");
  EXPECT_TRUE(has(r.sentences, "kiwi_1 is on microwave_1 (wrong result)"));
  EXPECT_TRUE(has(r.sentences, "kiwi_1 is not in microwave_1 (fail reason)"));
  // D = E - O: +1 and -1 entries over the shared axes; the unrelated lemon relation is not compared.
  ASSERT_EQ(r.difference.entries.size(), 2u);
  int plus = 0, minus = 0;
  for (const auto& e : r.difference.entries) (e.value > 0 ? plus : minus)++;
  EXPECT_EQ(plus, 1);
  EXPECT_EQ(minus, 1);
  // The grounded objects carry G*'s positions and ids, the observed relations the plan's names.
  EXPECT_EQ(r.objects[0].id, 9u);
  EXPECT_NEAR(r.objects[0].position.x, 0.78, 1e-9);
  ASSERT_EQ(r.observed.size(), 2u);
  EXPECT_EQ(r.observed[0].subject, "kiwi_1");
  EXPECT_EQ(r.observed[1].object, "kiwi_1");
}

TEST(Diff, TheExpectedRelationObservedIsASuccess) {
  msg::UnifiedSceneGraph g;
  g.nodes = {node("microwave_1", "microwave", 0.78, -0.2), node("kiwi_1", "kiwi", 0.77, -0.2), node("lemon_1", "lemon", 0.52, 0.36)};
  g.edges = {{"kiwi_1", "in", "microwave_1", 0.95}, {"lemon_1", "next_to", "microwave_1", 0.7}};
  const auto r = diff::validate(expect_kiwi_in_microwave(), g);
  EXPECT_TRUE(r.success);
  EXPECT_TRUE(r.sentences.empty());
}

TEST(Diff, AnObjectThatWasNotFoundMakesItsRelationsFailReasons) {
  msg::UnifiedSceneGraph g;
  g.nodes = {node("microwave_1", "microwave", 0.78, -0.2), node("lemon_1", "lemon", 0.52, 0.36)};
  const auto r = diff::validate(expect_kiwi_in_microwave(), g);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.missing, (std::vector<std::string>{"kiwi_1"}));
  EXPECT_TRUE(has(r.sentences, "kiwi_1 was not found in the scene graph"));
  EXPECT_EQ(r.fail_reasons.size(), 1u);
}

TEST(Diff, SameClassObjectsAreReassociatedByNearestPosition) {
  // Two red blocks swapped their G* names between sweeps; the one that moved is found where it went.
  msg::Expectation ex;
  ex.expected = {{"red_block_1", "on", "blue_block_1", 1.0}};
  ex.objects = {node("red_block_1", "red_block", 0.40, 0.20), node("red_block_2", "red_block", 0.63, 0.30), node("blue_block_1", "blue_block", 0.50, -0.12)};
  ex.moved = "red_block_1";
  ex.moved_to = {0.50, -0.12, 0.0};
  msg::UnifiedSceneGraph g;
  g.nodes = {node("red_block_1", "red_block", 0.63, 0.30), node("red_block_2", "red_block", 0.50, -0.12), node("blue_block_1", "blue_block", 0.50, -0.12)};
  g.edges = {{"red_block_2", "on", "blue_block_1", 0.9}};
  const auto r = diff::validate(ex, g);
  EXPECT_TRUE(r.success) << (r.sentences.empty() ? "" : r.sentences[0]);
}

TEST(Diff, StaysSparseOnTenThousandNodes) {
  msg::Expectation ex;
  msg::UnifiedSceneGraph g;
  for (int i = 0; i < 10000; ++i) {
    const std::string cls = "class" + std::to_string(i % 100);
    g.nodes.push_back(node(cls + "_" + std::to_string(i), cls, i * 0.01, 0));
    if (i > 0) g.edges.push_back({g.nodes[static_cast<std::size_t>(i)].name, "next_to", g.nodes[static_cast<std::size_t>(i - 1)].name, 1.0});
    if (i % 100 == 0) ex.objects.push_back(g.nodes.back());
  }
  for (std::size_t k = 1; k < ex.objects.size(); ++k) ex.expected.push_back({ex.objects[k].name, "next_to", ex.objects[k - 1].name, 1.0});
  const auto r = diff::validate(ex, g);
  // Consecutive sampled nodes are 100 apart, so none of the expected relations is observed.
  EXPECT_EQ(r.fail_reasons.size(), ex.expected.size());
  EXPECT_TRUE(r.wrong_results.empty());
  EXPECT_LE(r.difference.entries.size(), ex.expected.size());
}

TEST(DiffStage, ValidatesEachExpectationAgainstTheGraphOfItsStep) {
  sgflow::testing::StageHarness h("type: diff.validate\nsync: any\n");
  msg::UnifiedSceneGraph g0, g2;
  g0.step = 0;
  g0.nodes = {node("microwave_1", "microwave", 0.78, -0.2), node("kiwi_1", "kiwi", 0.36, 0.24)};
  g2.step = 2;
  g2.nodes = {node("microwave_1", "microwave", 0.78, -0.2), node("kiwi_1", "kiwi", 0.78, -0.2)};
  g2.edges = {{"kiwi_1", "in", "microwave_1", 0.9}};
  h.feed("graph", g0);
  h.feed("graph", g2);
  h.feed("expected", expect_kiwi_in_microwave());
  auto ex0 = expect_kiwi_in_microwave();
  ex0.step = 0;  // validated against the first sweep: the kiwi is not in yet
  h.feed("expected", ex0);
  h.run();
  const auto reports = h.values<msg::ValidationReport>("report");
  ASSERT_EQ(reports.size(), 2u);
  EXPECT_TRUE(reports[0].success);
  EXPECT_FALSE(reports[1].success);
}

TEST(Diff, AnObjectThatFellFarAwayIsStillTheOneOfItsClass) {
  msg::UnifiedSceneGraph g;
  g.nodes = {node("microwave_1", "microwave", 0.78, -0.2), node("kiwi_1", "kiwi", 0.30, -0.45), node("lemon_1", "lemon", 0.52, 0.36)};
  const auto r = diff::validate(expect_kiwi_in_microwave(), g);
  EXPECT_TRUE(r.missing.empty());
  EXPECT_NEAR(r.objects[0].position.y, -0.45, 1e-9);
  EXPECT_EQ(r.fail_reasons.size(), 1u);
  diff::Options strict;
  strict.reassociate_far = false;
  EXPECT_EQ(diff::validate(expect_kiwi_in_microwave(), g, strict).missing, (std::vector<std::string>{"kiwi_1"}));
}

TEST(Diff, NextToIsSymmetric) {
  msg::Expectation ex;
  ex.expected = {{"bowl_1", "next_to", "box_1", 1.0}};
  ex.objects = {node("bowl_1", "bowl", 0.72, 0.0), node("box_1", "box", 0.72, 0.27)};
  msg::UnifiedSceneGraph g;
  g.nodes = ex.objects;
  g.edges = {{"box_1", "next_to", "bowl_1", 0.9}};
  const auto r = diff::validate(ex, g);
  EXPECT_TRUE(r.success) << (r.sentences.empty() ? "" : r.sentences[0]);
}
