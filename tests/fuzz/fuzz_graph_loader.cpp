// The YAML graph loader: Pipeline::from_string with the core stage types known. A bad graph must end in
// ValidationError (every problem with its position), never anything else.
#include "fuzz_support.hpp"

#include <sgflow/engine.hpp>

namespace {
std::shared_ptr<sgflow::PluginRegistry> registry() {
  static const std::shared_ptr<sgflow::PluginRegistry> r = [] {
    auto made = std::make_shared<sgflow::PluginRegistry>();
    const std::string why = made->load_plugin(SGFLOW_FUZZ_CORE_PLUGIN);
    if (!why.empty()) __builtin_trap();
    return made;
  }();
  return r;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string yaml = sgflow::fuzz::text(data, size);
  try {
    auto pipeline = sgflow::Pipeline::from_string(yaml, "fuzz.yaml", registry(), {}, "/nonexistent-fuzz-dir");
    (void)pipeline->to_dot();
    (void)pipeline->partitions();
  } catch (const sgflow::ValidationError&) {
  }
  return 0;
}
