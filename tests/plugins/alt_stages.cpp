// An alternative plugin: `alt.affine` (a swap by changing `type:`) and its own `core.affine`, which
// shadows the core plugin's when this plugin comes earlier on the search path.
#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>

namespace {
template <int kFactor>
class Times : public sgflow::Stage {
 public:
  static constexpr sgflow::Input<sgflow::msg::Int> kIn{"in"};
  static constexpr sgflow::Output<sgflow::msg::Int> kOut{"out"};
  static sgflow::Contract contract() {
    sgflow::Contract c("test: multiplies by a fixed factor");
    c.input(kIn, "in");
    c.output(kOut, "out");
    c.param<std::int64_t>("scale", 1, "ignored; same parameters as core.affine");
    c.param<std::int64_t>("offset", 0, "ignored");
    return c;
  }
  sgflow::Status process(sgflow::Context& ctx) override {
    ctx.emit(kOut, sgflow::msg::Int{ctx.get(kIn)->value * kFactor});
    return sgflow::Status::ok();
  }
};
}  // namespace

SGFLOW_PLUGIN("sgflow_test_alt", sgflow::stage_type<Times<10>>("alt.affine"), sgflow::stage_type<Times<100>>("core.affine"))
