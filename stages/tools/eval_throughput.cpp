#include "eval_throughput.hpp"

#include <evaluation.hpp>
#include <interrupt.hpp>

#include <sgflow/engine.hpp>

#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <thread>
#include <stdexcept>
#include <vector>

namespace sgflow::tools {

std::string without_file_outputs(const std::string& path, std::vector<std::string>* removed) {
  YAML::Node g;
  try {
    g = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  YAML::Node stages = g["stages"];
  if (!stages.IsMap()) throw std::runtime_error(path + ": no 'stages' mapping");
  std::vector<std::string> ids;
  for (auto it = stages.begin(); it != stages.end(); ++it) {
    const YAML::Node type = it->second.IsMap() ? it->second["type"] : YAML::Node();
    const std::string t = type.IsScalar() ? type.Scalar() : "";
    if (t == "core.jsonl_writer" || t == "vision.annotate" || t == "report.scene_graph") ids.push_back(it->first.Scalar());
  }
  for (const auto& id : ids) stages.remove(id);
  if (removed != nullptr) *removed = std::move(ids);
  YAML::Emitter out;
  out << g;
  return out.c_str();
}

namespace {

using evaluation::Spread;
using evaluation::spread;

}  // namespace

int eval_throughput(const ThroughputOptions& o) {
  const std::string graph = o.graph.empty() ? evaluation::project_file("graphs/tabletop_perception.yaml") : o.graph;
  std::vector<std::string> removed;
  const std::string yaml = without_file_outputs(graph, &removed);
  const std::vector<std::string> overrides = {"world.views=" + std::to_string(o.views), "world.width=" + std::to_string(o.width),
                                              "world.height=" + std::to_string(o.height)};
  auto registry = PluginRegistry::with_defaults();
  const std::string base = std::filesystem::path(graph).parent_path().string();
  std::map<int, std::vector<double>> fps;
  std::map<int, std::map<std::string, double>> p50;  // workers -> stage -> p50 us (last round)
  std::vector<std::string> order;
  std::printf("perception throughput: %s at %dx%d, %d frames per run, without %zu file-writing stage(s); %d rounds, worker counts interleaved; "
              "%u cores on this machine\n",
              std::filesystem::path(graph).filename().c_str(), o.width, o.height, o.views, removed.size(), o.rounds,
              std::thread::hardware_concurrency());
  for (int round = 0; round < o.rounds && !evaluation::interrupted(); ++round) {
    for (int workers = 1; workers <= o.max_workers && !evaluation::interrupted(); ++workers) {
      LoadOptions lo;
      lo.overrides = overrides;
      auto pipeline = Pipeline::from_string(yaml, graph, registry, lo, base);
      RunOptions ro;
      ro.threads = workers;
      ro.quiet = true;
      const auto t0 = std::chrono::steady_clock::now();
      const RunResult r = pipeline->run(ro);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (r.outcome != RunResult::Outcome::kCompleted) {
        std::fprintf(stderr, "sgflow eval throughput: the run with %d worker(s) did not complete: %s\n", workers, r.error.c_str());
        return 1;
      }
      fps[workers].push_back(static_cast<double>(o.views) / seconds);
      for (const auto& s : r.stages) {
        p50[workers][s.id] = s.p50_us;
        if (round == 0 && workers == 1) order.push_back(s.id);
      }
      std::printf("  round %d, %d worker(s): %.2f frames/s (%.2f s)\n", round + 1, workers, fps[workers].back(), seconds);
      std::fflush(stdout);
    }
  }
  const bool partial = evaluation::interrupted();
  std::printf("\n%sworkers  frames/s (mean ± sd over %d rounds)  vs 1 worker\n", partial ? "(partial) " : "", o.rounds);
  const double base_fps = spread(fps[1]).mean;
  for (const auto& [workers, values] : fps) {
    const Spread s = spread(values);
    std::printf("%7d  %8.2f ± %-5.2f                        %.2fx\n", workers, s.mean, s.sd, base_fps > 0 ? s.mean / base_fps : 0.0);
  }
  std::printf("\nper-firing p50 (us), last round:\nstage        ");
  for (const auto& [workers, unused] : p50) std::printf("  %d worker(s)", workers);
  std::printf("\n");
  for (const auto& id : order) {
    std::printf("%-12s ", id.c_str());
    for (auto& [workers, stages] : p50) std::printf("  %11.0f", stages[id]);
    std::printf("\n");
  }
  return partial ? evaluation::interrupted_exit() : 0;
}

}  // namespace sgflow::tools
