// An alternative plugin: `alt.affine` (a swap by changing `type:`) and its own `core.affine`, which
// shadows the core plugin's when this plugin comes earlier on the search path; and `alt.slow_open`, a
// stage whose open() takes a while (for interrupting a run while its stages are opened).
#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>

#include <chrono>
#include <fstream>
#include <thread>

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

/// Forwards its input; open() first writes `marker` (when set), so a test knows that opening has begun,
/// then sleeps `open_ms`.
class SlowOpen : public sgflow::Stage {
 public:
  static constexpr sgflow::Input<sgflow::msg::Int> kIn{"in"};
  static constexpr sgflow::Output<sgflow::msg::Int> kOut{"out"};
  static sgflow::Contract contract() {
    sgflow::Contract c("test: forwards its input; open() writes `marker`, then sleeps open_ms");
    c.input(kIn, "in");
    c.output(kOut, "out");
    c.param<std::int64_t>("open_ms", 1000, "time spent in open()").range(0, 600000);
    c.param<std::string>("marker", "", "file written when open() begins (empty: none)");
    return c;
  }
  sgflow::Status open(const sgflow::Params& p) override {
    if (const auto marker = p.get<std::string>("marker"); !marker.empty()) std::ofstream(marker) << "opening\n";
    std::this_thread::sleep_for(std::chrono::milliseconds(p.get<std::int64_t>("open_ms")));
    return sgflow::Status::ok();
  }
  sgflow::Status process(sgflow::Context& ctx) override {
    ctx.emit(kOut, *ctx.get(kIn));
    return sgflow::Status::ok();
  }
};
}  // namespace

SGFLOW_PLUGIN("sgflow_test_alt", sgflow::stage_type<Times<10>>("alt.affine"), sgflow::stage_type<Times<100>>("core.affine"),
              sgflow::stage_type<SlowOpen>("alt.slow_open"))
