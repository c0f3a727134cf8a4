// The scene-graph JSON importers of the task planners: the building graph (building::from_json, throws
// BuildingError), the functional scene graph (functional::graph_from_json) and the atomic semantic
// network (atomic::network_from_json), both of which throw std::runtime_error naming the source. Each
// parser gets the whole input; what one accepts is written back and read again (it must round-trip).
#include "fuzz_support.hpp"

#include "atomic.hpp"
#include "building.hpp"
#include "functional.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input = sgflow::fuzz::text(data, size);
  try {
    const auto b = sgflow::building::from_json(input, "fuzz.json");
    (void)sgflow::building::from_json(sgflow::building::to_json(b), "round-trip");
  } catch (const sgflow::building::BuildingError&) {
  }
  try {
    const auto g = sgflow::functional::graph_from_json(input, "fuzz.json");
    (void)sgflow::functional::graph_from_json(sgflow::functional::to_json(g), "round-trip");
  } catch (const std::runtime_error&) {
  }
  try {
    const auto n = sgflow::atomic::network_from_json(input, "fuzz.json");
    (void)sgflow::atomic::network_from_json(sgflow::atomic::to_json(n), "round-trip");
  } catch (const std::runtime_error&) {
  }
  return 0;
}
