// Internal: how long a numeric sequence of a schema type (schemas/idl) may be before the generated JSON
// writers (schemas/sgflow_idlc.py) summarise it as {"size": N} instead of writing its elements.
#pragma once

#include <cstddef>

namespace sgflow::detail {

inline constexpr std::size_t kJsonArraySummaryLimit = 64;

/// This thread's limit: kJsonArraySummaryLimit unless a JsonFullArrays is alive on the thread.
std::size_t json_array_summary_limit() noexcept;

/// While alive, this thread's JSON writers write every element of every sequence (an image's bytes
/// too): what `sgflow replay --check` compares, so a difference deep in a large array is found and
/// named by its index, and `record cat --full`.
class JsonFullArrays {
 public:
  JsonFullArrays() noexcept;
  ~JsonFullArrays();
  JsonFullArrays(const JsonFullArrays&) = delete;
  JsonFullArrays& operator=(const JsonFullArrays&) = delete;

 private:
  std::size_t previous_;
};

}  // namespace sgflow::detail
