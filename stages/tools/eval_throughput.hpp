// sgflow eval throughput: the perception graph's frames per second with 1 and 2 workers, in one run.
#pragma once

#include <string>
#include <vector>

namespace sgflow::tools {

struct ThroughputOptions {
  std::string graph;  // default graphs/tabletop_perception.yaml
  int views = 96;     // frames per run (one sweep)
  int width = 640, height = 480;
  int rounds = 3;     // runs per worker count, interleaved (1, 2, 1, 2, ...)
  int max_workers = 2;
};

/// The graph file's text without the stages that only write files (JSON-lines writers, drawn views, Graphviz
/// reports); `removed`, when given, receives their ids. Throws std::runtime_error naming the file.
std::string without_file_outputs(const std::string& path, std::vector<std::string>* removed = nullptr);

/// Runs the graph without its file outputs (JSON-lines writers, drawn views), prints the table; 0, or 1
/// when a run fails.
int eval_throughput(const ThroughputOptions& options);

}  // namespace sgflow::tools
