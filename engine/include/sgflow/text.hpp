// Small text helpers for stage authors writing clear error messages.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace sgflow {

/// "; did you mean 'x'?" for the candidate closest to `word` (Levenshtein distance within a third of its
/// length, at least 2), else "". Append it to an "unknown ..." message.
std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates);

}  // namespace sgflow
