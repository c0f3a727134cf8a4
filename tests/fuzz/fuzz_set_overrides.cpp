// `--set stage.param=value` overrides (LoadOptions::overrides), one per input line, applied to a fixed
// graph of core stages. A bad override must end in ValidationError naming it.
#include "fuzz_support.hpp"

#include <sgflow/engine.hpp>

#include <sstream>

namespace {
constexpr const char* kGraph = R"(name: fuzz_set
stages:
  numbers:
    type: core.counter
    params: {count: 10, rate_hz: 100}
  double:
    type: core.affine
    params: {scale: 2}
    inputs:
      in: numbers.out
  write:
    type: core.jsonl_writer
    params: {path: /nonexistent-fuzz-dir/out.jsonl}
    inputs:
      in: {from: double.out, policy: block, depth: 16}
)";

std::shared_ptr<sgflow::PluginRegistry> registry() {
  static const std::shared_ptr<sgflow::PluginRegistry> r = [] {
    auto made = std::make_shared<sgflow::PluginRegistry>();
    if (!made->load_plugin(SGFLOW_FUZZ_CORE_PLUGIN).empty()) __builtin_trap();
    return made;
  }();
  return r;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  sgflow::LoadOptions options;
  std::istringstream lines(sgflow::fuzz::text(data, size));
  for (std::string line; std::getline(lines, line) && options.overrides.size() < 16;) options.overrides.push_back(line);
  try {
    (void)sgflow::Pipeline::from_string(kGraph, "fuzz_set.yaml", registry(), options);
  } catch (const sgflow::ValidationError&) {
  }
  return 0;
}
