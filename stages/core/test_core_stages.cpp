// Core stages through the stage harness.
#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

using sgflow::RunResult;
using sgflow::msg::Blob;
using sgflow::msg::Int;
using sgflow::msg::Real;
using sgflow::testing::StageHarness;

namespace {
std::vector<std::int64_t> ints(const StageHarness& h, std::string_view port) {
  std::vector<std::int64_t> out;
  for (const auto& v : h.values<Int>(port)) out.push_back(v.value);
  return out;
}
}  // namespace

TEST(CoreCounter, EmitsCountValuesWithSequenceAndEpisode) {
  StageHarness h("type: core.counter\nparams: {count: 4, start: 5, step: -2, episode: 7}\n");
  ASSERT_EQ(h.run().outcome, RunResult::Outcome::kCompleted);
  EXPECT_EQ(ints(h, "out"), (std::vector<std::int64_t>{5, 3, 1, -1}));
  const auto& packets = h.outputs("out");
  for (std::size_t i = 0; i < packets.size(); ++i) {
    EXPECT_EQ(packets[i].header.sequence, i);
    EXPECT_EQ(packets[i].header.episode, 7u);
    EXPECT_GT(packets[i].header.stamp_ns, 0);
  }
}

TEST(CoreCounter, UnboundedRunsUntilStopped) {
  StageHarness h("type: core.counter\nparams: {count: 0}\n");
  h.stop_after("out", 50);
  EXPECT_EQ(h.run().outcome, RunResult::Outcome::kInterrupted);
  EXPECT_GE(h.outputs("out").size(), 50u);
}

TEST(CoreCounter, RateLimitedSourceIsPaced) {
  StageHarness h("type: core.counter\nparams: {count: 20, rate_hz: 1000}\n");
  sgflow::RunOptions o;
  o.threads = 1;
  o.quiet = true;
  const auto& r = h.run(o);  // not deterministic: delays are honoured
  EXPECT_EQ(h.outputs("out").size(), 20u);
  EXPECT_GE(r.wall_seconds, 0.015);
}

TEST(CorePayload, SharesOneImmutableBuffer) {
  StageHarness h("type: core.payload\nparams: {count: 3, bytes: 4096}\n");
  h.run();
  const auto& p = h.outputs("out");
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p[0].as<Blob>()->bytes.size(), 4096u);
  EXPECT_EQ(p[0].payload.get(), p[2].payload.get());
}

TEST(CoreAffine, MapsValuesAndKeepsHeaders) {
  StageHarness h("type: core.affine\nparams: {scale: 3, offset: -1}\n");
  h.feed("in", Int{1}, 10, 3);
  h.feed("in", Int{2}, 11, 3);
  ASSERT_EQ(h.run().outcome, RunResult::Outcome::kCompleted);
  EXPECT_EQ(ints(h, "out"), (std::vector<std::int64_t>{2, 5}));
  EXPECT_EQ(h.outputs("out")[1].header.sequence, 11u);
  EXPECT_EQ(h.outputs("out")[1].header.episode, 3u);
}

TEST(CoreSum, SyncAllPairsBySequence) {
  StageHarness h("type: core.sum\n");
  for (int i = 0; i < 3; ++i) h.feed("a", Int{i});
  for (int i = 0; i < 3; ++i) h.feed("b", Int{100 * i});
  h.run();
  EXPECT_EQ(ints(h, "out"), (std::vector<std::int64_t>{0, 101, 202}));
}

TEST(CoreSum, SyncLatestCombinesInFeedOrder) {
  StageHarness h("type: core.sum\nsync: latest\n");
  h.feed("a", Int{1});
  h.feed("b", Int{10});
  h.feed("a", Int{2});
  h.feed("a", Int{3});
  h.feed("b", Int{20});
  h.run();
  EXPECT_EQ(ints(h, "out"), (std::vector<std::int64_t>{11, 12, 13, 23}));
}

TEST(CoreSum, OptionalInputLeftOutCountsAsZero) {
  StageHarness h("type: core.sum\n");
  h.feed("a", Int{4});
  h.run();
  EXPECT_EQ(ints(h, "out"), (std::vector<std::int64_t>{4}));
}

TEST(CoreThrottle, KeepsEveryNthAndCountsTheRest) {
  StageHarness h("type: core.throttle\nparams: {keep_every: 3}\n");
  for (int i = 0; i < 10; ++i) h.feed("in", Int{i});
  const auto& r = h.run();
  EXPECT_EQ(ints(h, "out"), (std::vector<std::int64_t>{0, 3, 6, 9}));
  EXPECT_EQ(r.stage("stage")->counters.at("held_back"), 6);
}

TEST(CoreThrottle, MaxRateDropsBursts) {
  StageHarness h("type: core.throttle\nparams: {max_rate_hz: 1}\n");
  for (int i = 0; i < 10; ++i) h.feed("in", Int{i});
  h.run();
  EXPECT_EQ(ints(h, "out"), (std::vector<std::int64_t>{0}));
}

TEST(CoreTee, ForwardsAnyTypeUnchanged) {
  StageHarness h("type: core.tee\n");
  h.feed("in", Blob{{1, 2, 3}});
  h.run();
  ASSERT_EQ(h.outputs("out").size(), 1u);
  EXPECT_EQ(h.outputs("out")[0].as<Blob>()->bytes.size(), 3u);
}

TEST(CoreFail, FailsAtTheGivenSequence) {
  StageHarness h("type: core.fail\nparams: {fail_at: 2}\n");
  for (int i = 0; i < 5; ++i) h.feed("in", Int{i});
  const auto& r = h.run();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("message sequence 2"), std::string::npos) << r.error;
  // on_error: stop aborts: what was forwarded before the failure may still have been queued, and is dropped.
  const auto out = ints(h, "out");
  EXPECT_LE(out.size(), 2u);
  for (std::size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i], static_cast<std::int64_t>(i));
}

