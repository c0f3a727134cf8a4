// The 2DSGG relation model (sgg2d::ForestClassifier::load, OpenCV's YAML storage with an sgflow header,
// what sgg2d.relations' `model` parameter reads): bad input throws std::runtime_error naming the file.
// An accepted model must classify a pair of features into one of its relations.
#include "fuzz_support.hpp"

#include "relations.hpp"

#include <stdexcept>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = sgflow::fuzz::write_input(sgflow::fuzz::text(data, size), ".yml");
  try {
    auto model = sgflow::sgg2d::ForestClassifier::load(path);
    std::array<float, sgflow::sgg2d::kFeatures> x{};
    (void)model->classify({x});
  } catch (const std::runtime_error&) {
  }
  return 0;
}
