// The detector's palette files (detector::Palette::parse, what detector.segment's `palette` and
// `sgflow train palette`'s output are read with): bad input throws std::runtime_error naming the file and
// line. An accepted palette must be usable: every class has a name, a colour and a positive finite size,
// and every mix share is a finite non-negative number.
#include "fuzz_support.hpp"

#include "segment.hpp"

#include <cmath>
#include <stdexcept>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto p = sgflow::detector::Palette::parse(sgflow::fuzz::text(data, size), "fuzz.yaml");
    for (const auto& c : p.classes) {
      if (c.name.empty() || c.colors.empty()) __builtin_trap();
      for (int k = 0; k < 3; ++k) {
        if (!std::isfinite(c.size[k]) || c.size[k] <= 0) __builtin_trap();
      }
      for (const double m : c.mix) {
        if (!std::isfinite(m) || m < 0) __builtin_trap();
      }
      for (const auto& part : c.parts) {
        for (int k = 0; k < 3; ++k) {
          if (!std::isfinite(part.size[k]) || part.size[k] <= 0) __builtin_trap();
        }
      }
    }
  } catch (const std::runtime_error&) {
  }
  return 0;
}
