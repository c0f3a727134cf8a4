// The Taskography importer (building::import_taskography): the input is a domain and a problem, split at
// a line ";;;; problem". A bad pair must end in BuildingError (which carries the PDDL parser's errors).
#include "fuzz_support.hpp"

#include "building.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto [domain, problem] = sgflow::fuzz::split_at(sgflow::fuzz::text(data, size), ";;;; problem");
  const std::string domain_path = sgflow::fuzz::write_input(domain, ".domain.pddl");
  const std::string problem_path = sgflow::fuzz::write_input(problem, ".problem.pddl");
  try {
    const auto imported = sgflow::building::import_taskography(domain_path, problem_path);
    (void)sgflow::building::to_json(imported.building);
  } catch (const sgflow::building::BuildingError&) {
  }
  return 0;
}
