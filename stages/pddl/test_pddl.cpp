// The PDDL core: parsing with positioned errors, grounding by reachability, the search and the lifted
// plan validator.
#include "pddl.hpp"
#include "search.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

using namespace sgflow::pddl;
namespace {

const char* kBlocks = R"(
(define (domain blocks)
  (:requirements :typing :negative-preconditions)
  (:types block)
  (:predicates (on ?a - block ?b - block) (ontable ?a - block) (clear ?a - block) (holding ?a - block) (handfull))
  (:action pick
    :parameters (?a - block)
    :precondition (and (ontable ?a) (clear ?a) (not (handfull)))
    :effect (and (holding ?a) (handfull) (not (ontable ?a)) (not (clear ?a))))
  (:action unstack
    :parameters (?a - block ?b - block)
    :precondition (and (on ?a ?b) (clear ?a) (not (handfull)))
    :effect (and (holding ?a) (handfull) (clear ?b) (not (on ?a ?b)) (not (clear ?a))))
  (:action putdown
    :parameters (?a - block)
    :precondition (holding ?a)
    :effect (and (ontable ?a) (clear ?a) (not (handfull)) (not (holding ?a))))
  (:action stack
    :parameters (?a - block ?b - block)
    :precondition (and (holding ?a) (clear ?b) (not (= ?a ?b)))
    :effect (and (on ?a ?b) (clear ?a) (not (handfull)) (not (holding ?a)) (not (clear ?b)))))
)";

// Sussman's anomaly: c on a; goal a on b on c.
const char* kSussman = R"(
(define (problem sussman) (:domain blocks)
  (:objects a b c - block)
  (:init (on c a) (ontable a) (ontable b) (clear c) (clear b))
  (:goal (and (on a b) (on b c))))
)";

std::string shared_data(const std::string& rel) { return std::string(SGFLOW_SOURCE_DIR) + "/../shared/data/" + rel; }

}  // namespace

TEST(Pddl, SolvesSussmansAnomalyOptimallyAndTheValidatorAgrees) {
  const Domain d = parse_domain(kBlocks, "blocks.pddl");
  const Problem p = parse_problem(d, kSussman, "sussman.pddl");
  const PlanOutcome r = plan(d, p);
  ASSERT_EQ(r.status, SearchStatus::kSolved) << r.reason;
  EXPECT_EQ(r.plan.size(), 6u);  // unstack c a, putdown c, pick b, stack b c, pick a, stack a b
  EXPECT_EQ(validate_plan(d, p, r.plan), "");
  // Dropping the first step breaks the plan at its first action.
  std::vector<Step> broken(r.plan.begin() + 1, r.plan.end());
  EXPECT_NE(validate_plan(d, p, broken).find("step 1"), std::string::npos);
}

TEST(Pddl, GroundsByReachabilityNotByEnumeration) {
  const Domain d = parse_domain(kBlocks, "blocks.pddl");
  const Problem p = parse_problem(d, kSussman, "sussman.pddl");
  const GroundTask t = ground(d, p);
  // Every ground action has its positive preconditions reachable, and no (stack a a).
  for (const auto& a : t.actions) {
    const Step s = t.step(d, p, a);
    if (s.action == "stack") {
      EXPECT_NE(s.arguments[0], s.arguments[1]);
    }
  }
  EXPECT_LT(t.actions.size(), 3u + 9u + 3u + 9u);  // fewer than every typed tuple
  EXPECT_GT(t.actions.size(), 0u);
}

TEST(Pddl, ReportsUnsolvableAndUnreachableGoalsAsStatuses) {
  const Domain d = parse_domain(kBlocks, "blocks.pddl");
  // A goal no action can make true: (handfull) while a is on a? Use on a a: stack forbids it.
  const Problem p = parse_problem(d, R"((define (problem x) (:domain blocks) (:objects a - block) (:init (ontable a) (clear a)) (:goal (on a a))))", "x.pddl");
  const PlanOutcome r = plan(d, p);
  EXPECT_EQ(r.status, SearchStatus::kUnsolvable);
  EXPECT_NE(r.reason.find("(on a a)"), std::string::npos) << r.reason;
  // Reachable in the relaxation but not really: a on b and b on a.
  const Problem q = parse_problem(d, R"((define (problem y) (:domain blocks) (:objects a b - block) (:init (ontable a) (ontable b) (clear a) (clear b))
     (:goal (and (on a b) (on b a)))))", "y.pddl");
  SearchOptions o;
  o.time_limit_s = 5;
  const PlanOutcome s = plan(d, q, o);
  EXPECT_EQ(s.status, SearchStatus::kUnsolvable) << s.reason;
}