TEST(CoreJsonlWriter, WritesOneLinePerMessage) {
  const auto path = std::filesystem::temp_directory_path() / ("sgflow-jsonl-" + std::to_string(::getpid())) / "sub" / "out.jsonl";
  StageHarness h("type: core.jsonl_writer\nparams: {path: " + path.string() + "}\n");
  h.feed("in", Int{7}, 0, 2);
  h.feed("in", sgflow::msg::Text{"a \"quoted\"\nline"}, 1, 2);
  ASSERT_EQ(h.run().outcome, RunResult::Outcome::kCompleted);
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_EQ(s.str(),
            "{\"seq\":0,\"episode\":2,\"origin\":\"harness_feed\",\"type\":\"sgflow.msg.Int\",\"data\":{\"value\":7}}\n"
            "{\"seq\":1,\"episode\":2,\"origin\":\"harness_feed\",\"type\":\"sgflow.msg.Text\",\"data\":{\"text\":\"a \\\"quoted\\\"\\nline\"}}\n");
  std::filesystem::remove_all(path.parent_path().parent_path());
}

TEST(CoreJsonlWriter, AnUnwritablePathFailsInOpen) {
  StageHarness h("type: core.jsonl_writer\nparams: {path: /proc/sgflow-cannot-write-here.jsonl}\n");
  const auto& r = h.run();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("cannot open '/proc/sgflow-cannot-write-here.jsonl' for writing"), std::string::npos) << r.error;
}

TEST(Harness, BadSnippetsAndFeedsAreValidationErrors) {
  EXPECT_THROW(StageHarness("type: [x"), sgflow::ValidationError);
  EXPECT_THROW(StageHarness("params: {}"), sgflow::ValidationError);
  StageHarness unknown_port("type: core.affine\n");
  unknown_port.feed("inn", Int{1});
  try {
    unknown_port.run();
    FAIL() << "no error";
  } catch (const sgflow::ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("has no input 'inn'; did you mean 'in'?"), std::string::npos) << e.what();
  }
  StageHarness wrong_type("type: core.affine\n");
  wrong_type.feed("in", Blob{});
  try {
    wrong_type.run();
    FAIL() << "no error";
  } catch (const sgflow::ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("fed a sgflow.msg.Blob to input 'in', which takes sgflow.msg.Int"), std::string::npos) << e.what();
  }
  StageHarness bad_param("type: core.affine\n");
  bad_param.set("scale", "big");
  EXPECT_THROW(bad_param.run(), sgflow::ValidationError);
}

TEST(CoreReal, ToRealAndAffineRealComputeOnReals) {
  StageHarness to("type: core.to_real\n");
  for (int v : {-2, 0, 3}) to.feed("in", Int{v});
  ASSERT_EQ(to.run().outcome, RunResult::Outcome::kCompleted);
  std::vector<double> reals;
  for (const auto& r : to.values<Real>("out")) reals.push_back(r.value);
  EXPECT_EQ(reals, (std::vector<double>{-2.0, 0.0, 3.0}));

  StageHarness h("type: core.affine_real\nparams: {scale: 0.5, offset: -1.25}\n");
  for (double v : {-2.0, 0.0, 3.0, 1e6}) h.feed("in", Real{v});
  const auto& r = h.run();
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  std::vector<double> out;
  for (const auto& v : h.values<Real>("out")) out.push_back(v.value);
  EXPECT_EQ(out, (std::vector<double>{-2.25, -1.25, 0.25, 499998.75}));
  EXPECT_EQ(h.contract().outputs[0].type, "sgflow.msg.Real");

  StageHarness overflow("type: core.affine_real\nparams: {scale: 1e300}\n");
  overflow.feed("in", Real{1e300});
  EXPECT_EQ(overflow.run().outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(overflow.result().error.find("is not finite"), std::string::npos) << overflow.result().error;
}

TEST(CoreReal, AnIntegerOutputDoesNotFeedAffineReal) {
  StageHarness h("type: core.affine_real\n");
  h.feed("in", Int{1});
  EXPECT_THROW(h.run(), sgflow::ValidationError);
}

// A harness with the default registry loads the plugin of the type it names, not every installed plugin:
// the build tree's plugin directory also holds the OpenCV (vision, detector) and Embree (sim) plugins.
TEST(CoreHarness, LoadsOnlyThePluginOfTheStageUnderTest) {
  StageHarness h("type: core.throttle\nparams: {keep_every: 2}\n");
  for (int i = 0; i < 4; ++i) h.feed("in", Int{i});
  ASSERT_EQ(h.run().outcome, RunResult::Outcome::kCompleted);
  EXPECT_EQ(ints(h, "out").size(), 2u);
  const auto loaded = h.registry()->loaded_plugins();
  ASSERT_EQ(loaded.size(), 1u);
  EXPECT_EQ(std::filesystem::path(loaded[0]).filename(), "libsgflow_core.so");
  std::ifstream maps("/proc/self/maps");
  std::stringstream text;
  text << maps.rdbuf();
  for (const char* heavy : {"libopencv", "libembree", "libsgflow_vision_stages", "libsgflow_sim_tabletop"}) {
    EXPECT_EQ(text.str().find(heavy), std::string::npos) << heavy << " is mapped";
  }
  // Asking for more: list_all() loads every plugin of the search path.
  auto all = sgflow::PluginRegistry::with_defaults();
  const std::size_t types = all->list_all().size();
  EXPECT_GT(types, 20u);
  EXPECT_GT(all->loaded_plugins().size(), 1u);
}
