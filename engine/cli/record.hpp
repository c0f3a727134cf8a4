// `sgflow record ...` (engine/cli/record.cpp).
#pragma once

#include <sgflow/engine.hpp>

#include <functional>
#include <string>
#include <vector>

namespace sgflow::cli {
int record_info(const std::string& path);
/// limit < 0: every message.
int record_cat(const std::string& path, const std::string& channel, long long limit, bool full = false);
/// `sgflow replay --check FILE G` (engine/cli/replay.cpp): `options` carries the cut (replay_from),
/// threads and --deterministic; `keep`: where to leave the replay's own recording ("" : removed).
/// `interrupted`: true once SIGINT/SIGTERM came (the caller's watcher also stops the pipeline): the
/// check then compares nothing more and returns exit_code::kInterrupted.
int replay_check(Pipeline& pipeline, const std::string& graph_file, const std::vector<std::string>& plugin_paths,
                 const std::vector<std::string>& overrides, const std::string& recording, RunOptions options, const std::string& keep,
                 const std::function<bool()>& interrupted);
}  // namespace sgflow::cli
