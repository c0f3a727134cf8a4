// sgflow eval functional: paper 002 in the simulated kitchen (graph-then-plan, ablations, alignment).
#include "functional.hpp"

#include <evaluation.hpp>

#include <evaluation_main.hpp>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace sgflow::functional {

struct FunctionalEvalOptions {
  int kitchens = 100;            // random kitchens (wiring, 2-6 burners, 2-4 plugs, 2-4 remotes)
  std::uint64_t seed = 1;
};

namespace {

double pct(int a, int n) { return n ? 100.0 * a / n : 0.0; }


}  // namespace

int eval_functional(const FunctionalEvalOptions& o) {
  using namespace sgflow::functional;
  struct Config {
    const char* name;
    Knowledge knowledge;
    Probe probe;
  };
  const std::vector<Config> configs = {{"unified, halving tests", Knowledge::kUnified, Probe::kHalving},
                                       {"unified, one at a time", Knowledge::kUnified, Probe::kOneAtATime},
                                       {"spatial only", Knowledge::kSpatialOnly, Probe::kHalving},
                                       {"functional only", Knowledge::kFunctionalOnly, Probe::kHalving}};
  const std::vector<std::pair<std::string, std::vector<std::string>>> tasks = {
      {"burner by spatial reference", {"turn on the front left burner", "turn on the front right burner", "turn on the back left burner", "turn on the back right burner"}},
      {"lamp (which plug; plug in first)", {"turn on the lamp"}},
      {"tv (which remote; power first)", {"turn on the tv"}},
      {"fridge (handle)", {"open the fridge"}},
      {"microwave (power, door, button)", {"start the microwave"}}};
  std::printf("Functional scene graphs (paper 002): %d random kitchens (hidden knob-burner wiring over 2-6 burners, the lamp's plug among 2-4, "
              "the TV's remote among 2-4; the TV and microwave unplugged half the time, the microwave door open half the time)\n\n",
              o.kitchens);
  std::printf("%-34s", "success");
  for (const auto& c : configs) std::printf(" %24s", c.name);
  std::printf("\n");
  struct Stat {
    int n = 0, ok = 0;
  };
  std::map<std::string, std::vector<Stat>> success;
  std::vector<Stat> overall(configs.size()), prerequisite(configs.size());
  struct Probing {
    int ambiguities = 0, within = 0;
    double tests = 0, log2h = 0;
    int max_excess = -100;
  };
  std::vector<Probing> probing(2);
  double before_nodes = 0, before_edges = 0, before_action = 0, after_nodes = 0, after_edges = 0, after_action = 0;
  int aligned = 0;
  for (int i = 0; i < o.kitchens && !evaluation::interrupted(); ++i) {  // SIGINT: the kitchens so far (run_main)
    KitchenOptions ko;
    ko.seed = o.seed + static_cast<std::uint64_t>(i);
    ko.burners = 2 + 2 * (i % 3);
    ko.plugs = 2 + i % 3;
    ko.remotes = 2 + (i / 3) % 3;
    for (const auto& [task, instructions] : tasks) {
      for (const auto& instruction : instructions) {
        if (ko.burners == 2 && instruction.find("back") != std::string::npos) continue;  // one row
        auto& row = success[task];
        row.resize(configs.size());
        std::vector<bool> succeeded(configs.size());
        bool needed_prerequisite = false;
        for (std::size_t c = 0; c < configs.size(); ++c) {
          Kitchen k(ko);
          const Episode ep = run(k, instruction, configs[c].knowledge, configs[c].probe);
          succeeded[c] = ep.success;
          if (c == 0) needed_prerequisite = ep.needed_prerequisite;
          ++row[c].n;
          row[c].ok += ep.success;
          ++overall[c].n;
          overall[c].ok += ep.success;
          if (configs[c].knowledge == Knowledge::kUnified) {
            for (const auto& a : ep.ambiguities) {
              auto& p = probing[c];
              ++p.ambiguities;
              p.tests += a.interactions;
              p.log2h += std::log2(static_cast<double>(a.hypotheses));
              const int bound = static_cast<int>(std::ceil(std::log2(static_cast<double>(a.hypotheses)) - 1e-9));
              p.within += a.interactions <= bound;
              p.max_excess = std::max(p.max_excess, a.interactions - bound);
            }
          }
          if (c == 0) {
            ++aligned;
            before_nodes += ep.before.nodes;
            before_edges += ep.before.edges;
            before_action += ep.before.action;
            after_nodes += ep.after.nodes;
            after_edges += ep.after.edges;
            after_action += ep.after.action;
          }
        }
        // Success on the tasks whose plan (unified, halving) needed a prerequisite, under each configuration.
        if (needed_prerequisite) {
          for (std::size_t c = 0; c < configs.size(); ++c) {
            ++prerequisite[c].n;
            prerequisite[c].ok += succeeded[c];
          }
        }
      }
    }
  }
  for (const auto& [task, _] : tasks) {
    std::printf("%-34s", task.c_str());
    for (const auto& s : success[task]) std::printf(" %17.1f%% (%3d)", pct(s.ok, s.n), s.n);
    std::printf("\n");
  }
  std::printf("%-34s", "tasks with functional prerequisites");
  for (const auto& s : prerequisite) std::printf(" %17.1f%% (%3d)", pct(s.ok, s.n), s.n);
  std::printf("\n%-34s", "overall");
  for (const auto& s : overall) std::printf(" %17.1f%% (%3d)", pct(s.ok, s.n), s.n);
  std::printf("\n\nInteractions to resolve each ambiguity (H hypotheses; the minimum with yes/no observations is log2 H, ceil(log2 H) in the worst case):\n");
  for (std::size_t c = 0; c < 2; ++c) {
    const auto& p = probing[c];
    std::printf("  %-24s %4d ambiguities: mean %.2f tests vs mean log2 H %.2f; within ceil(log2 H): %.1f %%; worst excess over it: %+d\n", configs[c].name, p.ambiguities,
                p.ambiguities ? p.tests / p.ambiguities : 0.0, p.ambiguities ? p.log2h / p.ambiguities : 0.0, pct(p.within, p.ambiguities), p.max_excess);
  }
  const double n = std::max(1, aligned);
  std::printf("\nAlignment of the task graph with the truth (paper 002's reward terms), unified with halving tests, %d episodes:\n", aligned);
  std::printf("  before the updates: node IoU %.3f, edge similarity %.3f, action accuracy %.3f\n", before_nodes / n, before_edges / n, before_action / n);
  std::printf("  after the updates:  node IoU %.3f, edge similarity %.3f, action accuracy %.3f\n", after_nodes / n, after_edges / n, after_action / n);
  std::printf("\nPaper 002 (MomaGraph-Bench, multiple-choice planning): MomaGraph-R1 71.6 %% overall; ablation spatial-only 59.9, functional-only 64.9, "
              "unified 71.6 %%.\n");
  return 0;
}

}  // namespace sgflow::functional

using namespace sgflow::functional;

int main(int argc, char** argv) {
  sgflow::functional::FunctionalEvalOptions fe;
  CLI::App app{"Paper 002 in the simulated kitchen: success of graph-then-plan on tasks with functional prerequisites and "
                                              "spatial references, interactions per ambiguity against log2 of the hypotheses, the spatial-only and "
                                              "functional-only ablations, and the alignment scores"};
  app.name("sgflow eval functional");
  app.add_option("--kitchens", fe.kitchens, "Random kitchens")->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--seed", fe.seed, "First kitchen's seed")->capture_default_str();

  return sgflow::evaluation::run_main(app, argc, argv, [&] { return eval_functional(fe); });
}
