// Unified spatial-functional scene graphs (paper 002): spatial edges, the kitchen's ambiguity, the
// state-aware update (pruning, one-to-one propagation, contradictions), prerequisites in plans,
// interactions against log2 of the hypotheses, the ablations, alignment scores, and
// planner.functional through the harness.
#include "functional.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <cmath>

using namespace sgflow;
using namespace sgflow::functional;

namespace {
int ceil_log2(int n) { return static_cast<int>(std::ceil(std::log2(static_cast<double>(n)) - 1e-9)); }
}  // namespace

TEST(Functional, SpatialEdgesFollowPositions) {
  const std::vector<Node> nodes = {{"b1", "burner", "stove", 0, 1, 0.9}, {"b2", "burner", "stove", 0.3, 1, 0.9}, {"b3", "burner", "stove", 0, 1.3, 0.9},
                                   {"cup", "cup", "", 0.01, 1.02, 0.9}, {"tv", "tv", "", 5, 5, 1}};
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
  EXPECT_EQ(g.hypothesis("power_by", "lamp_1")->candidates.size(), 3u);
  EXPECT_EQ(g.source("open_or_close", "fridge_1"), "handle_1");
  EXPECT_EQ(g.node("handle_1")->parent, "fridge_1");  // part-level node
  // The JSON form round-trips.
  EXPECT_EQ(to_json(graph_from_json(to_json(g), "g")), to_json(g));
  EXPECT_THROW(graph_from_json("{\"nodes\": [], \"functional\": [[\"a\", \"adjust\", \"b\"]]}", "g.json"), std::runtime_error);
}

TEST(Functional, TheUpdatePrunesHypothesesAndPropagatesOneToOne) {
  KitchenOptions o;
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
  EXPECT_TRUE(g.hypotheses.size() == 2u);  // the lamp's plug and the TV's remote remain
}

TEST(Functional, ContradictoryObservationsAreAStatus) {
  Kitchen k(KitchenOptions{});
  Graph g = k.perceived();
  const std::string before = to_json(g);
  Observation obs;
  obs.before = k.state();
  obs.after = obs.before;
  obs.steps = {"turn_on(knob_1)", "turn_on(knob_2)"};
  obs.after["burner_3"] = "on";  // two knobs turned on, one burner lit
  const std::string why = update(g, obs);
  EXPECT_NE(why.find("contradictory observation"), std::string::npos) << why;
  EXPECT_EQ(to_json(g), before) << "a contradiction leaves the graph as it was";
  // A broken burner in the world gives the same status from a whole episode, without a crash.
  KitchenOptions o;
  o.broken = "burner_2";
  Kitchen broken(o);
  const Episode ep = run(broken, "turn on burner_2");
  EXPECT_FALSE(ep.success);
  EXPECT_NE(ep.status.find("contradictory observation"), std::string::npos) << ep.status;
}

TEST(Functional, PrerequisitesComeFirst) {
  // The lamp: which plug is its own is found by tests, then it is plugged in (power_by) before it can light.
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    KitchenOptions o;
    o.seed = seed;
    Kitchen k(o);
    const Episode ep = run(k, "turn on the lamp");
    ASSERT_TRUE(ep.success) << ep.status;
    EXPECT_TRUE(ep.needed_prerequisite);
    EXPECT_EQ(ep.plan, (std::vector<std::string>{"press(button_1)", "plug_in(" + k.lamp_plug() + ")"}));  // switched on, then its own plug
    Kitchen m(o);
    const Episode mw = run(m, "start the microwave");
    ASSERT_TRUE(mw.success) << mw.status;
    EXPECT_EQ(mw.plan.back(), "press(button_2)");
  }
}

TEST(Functional, AmbiguityIsResolvedInLog2Interactions) {
  for (int burners : {2, 4, 6}) {
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      KitchenOptions o;
      o.seed = seed;
      o.burners = burners;
      o.remotes = 4;
      for (const char* instruction : {"turn on the front left burner", "turn on the back right burner", "turn on the tv"}) {
        Kitchen k(o);
        const Episode ep = run(k, instruction);
        ASSERT_TRUE(ep.success) << instruction << ": " << ep.status;
        ASSERT_EQ(ep.ambiguities.size(), 1u);
        // Halving is optimal in the worst case: never more than ceil(log2 H) tests, exactly that for a power of two.
        const int h = ep.ambiguities[0].hypotheses;
        EXPECT_LE(ep.ambiguities[0].interactions, ceil_log2(h)) << instruction;
        if ((h & (h - 1)) == 0) {
          EXPECT_EQ(ep.ambiguities[0].interactions, ceil_log2(h)) << instruction;
        }
        EXPECT_DOUBLE_EQ(ep.after.nodes, 1.0);
        EXPECT_DOUBLE_EQ(ep.after.action, 1.0);
        EXPECT_LT(ep.before.nodes, 1.0);
      }
    }
  }
}

