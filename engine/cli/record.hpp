// `sgflow record ...` (engine/cli/record.cpp).
#pragma once

#include <string>

namespace sgflow::cli {
int record_info(const std::string& path);
/// limit < 0: every message.
int record_cat(const std::string& path, const std::string& channel, long long limit);
}  // namespace sgflow::cli
