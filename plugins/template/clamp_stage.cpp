// mylab.clamp: limits integers to [low, high]. A complete stage: settings, contract, open, process,
// plugin entry. Each parameter is named once, in bind(): the contract declares what it binds and open()
// reads by it.
#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>

#include <algorithm>

namespace mylab {

class Clamp : public sgflow::Stage {
 public:
  static constexpr sgflow::Input<sgflow::msg::Int> kIn{"in"};
  static constexpr sgflow::Output<sgflow::msg::Int> kOut{"out"};

  struct Settings {  // the parameters' values; the defaults are the contract's
    std::int64_t low = 0;
    std::int64_t high = 100;
  };
  static void bind(sgflow::ParamBinder<Settings>& b) {
    b.param("low", &Settings::low, "smallest value let through");
    b.param("high", &Settings::high, "largest value let through");
  }

  static sgflow::Contract contract() {
    sgflow::Contract c("Limits every integer to [low, high].");
    c.input(kIn, "integers");
    c.output(kOut, "the same integers, clamped");
    sgflow::declare_params(c, &bind);
    return c;
  }

  sgflow::Status open(const sgflow::Params& params) override {
    s_ = sgflow::read_params(params, &bind);
    if (s_.low > s_.high) return sgflow::Status::error("low (" + std::to_string(s_.low) + ") is above high (" + std::to_string(s_.high) + ")");
    return sgflow::Status::ok();
  }

  sgflow::Status process(sgflow::Context& ctx) override {
    const auto value = ctx.get(kIn)->value;
    if (value < s_.low || value > s_.high) ctx.count("clamped");
    ctx.emit(kOut, sgflow::msg::Int{std::clamp(value, s_.low, s_.high)});
    return sgflow::Status::ok();
  }

 private:
  Settings s_;
};

}  // namespace mylab

SGFLOW_PLUGIN("mylab_stages", sgflow::stage_type<mylab::Clamp>("mylab.clamp"))
