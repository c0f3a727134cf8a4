// Scheduler tests, every one run with 1..8 workers: order, sync policies, queue policies,
// backpressure, end-of-stream, feedback loops, error propagation, stop requests, determinism.
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <numeric>
#include <sstream>
#include <thread>

using namespace sgflow;
using sgflow::test::Collector;

class Scheduler : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override { Collector::instance().clear(); }
  RunResult run(const std::string& yaml, std::unique_ptr<Pipeline>* keep = nullptr) {
    auto p = Pipeline::from_string(yaml, "<test>", test::test_registry());
    RunResult r = p->run(test::options_with(GetParam()));
    if (keep) *keep = std::move(p);
    return r;
  }
};

std::string worker_count_name(const ::testing::TestParamInfo<int>& param) { return "threads" + std::to_string(param.param); }
INSTANTIATE_TEST_SUITE_P(Workers, Scheduler, ::testing::Range(1, 9), worker_count_name);

TEST_P(Scheduler, ChainKeepsOrderAndLosesNothing) {
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 2000}}
  x: {type: core.affine, params: {scale: 3, offset: 1}, inputs: {in: n.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: x.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  const auto v = Collector::instance().ints("out");
  ASSERT_EQ(v.size(), 2000u);
  for (std::size_t i = 0; i < v.size(); ++i) ASSERT_EQ(v[i], 3 * static_cast<std::int64_t>(i) + 1);
  const auto packets = Collector::instance().get("out");
  for (std::size_t i = 0; i < packets.size(); ++i) ASSERT_EQ(packets[i].header.sequence, i);
  EXPECT_EQ(r.stage("x")->messages_in, 2000u);
  EXPECT_EQ(r.stage("x")->messages_out, 2000u);
  EXPECT_EQ(r.stage("c")->dropped, 0u);
}

TEST_P(Scheduler, SyncAllJoinsMessagesOfOneSequence) {
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 1000}}
  a: {type: core.affine, params: {scale: 2}, inputs: {in: n.out}}
  b: {type: core.affine, params: {offset: 7}, inputs: {in: n.out}}
  s: {type: core.sum, sync: all, inputs: {a: a.out, b: b.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: s.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  const auto v = Collector::instance().ints("out");
  ASSERT_EQ(v.size(), 1000u);
  for (std::size_t i = 0; i < v.size(); ++i) ASSERT_EQ(v[i], 3 * static_cast<std::int64_t>(i) + 7);
}

TEST_P(Scheduler, SyncAllDropsMessagesThatCanNeverBeMatched) {
  // Branch a keeps even sequence numbers only; the odd ones on b can never be matched.
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 1000}}
  a: {type: core.throttle, params: {keep_every: 2}, inputs: {in: n.out}}
  b: {type: core.affine, inputs: {in: n.out}}
  s: {type: core.sum, sync: all, inputs: {a: a.out, b: b.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: s.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  const auto packets = Collector::instance().get("out");
  ASSERT_EQ(packets.size(), 500u);
  for (std::size_t i = 0; i < packets.size(); ++i) {
    ASSERT_EQ(packets[i].header.sequence, 2 * i);
    ASSERT_EQ(packets[i].as<msg::Int>()->value, static_cast<std::int64_t>(4 * i));
  }
  EXPECT_EQ(r.stage("s")->dropped, 500u);
}

TEST_P(Scheduler, SyncLatestCombinesTheNewestOfEachInput) {
  auto r = run(R"(
stages:
  a: {type: core.counter, params: {count: 300, start: 1}}
  b: {type: core.counter, params: {count: 50, start: 1000, step: 1000}}
  s: {type: core.sum, sync: latest, inputs: {a: a.out, b: b.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: s.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  const auto v = Collector::instance().ints("out");
  // Every message is consumed exactly once; a firing consumes one, or two when it is the first of both.
  EXPECT_EQ(r.stage("s")->messages_in, 350u);
  EXPECT_EQ(r.stage("s")->dropped, 0u);
  EXPECT_GE(v.size(), 349u);
  EXPECT_LE(v.size(), 350u);
  EXPECT_EQ(v.back(), 300 + 50000);
  for (auto x : v) {
    const auto a = x % 1000, b = x / 1000;
    ASSERT_GE(a, 1);
    ASSERT_LE(a, 300);
    ASSERT_GE(b, 1);
    ASSERT_LE(b, 50);
  }
}

TEST_P(Scheduler, SyncAnyFiresOnEveryMessageFeedbackIncluded) {
  // A loop whose only traffic after the first message is feedback: under sync: any every feedback
  // message fires the merge; under sync: latest it would fire once (on a) and the loop would stall.
  auto r = run(R"(
stages:
  a: {type: core.counter, params: {count: 1, start: 5}}
  m: {type: test.merge, sync: any, inputs: {a: a.out, b: {from: d.out, feedback: true}}}
  d: {type: test.countdown, inputs: {in: m.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: m.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(Collector::instance().ints("out"), (std::vector<std::int64_t>{5, 4, 3, 2, 1, 0}));
}

TEST_P(Scheduler, SyncAnyFiresBeforeEveryInputHasHadAMessage) {
  auto r = run(R"(
stages:
  a: {type: core.counter, params: {count: 3, start: 1}}
  z: {type: core.counter, params: {count: 1, start: 0}}
  never: {type: test.countdown, inputs: {in: z.out}}
  m: {type: test.merge, sync: any, inputs: {a: a.out, b: never.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: m.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(Collector::instance().ints("out"), (std::vector<std::int64_t>{1, 2, 3}));
}

TEST_P(Scheduler, BlockIsLosslessAndBackpressureBoundsTheQueue) {
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 400}}
  slow: {type: core.delay, params: {sleep_us: 50}, inputs: {in: {from: n.out, policy: block, depth: 4}}}
  c: {type: test.collect, params: {key: out}, inputs: {in: slow.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(Collector::instance().size("out"), 400u);
  EXPECT_EQ(r.stage("slow")->dropped, 0u);
  EXPECT_LE(r.stage("slow")->queue_high_water, 4u);  // the source was held back, not buffered
}

TEST_P(Scheduler, DropOldestKeepsTheNewestAndCountsDrops) {
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 300}}
  slow: {type: core.delay, params: {sleep_us: 200}, inputs: {in: {from: n.out, policy: drop_oldest, depth: 2}}}
  c: {type: test.collect, params: {key: out}, inputs: {in: slow.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  const auto packets = Collector::instance().get("out");
  EXPECT_EQ(packets.size() + r.stage("slow")->dropped, 300u);
  if (GetParam() > 1) {
    EXPECT_GT(r.stage("slow")->dropped, 0u);  // one worker runs producer and consumer in turn: no overflow
  }
  EXPECT_LE(r.stage("slow")->queue_high_water, 2u);
  for (std::size_t i = 1; i < packets.size(); ++i) ASSERT_GT(packets[i].header.sequence, packets[i - 1].header.sequence);
  EXPECT_EQ(packets.back().header.sequence, 299u);
}

TEST_P(Scheduler, LatestPolicyKeepsOnlyTheNewest) {
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 300}}
  slow: {type: core.delay, params: {sleep_us: 200}, inputs: {in: {from: n.out, policy: latest}}}
  c: {type: test.collect, params: {key: out}, inputs: {in: slow.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  const auto packets = Collector::instance().get("out");
  EXPECT_EQ(packets.size() + r.stage("slow")->dropped, 300u);
  EXPECT_LE(r.stage("slow")->queue_high_water, 1u);
  EXPECT_EQ(packets.back().header.sequence, 299u);
}

TEST_P(Scheduler, EndOfStreamDrainsADiamondOfUnequalBranches) {
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 200}}
  fast: {type: core.affine, inputs: {in: n.out}}
  slow: {type: core.delay, params: {sleep_us: 20}, inputs: {in: n.out}}
  join: {type: core.sum, inputs: {a: fast.out, b: slow.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: join.out}}
  c2: {type: test.collect, params: {key: fast}, inputs: {in: fast.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(Collector::instance().size("out"), 200u);
  EXPECT_EQ(Collector::instance().size("fast"), 200u);
  for (const auto& s : r.stages) EXPECT_GT(s.fired, 0u) << s.id;
}

TEST_P(Scheduler, FeedbackEdgeClosesARunningSum) {
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 500, start: 1}}
  sum: {type: core.sum, inputs: {a: n.out, b: {from: sum.out, feedback: true}}}
  c: {type: test.collect, params: {key: out}, inputs: {in: sum.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  const auto v = Collector::instance().ints("out");
  ASSERT_EQ(v.size(), 500u);
  for (std::size_t i = 0; i < v.size(); ++i) ASSERT_EQ(v[i], static_cast<std::int64_t>((i + 1) * (i + 2) / 2));
}

TEST_P(Scheduler, FeedbackDrivenSourceRunsAPingPongLoop) {
  auto r = run(R"(
stages:
  ping: {type: test.ping, params: {count: 300}, inputs: {ack: {from: pong.out, feedback: true}}}
  pong: {type: core.affine, inputs: {in: ping.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: pong.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(Collector::instance().size("out"), 300u);
}

TEST_P(Scheduler, ALoopWaitingForFeedbackThatCannotComeEnds) {
  // ping never returns stop: once nothing can move, the engine ends it and the graph drains.
  auto r = run(R"(
stages:
  ping: {type: test.ping, params: {count: 50, stop: false}, inputs: {ack: {from: pong.out, feedback: true}}}
  pong: {type: core.affine, inputs: {in: ping.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: pong.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(Collector::instance().size("out"), 50u);
}

TEST_P(Scheduler, AnErrorStopsTheGraphNamingStagePortAndSequence) {
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 1000}}
  boom: {type: core.fail, params: {fail_at: 42}, inputs: {in: n.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: boom.out}}
)");
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_EQ(r.exit_code(), 1);
  EXPECT_NE(r.error.find("stage 'boom' (core.fail)"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("input 'in'"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("sequence 42"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("failed on purpose"), std::string::npos) << r.error;
  EXPECT_LE(Collector::instance().size("out"), 42u);
  EXPECT_LT(r.stage("n")->messages_out, 1000u);  // the source was stopped
}

TEST_P(Scheduler, AnExceptionInProcessIsAnErrorToo) {
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 100}}
  boom: {type: core.fail, params: {fail_at: 3, mode: throw}, inputs: {in: n.out}}
  c: {type: test.collect, inputs: {in: boom.out}}
)");
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("exception: core.fail: thrown on purpose"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("sequence 3"), std::string::npos) << r.error;
}

TEST_P(Scheduler, OnErrorSkipCountsAndContinues) {
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 100}}
  boom: {type: core.fail, params: {fail_at: 10, mode: throw}, on_error: skip, inputs: {in: n.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: boom.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(Collector::instance().size("out"), 99u);
  EXPECT_EQ(r.stage("boom")->errors, 1u);
}

TEST_P(Scheduler, AFailedOpenFailsTheRunBeforeAnythingFires) {
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 100}}
  boom: {type: core.fail, params: {fail_in_open: true}, inputs: {in: n.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: boom.out}}
)");
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("stage 'boom' (core.fail): open failed"), std::string::npos) << r.error;
  EXPECT_EQ(r.stage("n")->fired, 0u);
}

TEST_P(Scheduler, RequestStopStopsSourcesAndDrains) {
  auto pipeline = Pipeline::from_string(R"(
stages:
  n: {type: core.counter, params: {count: 0, rate_hz: 20000}}
  x: {type: core.delay, params: {sleep_us: 10}, inputs: {in: n.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: x.out}}
)",
                                        "<test>", test::test_registry());
  std::thread stopper([&] {
    while (Collector::instance().size("out") < 100) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    pipeline->request_stop();
  });
  RunResult r = pipeline->run(test::options_with(GetParam()));
  stopper.join();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kInterrupted);
  EXPECT_EQ(r.exit_code(), 130);
  // Drained: everything the source emitted reached the sink.
  EXPECT_EQ(r.stage("n")->messages_out, Collector::instance().size("out"));
  EXPECT_GE(Collector::instance().size("out"), 100u);
}

// Issue 20: a stop requested before run() (a SIGINT between loading and running) used to be dropped,
// and the graph ran to its end.
TEST_P(Scheduler, AStopBeforeRunEndsTheRunBeforeAnythingFires) {
  auto pipeline = Pipeline::from_string(R"(
stages:
  n: {type: core.counter, params: {count: 0}}
  c: {type: test.collect, params: {key: out}, inputs: {in: n.out}}
)",
                                        "<test>", test::test_registry());
  pipeline->request_stop();
  RunResult r = pipeline->run(test::options_with(GetParam()));
  EXPECT_EQ(r.outcome, RunResult::Outcome::kInterrupted) << r.error;
  EXPECT_FALSE(r.abandoned);
  EXPECT_EQ(r.stage("n")->fired, 0u);
  EXPECT_EQ(Collector::instance().size("out"), 0u);
  // The stop counted for that run only: the next run goes to its end.
  auto bounded = Pipeline::from_string("stages:\n  n: {type: core.counter, params: {count: 5}}\n"
                                       "  c: {type: test.collect, params: {key: again}, inputs: {in: n.out}}\n",
                                       "<test>", test::test_registry());
  bounded->request_stop();
  EXPECT_EQ(bounded->run(test::options_with(GetParam())).outcome, RunResult::Outcome::kInterrupted);
  EXPECT_EQ(bounded->run(test::options_with(GetParam())).outcome, RunResult::Outcome::kCompleted);
  EXPECT_EQ(Collector::instance().size("again"), 5u);
}

TEST_P(Scheduler, TwoStopsBeforeRunAbandon) {
  auto pipeline = Pipeline::from_string("stages:\n  n: {type: core.counter, params: {count: 0}}\n"
                                        "  c: {type: test.collect, params: {key: out}, inputs: {in: n.out}}\n",
                                        "<test>", test::test_registry());
  pipeline->request_stop();
  pipeline->request_stop();
  RunResult r = pipeline->run(test::options_with(GetParam()));
  EXPECT_EQ(r.outcome, RunResult::Outcome::kInterrupted) << r.error;
  EXPECT_TRUE(r.abandoned);
  EXPECT_EQ(r.exit_code(), 130);
}

// Issue 20: a stop while the stages are being opened (Scheduler::request_stop returned early when the
// workers did not run yet): the stages after the one opening are not opened, nothing fires.
TEST_P(Scheduler, AStopWhileOpeningEndsTheRunWithoutFiring) {
  test::GatedOpenStage::opening = false;
  test::GatedOpenStage::gate_open = false;
  auto pipeline = Pipeline::from_string(R"(
stages:
  n: {type: core.counter, params: {count: 0}}
  slow: {type: test.gated_open, inputs: {in: n.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: slow.out}}
)",
                                        "<test>", test::test_registry());
  std::thread stopper([&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!test::GatedOpenStage::opening.load() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    pipeline->request_stop();
    test::GatedOpenStage::gate_open = true;
  });
  RunResult r = pipeline->run(test::options_with(GetParam()));
  stopper.join();
  ASSERT_TRUE(test::GatedOpenStage::opening.load());
  EXPECT_EQ(r.outcome, RunResult::Outcome::kInterrupted) << r.error;
  EXPECT_EQ(r.stage("n")->fired, 0u);
  EXPECT_EQ(r.stage("c")->fired, 0u);
}

TEST_P(Scheduler, ReentrantStagesOverlapAndLoseNothing) {
  test::ReentrantStage::max_active = 0;
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 200}}
  o: {type: test.overlap, inputs: {in: n.out}}
  c: {type: test.collect, params: {key: out}, inputs: {in: o.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(Collector::instance().size("out"), 200u);
  if (GetParam() >= 3) {
    EXPECT_GT(test::ReentrantStage::max_active.load(), 1);
  }
  if (GetParam() == 1) {
    EXPECT_EQ(test::ReentrantStage::max_active.load(), 1);
  }
}

// Issue 21: a reentrant stage's firings end in random order, but its outputs leave in sequence order, so
// the sync: all join behind it matches every one; on_error: skip and end-of-stream lose nothing. The
// same graph run deterministically (one worker, the stage not reentrant) is the reference.
TEST_P(Scheduler, AReentrantStagesOutputsLeaveInSequenceOrder) {
  for (const int fail_every : {0, 7}) {
    for (const int seed : {1, 2, 3}) {
      const std::string yaml = R"(
stages:
  n: {type: core.counter, params: {count: 300}}
  j: {type: test.jitter, on_error: skip, params: {max_us: 300, seed: )" + std::to_string(seed) + ", fail_every: " + std::to_string(fail_every) + R"(}, inputs: {in: n.out}}
  b: {type: core.affine, params: {offset: 1}, inputs: {in: n.out}}
  s: {type: core.sum, sync: all, inputs: {a: j.out, b: b.out}}
  c: {type: test.collect, params: {key: joined}, inputs: {in: s.out}}
  d: {type: test.collect, params: {key: direct}, inputs: {in: j.out}}
)";
      Collector::instance().clear();
      auto reference = Pipeline::from_string(yaml, "<test>", test::test_registry());
      RunOptions det = test::options_with(1);
      det.deterministic = true;
      const RunResult rr = reference->run(det);
      ASSERT_EQ(rr.outcome, RunResult::Outcome::kCompleted) << rr.error;
      const auto want_joined = Collector::instance().ints("joined");
      const auto want_direct = Collector::instance().ints("direct");
      const std::size_t skipped = fail_every ? 300 / fail_every : 0;
      ASSERT_EQ(want_direct.size(), 300 - skipped);
      ASSERT_EQ(want_joined.size(), 300 - skipped);

      Collector::instance().clear();
      const RunResult r = run(yaml);
      ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
      EXPECT_EQ(Collector::instance().ints("direct"), want_direct) << "seed " << seed << " fail_every " << fail_every;
      EXPECT_EQ(Collector::instance().ints("joined"), want_joined) << "seed " << seed << " fail_every " << fail_every;
      const auto packets = Collector::instance().get("direct");
      for (std::size_t i = 1; i < packets.size(); ++i) ASSERT_LT(packets[i - 1].header.sequence, packets[i].header.sequence);
      EXPECT_EQ(r.stage("j")->errors, skipped);
      EXPECT_EQ(r.stage("s")->dropped, skipped);  // only b's messages whose a was skipped
      EXPECT_EQ(r.stage("c")->dropped + r.stage("d")->dropped, 0u);
    }
  }
}

// Issue 21: a reentrant source (sim.tabletop) keeps its state in the order of Context::firing(), which is
// the order its outputs leave in: with any number of workers it emits 0, 1, 2, ... with its calls
// overlapping and loses nothing at its stop. In a loop, a call that found nothing to do and waits must not
// stall the source when a later call took the feedback and goes on (only the latest call's wait stands).
TEST_P(Scheduler, AReentrantSourcesCallsTakeTurnsAndItsOutputsLeaveInOrder) {
  test::TurnSource::max_active = 0;
  auto r = run(R"(
stages:
  t: {type: test.turns, params: {count: 400, max_us: 200}}
  c: {type: test.collect, params: {key: out}, inputs: {in: t.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  std::vector<std::int64_t> want(400);
  for (std::size_t i = 0; i < want.size(); ++i) want[i] = static_cast<std::int64_t>(i);
  EXPECT_EQ(Collector::instance().ints("out"), want);
  if (GetParam() >= 2) {
    EXPECT_GT(test::TurnSource::max_active.load(), 1);
  }
  if (GetParam() == 1) {
    EXPECT_EQ(test::TurnSource::max_active.load(), 1);
  }
}

TEST_P(Scheduler, AReentrantFeedbackDrivenSourceRunsItsLoopToTheEnd) {
  for (int round = 0; round < 5; ++round) {
    Collector::instance().clear();
    auto r = run(R"(
stages:
  t: {type: test.turns, params: {count: 200, max_us: 50, ping: true, burst: 4}, inputs: {ack: {from: pong.out, feedback: true}}}
  pong: {type: core.affine, inputs: {in: t.last}}
  c: {type: test.collect, params: {key: out}, inputs: {in: t.out}}
)");
    ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
    std::vector<std::int64_t> want(200);
    for (std::size_t i = 0; i < want.size(); ++i) want[i] = static_cast<std::int64_t>(i);
    ASSERT_EQ(Collector::instance().ints("out"), want) << "round " << round;
  }
}

TEST_P(Scheduler, SlowStagesOnParallelBranchesRunConcurrently) {
  test::BusyStage::max_active = 0;
  auto r = run(R"(
stages:
  n: {type: core.counter, params: {count: 60}}
  left: {type: test.busy, inputs: {in: n.out}}
  right: {type: test.busy, inputs: {in: n.out}}
  c1: {type: test.collect, params: {key: l}, inputs: {in: left.out}}
  c2: {type: test.collect, params: {key: r}, inputs: {in: right.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(Collector::instance().size("l"), 60u);
  EXPECT_EQ(Collector::instance().size("r"), 60u);
  if (GetParam() >= 2) {
    EXPECT_EQ(test::BusyStage::max_active.load(), 2);  // slow stages are handed to other workers
  } else {
    EXPECT_EQ(test::BusyStage::max_active.load(), 1);
  }
}

TEST_P(Scheduler, HeavyWorkStaysOnAWorkerThatHasNothingElseToDo) {
  // A heavy stage (30 us a firing) made ready by a worker with nothing else queued runs on that worker,
  // where its input is still in the cache, not on another core (README, "Over DDS": a 4 MiB message
  // handed to the other core doubled its serialization). Nothing else in this loop is ready meanwhile.
  test::WhereStage::forget();
  auto r = run(R"(
stages:
  ping: {type: test.ping, params: {count: 200}, inputs: {ack: {from: far.out, feedback: true}}}
  near: {type: test.where, params: {key: near}, inputs: {in: ping.out}}
  far: {type: test.where, params: {key: far, spin_us: 30}, inputs: {in: near.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  std::lock_guard lock(test::WhereStage::mutex);
  auto& near = test::WhereStage::thread_of["near"];
  auto& far = test::WhereStage::thread_of["far"];
  ASSERT_EQ(near.size(), 200u);
  ASSERT_EQ(far.size(), 200u);
  int elsewhere = 0;
  for (std::int64_t v = 20; v < 200; ++v) elsewhere += near.at(v) != far.at(v) ? 1 : 0;  // once its mean says heavy
  EXPECT_EQ(elsewhere, 0) << "of 180 heavy firings, " << elsewhere << " ran on another worker than the one that made them ready";
}

TEST_P(Scheduler, WorkFromOutsideGoesToTheWorkerThatParkedLast) {
  // Messages handed over one at a time by an outside thread (a DDS listener) wake the most recently
  // parked worker, so one stream keeps to one core. Woken in turn, as by one shared condition variable,
  // two workers took alternate 1 MiB messages of a DDS ping-pong, and the round trip was 1.5x raw Fast
  // DDS's (README, "Over DDS").
  if (GetParam() == 1) GTEST_SKIP() << "one worker: there is no other worker to wake";
  test::WhereStage::forget();
  auto r = run(R"(
stages:
  feed: {type: test.outside, params: {count: 60, gap_us: 2000}}
  at: {type: test.where, params: {key: at}, inputs: {in: feed.out}}
)");
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  std::lock_guard lock(test::WhereStage::mutex);
  const auto& at = test::WhereStage::thread_of["at"];
  ASSERT_EQ(at.size(), 60u);
  int moved = 0;
  std::string where;
  for (std::int64_t v = 10; v < 60; ++v) {  // after the workers have all started and parked
    if (at.at(v) == at.at(v - 1)) continue;
    ++moved;
    where += " " + std::to_string(v);
  }
  // Woken in turn, every one of the 50 moves. Some may move on a loaded machine, where the worker that
  // ran a value can be preempted for the whole gap before it parks again.
  EXPECT_LE(moved, 10) << "of 50 hand-overs, " << moved << " went to another worker than the previous one (values" << where << ")";
}

TEST(SchedulerDeterminism, DeterministicRunsGiveIdenticalOutputs) {
  const std::string yaml = R"(
stages:
  a: {type: core.counter, params: {count: 300, start: 1}}
  b: {type: core.counter, params: {count: 120, start: 1000, step: 1000}}
  s: {type: core.sum, sync: latest, inputs: {a: a.out, b: b.out}}
  t: {type: core.sum, inputs: {a: s.out, b: {from: t.out, feedback: true}}}
  c: {type: test.collect, params: {key: out}, inputs: {in: t.out}}
)";
  std::vector<std::int64_t> first;
  for (int run = 0; run < 3; ++run) {
    Collector::instance().clear();
    auto p = Pipeline::from_string(yaml, "<test>", test::test_registry());
    RunOptions o;
    o.deterministic = true;
    o.threads = 8;  // ignored: deterministic means one worker
    o.quiet = true;
    auto r = p->run(o);
    ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
    EXPECT_EQ(r.threads, 1);
    const auto v = Collector::instance().ints("out");
    if (run == 0) first = v;
    else EXPECT_EQ(v, first);
  }
  EXPECT_FALSE(first.empty());
}

TEST(SchedulerTrace, TraceFileHoldsOneCompleteEventPerFiring) {
  Collector::instance().clear();
  const auto dir = test::temp_dir("trace");
  auto p = Pipeline::from_string(R"(
stages:
  n: {type: core.counter, params: {count: 25}}
  c: {type: test.collect, inputs: {in: n.out}}
)",
                                 "<test>", test::test_registry());
  RunOptions o = test::options_with(2);
  o.trace_path = (dir / "trace.json").string();
  auto r = p->run(o);
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted);
  std::ifstream in(o.trace_path);
  std::stringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  EXPECT_EQ(text.rfind("{\"displayTimeUnit\":\"ns\",\"traceEvents\":[", 0), 0u);
  std::size_t events = 0;
  const std::string firing = "\"cat\":\"stage\",\"ph\":\"X\"";  // the lifecycle slices are X events too
  for (std::size_t at = text.find(firing); at != std::string::npos; at = text.find(firing, at + 1)) ++events;
  EXPECT_EQ(events, r.stage("n")->fired + r.stage("c")->fired);
  std::filesystem::remove_all(dir);
}

// A stage that runs a pipeline of its own in process(): the inner run's stages must not be queued on
// the outer run's worker (a thread-local of the outer scheduler), which waits in process() meanwhile.
class NestedRunStage : public Stage {
 public:
  static constexpr Input<msg::Int> kIn{"in"};
  static constexpr Output<msg::Int> kOut{"out"};
  static Contract contract() {
    Contract c("test: runs an inner counter pipeline per message and emits how many it counted");
    c.input(kIn, "triggers");
    c.output(kOut, "messages the inner run's sink received");
    return c;
  }
  Status process(Context& ctx) override {
    auto registry = PluginRegistry::with_defaults();
    sgflow::testing::Collector inner;
    inner.install(*registry, "inner.collect");
    const std::int64_t n = 5 + ctx.get(kIn)->value;
    auto p = Pipeline::from_string("stages:\n  a: {type: core.counter, params: {count: " + std::to_string(n) +
                                       "}}\n  b: {type: core.affine, inputs: {in: a.out}}\n  c: {type: inner.collect, params: {key: k}, inputs: {in: b.out}}\n",
                                   "<inner>", registry);
    RunOptions o;
    o.threads = 2;
    o.quiet = true;
    const auto r = p->run(o);
    if (r.outcome != RunResult::Outcome::kCompleted) return Status::error(r.error);
    ctx.emit(kOut, msg::Int{static_cast<std::int64_t>(inner.size("k"))});
    return Status::ok();
  }
};

TEST(SchedulerNesting, APipelineRunFromInsideAStageCompletes) {
  for (int threads : {1, 2, 4}) {
    Collector::instance().clear();
    auto registry = test::test_registry();
    registry->add_stage(stage_type<NestedRunStage>("test.nested"));
    auto p = Pipeline::from_string(R"(
stages:
  n: {type: core.counter, params: {count: 4}}
  run: {type: test.nested, inputs: {in: n.out}}
  c: {type: test.collect, params: {key: counts}, inputs: {in: run.out}}
)", "<test>", registry);
    const auto r = p->run(test::options_with(threads));
    ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
    EXPECT_EQ(Collector::instance().ints("counts"), (std::vector<std::int64_t>{5, 6, 7, 8})) << threads << " workers";
  }
}
