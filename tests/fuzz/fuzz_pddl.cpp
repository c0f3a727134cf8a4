// The PDDL parser of planner.symbolic and `sgflow plan`: the input parsed as a domain, as a problem of
// the tabletop domain (examples/domains/tabletop.pddl) and as a plan. Bad input must end in PddlError.
#include "fuzz_support.hpp"

#include "pddl.hpp"

#include <fstream>
#include <sstream>

namespace {
const sgflow::pddl::Domain& tabletop() {
  static const sgflow::pddl::Domain d = [] {
    std::ifstream in(SGFLOW_SOURCE_DIR "/examples/domains/tabletop.pddl");
    std::stringstream text;
    text << in.rdbuf();
    return sgflow::pddl::parse_domain(text.str(), "tabletop.pddl");
  }();
  return d;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input = sgflow::fuzz::text(data, size);
  try {
    (void)sgflow::pddl::parse_domain(input, "fuzz.pddl");
  } catch (const sgflow::pddl::PddlError&) {
  }
  try {
    (void)sgflow::pddl::parse_problem(tabletop(), input, "fuzz.pddl");
  } catch (const sgflow::pddl::PddlError&) {
  }
  try {
    (void)sgflow::pddl::parse_plan(input, "fuzz.plan");
  } catch (const sgflow::pddl::PddlError&) {
  }
  return 0;
}