TEST(Pddl, MalformedFilesAreRefusedWithFileLineAndColumn) {
  auto error_of = [](const std::string& text) {
    try {
      parse_domain(text, "bad.pddl");
    } catch (const PddlError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of("(define (domain d)\n  (:predicates (p ?x))\n  (:action a :parameters (?x) :precondition (q ?x) :effect (p ?x)))"),
            "bad.pddl:3:46: unknown predicate 'q'");
  EXPECT_NE(error_of("(define (domain d)\n  (:predicates (p ?x)").find("bad.pddl:2:3: '(' is never closed"), std::string::npos);
  EXPECT_NE(error_of("(define (domain d) (:requirements :fluents))").find("bad.pddl:1:35: requirement :fluents is not supported"), std::string::npos);
  EXPECT_NE(error_of("").find("bad.pddl:1:1: empty file"), std::string::npos);
  // Found by fuzz_pddl: 100 000 nested '(' overflowed the stack of the recursive reader; lists nested
  // deeper than kMaxPddlNesting are an error at the first one too deep, while 200 levels still read.
  EXPECT_EQ(error_of(std::string(100000, '(')), "bad.pddl:1:257: lists nested deeper than 256");
  const std::string allowed = error_of("(define (domain d) (:predicates (p)) (:action a :parameters () :precondition " +
                                       std::string(200, '(') + "and" + std::string(200, ')') + " :effect (p)))");
  EXPECT_EQ(allowed.find("nested deeper"), std::string::npos) << allowed;
  const Domain d = parse_domain(kBlocks, "blocks.pddl");
  try {
    parse_problem(d, "(define (problem p) (:domain other) (:objects a - block) (:init) (:goal (clear a)))", "p.pddl");
    FAIL() << "a problem for another domain was accepted";
  } catch (const PddlError& e) {
    EXPECT_NE(std::string(e.what()).find("p.pddl:1:30: problem is for domain 'other'"), std::string::npos) << e.what();
  }
  try {
    parse_problem(d, "(define (problem p) (:domain blocks)\n (:objects a - block)\n (:init (clear z))\n (:goal (clear a)))", "p.pddl");
    FAIL();
  } catch (const PddlError& e) {
    EXPECT_NE(std::string(e.what()).find("p.pddl:3:16: unknown object 'z'"), std::string::npos) << e.what();
  }
}

TEST(Pddl, SolvesATaskographyProblemAndTheLiftedValidatorAccepts) {
  const std::string dom = shared_data("taskography/taskographyv2tiny1.pddl");
  if (!std::filesystem::exists(dom)) GTEST_SKIP() << "../shared/data/taskography is absent (a clone without the shared data)";
  const Domain d = load_domain(dom);
  const Problem p = load_problem(d, shared_data("taskography/taskographyv2tiny1/problem2.pddl"));
  SearchOptions o;
  o.time_limit_s = 30;
  const PlanOutcome r = plan(d, p, o);
  ASSERT_EQ(r.status, SearchStatus::kSolved) << r.reason;
  EXPECT_EQ(validate_plan(d, p, r.plan), "");
  EXPECT_GT(r.actions, 1000u);
}


TEST(Pddl, AnActionWhoseOnlyPreconditionIsNegativeIsFoundByBothHeuristicViews) {
  // open's precondition is (not (opened ?b)) after the static has-door is compiled away: a regression for
  // the relaxation that ignores complement preconditions, which must still fire it.
  const Domain d = load_domain(std::string(SGFLOW_SOURCE_DIR) + "/examples/domains/tabletop.pddl");
  const Problem p = parse_problem(d, R"((define (problem p) (:domain tabletop) (:objects kiwi_1 microwave_1 - thing)
    (:init (movable kiwi_1) (on kiwi_1 table) (support microwave_1) (container microwave_1) (has-door microwave_1))
    (:goal (in kiwi_1 microwave_1))))", "p.pddl");
  const PlanOutcome r = plan(d, p);
  ASSERT_EQ(r.status, SearchStatus::kSolved) << r.reason;
  EXPECT_EQ(r.plan.size(), 2u);
  EXPECT_EQ(r.plan[0].action, "open");
}

TEST(Pddl, GroundingRefusesAPredicateWiderThanItsBindingBuffers) {
  // The grounder unifies through fixed buffers of 32 arguments: a wider predicate is refused by name, not
  // written past them.
  std::string params, args;
  for (int k = 0; k < 33; ++k) {
    params += " ?v" + std::to_string(k) + " - t";
    args += " o";
  }
  const std::string domain = "(define (domain wide) (:requirements :typing) (:types t) (:predicates (p" + params + ") (q))\n"
                             "  (:action a :parameters (?x - t) :precondition (q) :effect (q)))";
  const std::string problem = "(define (problem w) (:domain wide) (:objects o - t) (:init (q)) (:goal (q)))";
  const Domain d = parse_domain(domain, "wide.pddl");
  const Problem p = parse_problem(d, problem, "w.pddl");
  try {
    ground(d, p);
    FAIL() << "grounded";
  } catch (const PddlError& e) {
    EXPECT_NE(std::string(e.what()).find("predicate 'p' has more than 32 arguments"), std::string::npos) << e.what();
  }
}