TEST(Functional, UnifiedGraphsBeatSpatialOnlyAndFunctionalOnly) {
  int unified = 0, spatial = 0, functional_only = 0, n = 0;
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    KitchenOptions o;
    o.seed = seed;
    for (const char* instruction : {"turn on the front right burner", "turn on the lamp", "turn on the tv"}) {
      ++n;
      Kitchen a(o), b(o), c(o);
      const Episode ep = run(a, instruction, Knowledge::kUnified);
      unified += ep.success;
      EXPECT_TRUE(ep.success) << seed << " " << instruction << ": " << ep.status;
      spatial += run(b, instruction, Knowledge::kSpatialOnly).success;
      functional_only += run(c, instruction, Knowledge::kFunctionalOnly).success;
    }
  }
  EXPECT_EQ(unified, n);
  EXPECT_LT(spatial, n / 2);
  EXPECT_LT(functional_only, n);
}

TEST(Functional, BadInstructionsAreAStatus) {
  Kitchen k(KitchenOptions{});
  EXPECT_EQ(run(k, "fly to the moon").status, "'fly to the moon' names nothing this kitchen can do (a burner, the lamp, the tv, the fridge, the microwave)");
  EXPECT_EQ(run(k, "turn on the burner").status, "which burner? say front or back, and left, middle or right (or its id)");
  EXPECT_EQ(run(k, "turn on the front middle burner").status, "no burner is at the front middle");
  EXPECT_EQ(k.step("turn_on(lamp_1)"), "lamp_1 is not a knob");
}

TEST(Functional, AlignmentScores) {
  Graph p, t;
  p.nodes = {{"burner_1", "burner", "", 0, 0, 0}, {"knob_1", "knob", "", 0, 0, 0}, {"knob_2", "knob", "", 0, 0, 0}};
  t.nodes = {{"burner_1", "burner", "", 0, 0, 0}, {"knob_2", "knob", "", 0, 0, 0}};
  p.functional = {{"knob_1", "adjust", "burner_1"}};
  t.functional = {{"knob_2", "adjust", "burner_1"}};
  const Alignment a = align(p, t, "turn_on(knob_1)", "turn_on(knob_2)");
  EXPECT_NEAR(a.nodes, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(a.edges, 2.0 / 3.0, 1e-12);
  EXPECT_EQ(a.action, 0.0);
}

TEST(FunctionalStages, PlannerLearnsTheWiringOnceAndReportsContradictions) {
  sgflow::testing::StageHarness h("type: planner.functional\nparams: {seed: 3}\n");
  h.feed("instruction", msg::Text{"turn on the front left burner"});
  h.feed("instruction", msg::Text{"turn on the lamp"});
  h.feed("instruction", msg::Text{"turn on the front left burner"});
  h.feed("instruction", msg::Text{"paint the ceiling"});
  h.run();
  const auto plans = h.values<msg::StepPlan>("plan");
  ASSERT_EQ(plans.size(), 4u);
  EXPECT_TRUE(plans[0].found) << plans[0].status;
  EXPECT_EQ(plans[0].rounds, 2u);  // log2 of four knobs
  EXPECT_TRUE(plans[1].found) << plans[1].status;
  EXPECT_TRUE(plans[2].found) << plans[2].status;
  EXPECT_EQ(plans[2].rounds, 0u);  // the knob is known now
  EXPECT_FALSE(plans[3].found);
  EXPECT_EQ(plans[0].code, msg::PlanStatus::kPlanOk);
  EXPECT_EQ(plans[3].code, msg::PlanStatus::kBadInput);  // "paint the ceiling" is not about the kitchen's graph
  const auto graphs = h.values<msg::FunctionalGraph>("graph");
  ASSERT_EQ(graphs.size(), 4u);
  EXPECT_EQ(graphs[0].nodes, graph_from_json(graphs[0].json, "g").nodes.size());
  EXPECT_LT(graph_from_json(graphs[1].json, "g").hypotheses.size(), graph_from_json(graphs[0].json, "g").hypotheses.size());

  sgflow::testing::StageHarness broken("type: planner.functional\nparams: {broken: burner_1}\n");
  broken.feed("instruction", msg::Text{"turn on burner_1"});
  broken.run();
  const auto b = broken.values<msg::StepPlan>("plan");
  ASSERT_EQ(b.size(), 1u);
  EXPECT_FALSE(b[0].found);
  EXPECT_EQ(b[0].code, msg::PlanStatus::kUnsolvable);
  EXPECT_NE(b[0].status.find("contradictory observation"), std::string::npos) << b[0].status;
}
