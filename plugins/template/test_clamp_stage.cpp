// The plugin's own test, through the stage harness.
#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

using sgflow::msg::Int;

namespace {
std::shared_ptr<sgflow::PluginRegistry> registry() { return sgflow::PluginRegistry::with_defaults({MYLAB_PLUGIN_DIR}); }
}  // namespace

TEST(Clamp, LimitsValuesAndCountsThem) {
  sgflow::testing::StageHarness h("type: mylab.clamp\nparams: {low: 0, high: 10}\n", registry());
  for (int v : {-5, 3, 42}) h.feed("in", Int{v});
  const auto& result = h.run();
  ASSERT_EQ(result.outcome, sgflow::RunResult::Outcome::kCompleted) << result.error;
  std::vector<std::int64_t> out;
  for (const auto& v : h.values<Int>("out")) out.push_back(v.value);
  EXPECT_EQ(out, (std::vector<std::int64_t>{0, 3, 10}));
  EXPECT_EQ(result.stage("stage")->counters.at("clamped"), 2);
}

TEST(Clamp, RefusesAnEmptyRange) {
  sgflow::testing::StageHarness h("type: mylab.clamp\nparams: {low: 5, high: 1}\n", registry());
  const auto& result = h.run();
  EXPECT_EQ(result.outcome, sgflow::RunResult::Outcome::kFailed);
  EXPECT_NE(result.error.find("low (5) is above high (1)"), std::string::npos) << result.error;
}
