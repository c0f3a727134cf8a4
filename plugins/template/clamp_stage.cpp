// mylab.clamp: limits integers to [low, high]. A complete stage: contract, open, process, plugin entry.
#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>

#include <algorithm>

namespace mylab {

class Clamp : public sgflow::Stage {
 public:
  static constexpr sgflow::Input<sgflow::msg::Int> kIn{"in"};
  static constexpr sgflow::Output<sgflow::msg::Int> kOut{"out"};

  static sgflow::Contract contract() {
    sgflow::Contract c("Limits every integer to [low, high].");
    c.input(kIn, "integers");
    c.output(kOut, "the same integers, clamped");
    c.param<std::int64_t>("low", 0, "smallest value let through");
    c.param<std::int64_t>("high", 100, "largest value let through");
    return c;
  }

  sgflow::Status open(const sgflow::Params& params) override {
    low_ = params.get<std::int64_t>("low");
    high_ = params.get<std::int64_t>("high");
    if (low_ > high_) return sgflow::Status::error("low (" + std::to_string(low_) + ") is above high (" + std::to_string(high_) + ")");
    return sgflow::Status::ok();
  }

  sgflow::Status process(sgflow::Context& ctx) override {
    const auto value = ctx.get(kIn)->value;
    if (value < low_ || value > high_) ctx.count("clamped");
    ctx.emit(kOut, sgflow::msg::Int{std::clamp(value, low_, high_)});
    return sgflow::Status::ok();
  }

 private:
  std::int64_t low_ = 0;
  std::int64_t high_ = 100;
};

}  // namespace mylab

SGFLOW_PLUGIN("mylab_stages", sgflow::stage_type<mylab::Clamp>("mylab.clamp"))
