// The reference of Table III (failure_check.hpp) on hand-made states: a sub-task that worked reports
// nothing, a misplaced or dropped object gives its fail reason and wrong result, identities follow the
// simulator's objects (not names or where they are after the action), and the diff's report is read in
// the same form.
#include "failure_check.hpp"

#include <gtest/gtest.h>

#include <string>
#include <tuple>
#include <vector>

using namespace sgflow;

namespace {

struct Node {
  std::string name, cls;
  double x, y;
};

msg::Triplet triplet(const std::vector<std::string>& e) {
  msg::Triplet t;
  t.subject = e[0];
  t.relation = e[1];
  t.object = e[2];
  return t;
}

msg::UnifiedSceneGraph graph(const std::vector<Node>& nodes, const std::vector<std::vector<std::string>>& edges = {}) {
  msg::UnifiedSceneGraph g;
  for (const auto& n : nodes) {
    msg::SceneNode s;
    s.name = n.name;
    s.class_name = n.cls;
    s.position.x = n.x;
    s.position.y = n.y;
    s.position.z = 0.8;
    g.nodes.push_back(s);
  }
  for (const auto& e : edges) g.edges.push_back(triplet(e));
  return g;
}

msg::Expectation expectation(const std::vector<Node>& objects, const std::vector<std::vector<std::string>>& expected) {
  msg::Expectation ex;
  ex.objects = graph(objects).nodes;
  for (const auto& e : expected) ex.expected.push_back(triplet(e));
  return ex;
}

}  // namespace

TEST(FailureCheck, ASubTaskThatWorkedHasNoFailureAndAMisplacedOneItsReasonAndWrongResult) {
  // Plan names and simulator names differ on purpose: only classes and positions bind them.
  const auto ex = expectation({{"red_block_1", "red_block", 0.30, 0.10}, {"blue_block_1", "blue_block", 0.50, -0.10}},
                              {{"red_block_1", "on", "blue_block_1"}});
  const auto before = graph({{"r", "red_block", 0.31, 0.11}, {"b", "blue_block", 0.50, -0.09}, {"g", "green_block", 0.7, 0.3}});
  EXPECT_TRUE(tools::true_failures(ex, before, graph({}, {{"r", "on", "b"}, {"g", "next_to", "b"}})).empty());

  // Put beside instead of on: the expected relation fails and next_to (written in alphabetical order,
  // whichever way the simulator wrote it) is a wrong result. The green block's next_to is not about a
  // pair the expectation names.
  const auto key = tools::true_failures(ex, before, graph({}, {{"b", "next_to", "r"}, {"g", "next_to", "b"}}));
  EXPECT_EQ(key, (tools::FailureKey{"+red_block_1 on blue_block_1", "-blue_block_1 next_to red_block_1"}));
}

TEST(FailureCheck, TheOppositeStackIsAFailureBothWays) {
  const auto ex = expectation({{"red_block_1", "red_block", 0.30, 0.10}, {"blue_block_1", "blue_block", 0.50, -0.10}},
                              {{"red_block_1", "on", "blue_block_1"}});
  const auto before = graph({{"r", "red_block", 0.30, 0.10}, {"b", "blue_block", 0.50, -0.10}});
  EXPECT_EQ(tools::true_failures(ex, before, graph({}, {{"b", "on", "r"}, {"r", "under", "b"}})),
            (tools::FailureKey{"+red_block_1 on blue_block_1", "-blue_block_1 on red_block_1", "-red_block_1 under blue_block_1"}));
}

TEST(FailureCheck, IdentitiesFollowTheSimulatorsObjectsNotTheirNamesOrWhereTheyEndUp) {
  // Two kiwis: the plan's kiwi_1 is the simulator's kiwi_2 (the one at x = 0.2), and it is the one put
  // in the bowl. The plan's kiwi_2 stays on the table.
  const auto ex = expectation({{"kiwi_1", "kiwi", 0.20, 0.0}, {"kiwi_2", "kiwi", 0.40, 0.0}, {"bowl_1", "bowl", 0.6, 0.3}},
                              {{"kiwi_1", "in", "bowl_1"}});
  const auto before = graph({{"kiwi_1", "kiwi", 0.41, 0.01}, {"kiwi_2", "kiwi", 0.21, -0.01}, {"bowl_9", "bowl", 0.6, 0.3}});
  EXPECT_TRUE(tools::true_failures(ex, before, graph({}, {{"kiwi_2", "in", "bowl_9"}})).empty());
  // The other kiwi in the bowl is a failure of the plan's kiwi_1 (and kiwi_2's relation is about a pair
  // the expectation does not name).
  EXPECT_EQ(tools::true_failures(ex, before, graph({}, {{"kiwi_1", "in", "bowl_9"}})), (tools::FailureKey{"+kiwi_1 in bowl_1"}));
  // Dropped far from everything: still the same kiwi, now in nothing.
  EXPECT_EQ(tools::true_failures(ex, before, graph({{"kiwi_2", "kiwi", 1.5, 0.9}})), (tools::FailureKey{"+kiwi_1 in bowl_1"}));
}