namespace {

// A corridor of four rooms; the item lies in r0, the closed box stands in r3, the agent starts in r1.
const char* kCorridor = R"(
(define (domain corridor)
  (:requirements :typing :negative-preconditions)
  (:types room item box)
  (:predicates (at ?r - room) (link ?a - room ?b - room) (item_in ?i - item ?r - room) (box_in ?b - box ?r - room)
               (holding ?i - item) (handfull) (opened ?b - box) (inside ?i - item ?b - box))
  (:action move :parameters (?a - room ?b - room)
    :precondition (and (at ?a) (link ?a ?b)) :effect (and (at ?b) (not (at ?a))))
  (:action open :parameters (?b - box ?r - room)
    :precondition (and (at ?r) (box_in ?b ?r) (not (opened ?b))) :effect (opened ?b))
  (:action pick :parameters (?i - item ?r - room)
    :precondition (and (at ?r) (item_in ?i ?r) (not (handfull))) :effect (and (holding ?i) (handfull) (not (item_in ?i ?r))))
  (:action put :parameters (?i - item ?b - box ?r - room)
    :precondition (and (at ?r) (box_in ?b ?r) (opened ?b) (holding ?i))
    :effect (and (inside ?i ?b) (not (holding ?i)) (not (handfull)))))
)";
const char* kCorridorProblem = R"(
(define (problem fetch) (:domain corridor)
  (:objects r0 r1 r2 r3 - room apple - item crate - box)
  (:init (at r1) (link r0 r1) (link r1 r0) (link r1 r2) (link r2 r1) (link r2 r3) (link r3 r2) (item_in apple r0) (box_in crate r3))
  (:goal (inside apple crate)))
)";

std::vector<int> ground_plan(const Domain& d, const Problem& p, const GroundTask& t, const std::vector<std::string>& steps) {
  std::vector<int> plan;
  for (const auto& text : steps) {
    int found = -1;
    for (std::size_t a = 0; a < t.actions.size(); ++a) {
      if (step_text(t.step(d, p, t.actions[a])) == text) found = static_cast<int>(a);
    }
    EXPECT_GE(found, 0) << text;
    plan.push_back(found);
  }
  return plan;
}

}  // namespace

TEST(Pddl, ShorteningMovesAnEarlyActionLateAndCutsTheLoopItLeaves) {
  const Domain d = parse_domain(kCorridor, "corridor.pddl");
  const Problem p = parse_problem(d, kCorridorProblem, "fetch.pddl");
  const GroundTask t = ground(d, p);
  // Opens the box first: a walk to r3 and back that no single action's removal shortens.
  const std::vector<int> detour = ground_plan(d, p, t,
                                              {"(move r1 r2)", "(move r2 r3)", "(open crate r3)", "(move r3 r2)", "(move r2 r1)", "(move r1 r0)",
                                               "(pick apple r0)", "(move r0 r1)", "(move r1 r2)", "(move r2 r3)", "(put apple crate r3)"});
  ASSERT_TRUE(simulate(t, detour));
  EXPECT_EQ(eliminate_redundant(t, detour).size(), 11u);
  const std::vector<int> shorter = shorten(t, detour);
  EXPECT_EQ(shorter.size(), 7u);  // to r0, pick, to r3, open, put
  std::vector<Step> steps;
  for (int a : shorter) steps.push_back(t.step(d, p, t.actions[static_cast<std::size_t>(a)]));
  EXPECT_EQ(validate_plan(d, p, steps), "");
  // The optimal search agrees on the length (the default search finds 7 on this small task by itself).
  SearchOptions optimal;
  optimal.algorithm = SearchOptions::Algorithm::kOptimal;
  const PlanOutcome best = plan(d, p, optimal);
  ASSERT_EQ(best.status, SearchStatus::kSolved) << best.reason;
  EXPECT_EQ(best.plan.size(), 7u);
  EXPECT_EQ(plan(d, p).plan.size(), 7u);
}

TEST(Pddl, ShorteningCutsARevisitedStateAndKeepsAnOptimalPlan) {
  const Domain d = parse_domain(kCorridor, "corridor.pddl");
  const Problem p = parse_problem(d, kCorridorProblem, "fetch.pddl");
  const GroundTask t = ground(d, p);
  const std::vector<int> optimal = ground_plan(d, p, t, {"(move r1 r0)", "(pick apple r0)", "(move r0 r1)", "(move r1 r2)", "(move r2 r3)", "(open crate r3)",
                                                         "(put apple crate r3)"});
  EXPECT_EQ(shorten(t, optimal), optimal);
  // A wander r2 -> r1 -> r2 in the middle returns to a state already visited: cut.
  std::vector<int> wander = optimal;
  const std::vector<int> loop = ground_plan(d, p, t, {"(move r2 r1)", "(move r1 r2)"});
  wander.insert(wander.begin() + 4, loop.begin(), loop.end());
  ASSERT_TRUE(simulate(t, wander));
  EXPECT_EQ(shorten(t, wander), optimal);
  // Back to r0 with the apple: the walk returns to two earlier states in turn (after "move r0 r1", then
  // after the pick); the first cut's states must leave the index before the second.
  std::vector<int> back = optimal;
  const std::vector<int> walk = ground_plan(d, p, t, {"(move r2 r1)", "(move r1 r0)", "(move r0 r1)", "(move r1 r2)"});
  back.insert(back.begin() + 4, walk.begin(), walk.end());
  ASSERT_TRUE(simulate(t, back));
  EXPECT_EQ(shorten(t, back), optimal);
}