TEST(FailureCheck, WhatTheWorldActedOnBindsBeforeWhereThePlanObjectWasSeen) {
  // The plan's kiwi_1 was last seen nearer the simulator's kiwi_1, but the world resolved the action's
  // kiwi_1 to its kiwi_2: that is the kiwi the sub-task is about.
  const auto ex = expectation({{"kiwi_1", "kiwi", 0.20, 0.0}, {"kiwi_2", "kiwi", 0.40, 0.0}, {"bowl_1", "bowl", 0.6, 0.3}},
                              {{"kiwi_1", "in", "bowl_1"}});
  const auto before = graph({{"kiwi_1", "kiwi", 0.21, 0.0}, {"kiwi_2", "kiwi", 0.39, 0.0}, {"bowl_9", "bowl", 0.6, 0.3}});
  msg::ActionResult r;
  r.arguments = {"kiwi_1", "bowl_1"};
  r.resolved = {"kiwi_2", "bowl_9"};
  tools::Bindings acted_on;
  tools::add_bindings(r, acted_on);
  EXPECT_EQ(acted_on, (tools::Bindings{{"bowl_1", "bowl_9"}, {"kiwi_1", "kiwi_2"}}));
  EXPECT_TRUE(tools::true_failures(ex, before, graph({}, {{"kiwi_2", "in", "bowl_9"}}), acted_on).empty());
  EXPECT_EQ(tools::true_failures(ex, before, graph({}, {{"kiwi_1", "in", "bowl_9"}}), acted_on), (tools::FailureKey{"+kiwi_1 in bowl_1"}));
  // Without the world's word the nearer kiwi would be taken.
  EXPECT_TRUE(tools::true_failures(ex, before, graph({}, {{"kiwi_1", "in", "bowl_9"}})).empty());

  // "table" and a result the world did not resolve bind nothing.
  msg::ActionResult to_table;
  to_table.arguments = {"kiwi_2", "table"};
  to_table.resolved = {"kiwi_1", "table"};
  msg::ActionResult refused;
  refused.arguments = {"bowl_1"};
  tools::Bindings more;
  tools::add_bindings(to_table, more);
  tools::add_bindings(refused, more);
  EXPECT_EQ(more, (tools::Bindings{{"kiwi_2", "kiwi_1"}}));
  // A later action on the same object under another name (perception had split it): the newer name
  // binds it, the older one no longer does.
  msg::ActionResult renamed;
  renamed.arguments = {"kiwi_5"};
  renamed.resolved = {"kiwi_1"};
  tools::add_bindings(renamed, more);
  EXPECT_EQ(more, (tools::Bindings{{"kiwi_5", "kiwi_1"}}));
}

TEST(FailureCheck, APlanObjectWithNothingOfItsClassToBindFailsItsRelations) {
  const auto ex = expectation({{"apple_1", "apple", 0.3, 0.0}, {"apple_2", "apple", 0.5, 0.0}, {"plate_1", "plate", 0.6, 0.2}},
                              {{"apple_1", "on", "plate_1"}, {"apple_2", "on", "plate_1"}});
  // One apple in the world: the nearer plan object (apple_2, 1 cm) binds it, apple_1 fails.
  const auto before = graph({{"a", "apple", 0.51, 0.0}, {"p", "plate", 0.6, 0.2}});
  EXPECT_EQ(tools::true_failures(ex, before, graph({}, {{"a", "on", "p"}})), (tools::FailureKey{"+apple_1 on plate_1"}));
}

TEST(FailureCheck, TheDiffsReportReadsInTheSameForm) {
  msg::ValidationReport r;
  r.wrong_results.push_back(triplet({"red_block_1", "next_to", "blue_block_1"}));
  r.fail_reasons.push_back(triplet({"red_block_1", "on", "blue_block_1"}));
  EXPECT_EQ(tools::failure_key(r), (tools::FailureKey{"+red_block_1 on blue_block_1", "-blue_block_1 next_to red_block_1"}));
  EXPECT_TRUE(tools::failure_key(msg::ValidationReport{}).empty());
}
