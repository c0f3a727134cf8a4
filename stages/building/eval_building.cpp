// sgflow eval building: paper 001's Table 1 metrics for the planner backends over building scene graphs
// (generated buildings and Taskography's), printed beside the paper's.
#include "building.hpp"

#include <evaluation.hpp>
#include <progress.hpp>

#include <evaluation_main.hpp>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace sgflow::building {

struct BuildingEvalOptions {
  int buildings = 10;            // generated buildings
  int tasks = 10;                // generated tasks per building (and per Taskography problem)
  std::uint64_t seed = 1;
  std::string taskography;       // folder of taskographyv2tiny1 (default ../shared/data/taskography); "none": skip
  int taskography_limit = 0;     // problems (0: all)
  std::vector<std::string> backends = {"symbolic"};
  std::string url;               // llm backend
  std::string model = "default";
  std::string cache_dir;         // llm: reply cache (a rerun sends no request)
  bool no_cache = false;         // llm: bypass the cache
  double time_limit = 20;        // per round, s
  double improve = 0.05;         // symbolic: plan-shortening time, s
  int max_rounds = 3;
};

namespace {

struct Row {
  int n = 0, valid = 0, executable = 0, parseable = 0, timeout = 0;
  double ms = 0;
  long steps = 0;
  int plans = 0;
  std::vector<double> times;
  std::size_t nodes = 0, planned = 0;
};

double pct(int a, int n) { return n ? 100.0 * a / n : 0.0; }

using evaluation::median;
using evaluation::project_file;

}  // namespace

int eval_building(const BuildingEvalOptions& o) {
  using namespace sgflow::building;
  struct Case {
    const Building* b;
    std::string instruction;
  };
  std::vector<Building> worlds;
  worlds.reserve(static_cast<std::size_t>(o.buildings) + 64);
  std::vector<std::pair<std::size_t, std::string>> cases;
  for (int k = 0; k < o.buildings; ++k) {
    GenerateOptions g;
    g.seed = o.seed + static_cast<std::uint64_t>(k);
    worlds.push_back(generate(g));
    TaskOptions t;
    t.seed = g.seed;
    t.count = o.tasks;
    for (const auto& task : generate_tasks(worlds.back(), t)) cases.emplace_back(worlds.size() - 1, task.instruction);
  }
  const std::size_t generated = cases.size();
  std::string tg = o.taskography.empty() ? project_file("../shared/data/taskography") : o.taskography;
  std::size_t imported = 0, own_goals = 0;
  if (tg != "none") {
    const auto dir = std::filesystem::path(tg) / "taskographyv2tiny1";
    const auto domain = std::filesystem::path(tg) / "taskographyv2tiny1.pddl";
    if (!std::filesystem::exists(domain)) {
      std::printf("Taskography: %s is absent; only generated buildings are evaluated\n", domain.string().c_str());
    } else {
      std::vector<std::string> problems;
      for (const auto& e : std::filesystem::directory_iterator(dir))
        if (e.path().extension() == ".pddl") problems.push_back(e.path().string());
      std::sort(problems.begin(), problems.end());
      if (o.taskography_limit > 0 && static_cast<int>(problems.size()) > o.taskography_limit) problems.resize(static_cast<std::size_t>(o.taskography_limit));
      for (const auto& p : problems) {
        Imported im = import_taskography(domain.string(), p);
        worlds.push_back(std::move(im.building));
        ++imported;
        if (!im.instruction.empty()) {
          cases.emplace_back(worlds.size() - 1, im.instruction);
          ++own_goals;
        }
        TaskOptions t;
        t.seed = o.seed + imported;
        t.count = o.tasks;
        for (const auto& task : generate_tasks(worlds.back(), t)) cases.emplace_back(worlds.size() - 1, task.instruction);
      }
    }
  }
  std::printf("Building planning (paper 001 Sec. 5.2 metrics): %zu tasks = %zu on %d generated buildings + %zu on %zu Taskography tiny1 buildings "
              "(%zu of them the problem's own goal)\n",
              cases.size(), generated, o.buildings, cases.size() - generated, imported, own_goals);
  // Graph sizes, full and pruned.
  double nodes = 0, nodes_pruned = 0, chars = 0, chars_pruned = 0;
  for (const auto& [w, instruction] : cases) {
    const Pruned p = prune(worlds[w], instruction);
    nodes += static_cast<double>(p.nodes_before);
    nodes_pruned += static_cast<double>(p.nodes_after);
    chars += static_cast<double>(p.chars_before);
    chars_pruned += static_cast<double>(p.chars_after);
  }
  const double n = static_cast<double>(std::max<std::size_t>(1, cases.size()));
  std::printf("Semantic pruning: mean %.0f -> %.0f nodes (-%.0f %%), JSON %.0f -> %.0f characters (-%.0f %%, ~%.0f -> %.0f tokens at 4 characters each)\n\n",
              nodes / n, nodes_pruned / n, 100 * (1 - nodes_pruned / std::max(1.0, nodes)), chars / n, chars_pruned / n, 100 * (1 - chars_pruned / std::max(1.0, chars)),
              chars / n / 4, chars_pruned / n / 4);
  // Shortest plan lengths, computed apart from the planners (building::optimal_plan_length).
  std::vector<int> optimal;
  double optimal_sum = 0;
  int optimal_n = 0;
  for (const auto& [w, instruction] : cases) {
    std::string error;
    const auto goals = parse_instruction(worlds[w], instruction, error);
    optimal.push_back(error.empty() ? optimal_plan_length(worlds[w], goals) : -1);
    if (optimal.back() >= 0) {
      optimal_sum += optimal.back();
      ++optimal_n;
    }
  }
  std::printf("Shortest plans (computed apart from the planners, %d of %zu tasks): mean length %.2f\n\n", optimal_n, cases.size(), optimal_n ? optimal_sum / optimal_n : 0.0);
  std::printf("%-9s %-22s %8s %11s %10s %8s %10s %10s %12s %10s\n", "backend", "configuration", "valid", "executable", "parseable", "timeout", "mean time", "median", "mean length",
              "shortest");
  evaluation::Progress progress;
  // SIGINT (run_main): the task under way finishes, its configuration's row covers the tasks done.
  for (const std::string& backend : o.backends) {
    if (evaluation::interrupted()) break;
    if (backend == "llm" && o.url.empty()) {
      std::printf("%-9s %-22s not run: no --url (an OpenAI-compatible endpoint) was given\n", "llm", "(all four)");
      continue;
    }
    for (bool iterative : {false, true}) {
      for (bool pruned : {false, true}) {
        if (evaluation::interrupted()) break;
        PlanOptions po;
        po.backend = backend == "llm" ? Backend::kLlm : Backend::kSymbolic;
        po.iterative = iterative;
        po.pruned = pruned;
        po.max_rounds = o.max_rounds;
        po.time_limit_s = o.time_limit;
        po.improve_s = o.improve;
        po.llm.url = o.url;
        po.llm.model = o.model;
        po.llm.cache_dir = o.cache_dir;
        if (o.no_cache) po.llm.cache = llm::Options::Cache::kOff;
        Row row;
        int at_optimum = 0, compared = 0;
        for (std::size_t c = 0; c < cases.size() && !evaluation::interrupted(); ++c) {
          progress.update(backend + (iterative ? ", iterative" : ", single-shot") + (pruned ? ", pruned" : ", full") + ": tasks", c, cases.size());
          const auto& [w, instruction] = cases[c];
          const Building& b = worlds[w];
          const PlanResult r = plan(b, instruction, po);
          std::string error;
          const auto goals = parse_instruction(b, instruction, error);
          ++row.n;
          row.parseable += r.parseable && r.found;
          row.timeout += r.timeout;
          row.ms += r.ms;
          row.times.push_back(r.ms);
          if (r.found) {
            const Execution ex = execute(b, r.steps);
            row.executable += ex.executable;
            if (ex.executable && error.empty() && check_goals(ex.final, goals).empty()) {
              ++row.valid;
              if (optimal[c] >= 0) {
                ++compared;
                at_optimum += static_cast<int>(r.steps.size()) == optimal[c];
              }
            }
            row.steps += static_cast<long>(r.steps.size());
            ++row.plans;
          }
        }
        std::string config = std::string(iterative ? "iterative" : "single-shot") + ", " + (pruned ? "pruned" : "full");
        progress.clear();
        if (row.n == 0 && evaluation::interrupted()) break;
        if (static_cast<std::size_t>(row.n) < cases.size()) config += " (" + std::to_string(row.n) + " tasks)";
        std::printf("%-9s %-22s %7.1f%% %10.1f%% %9.1f%% %7.1f%% %7.1f ms %7.1f ms %12.2f %9.1f%%\n", backend.c_str(), config.c_str(), pct(row.valid, row.n),
                    pct(row.executable, row.n), pct(row.parseable, row.n), pct(row.timeout, row.n), row.ms / std::max(1, row.n), median(row.times),
                    row.plans ? static_cast<double>(row.steps) / row.plans : 0.0, pct(at_optimum, compared));
        std::fflush(stdout);
      }
    }
  }
  std::printf(
      "\nPaper 001 Table 1 (Gemini 1.5, Gibson scenes; its columns as printed):\n"
      "          Single, Full           50.88%%       4.11%%     41.47%%    2.14%%     1.06 s               14.95\n"
      "          Single, Pruned         38.53%%       0.88%%     53.82%%    8.23%%     0.95 s               13.67\n"
      "          Iterative, Full        62.94%%       4.41%%     32.06%%    2.05%%     3.87 s               15.76\n"
      "          Iterative, Pruned      55.29%%       1.18%%     40.29%%    4.71%%    10.45 s               15.07\n"
      "Valid: executable and the goals hold (this table); executable: every step feasible; parseable: a plan came back in the "
      "expected form; timeout: a round over --time-limit; shortest: valid plans as short as the shortest plan.\n");
  return 0;
}

}  // namespace sgflow::building

using namespace sgflow::building;

int main(int argc, char** argv) {
  sgflow::building::BuildingEvalOptions be;
  CLI::App app{"Paper 001's Table 1 metrics (valid, executable, parseable, timeout, mean time, mean length) for single-shot/"
                                            "iterative x full/pruned planning over building scene graphs: generated buildings and the Taskography tiny1 ones"};
  app.name("sgflow eval building");
  app.add_option("--buildings", be.buildings, "Generated buildings")->capture_default_str()->check(CLI::Range(0, 100000));
  app.add_option("--tasks", be.tasks, "Generated tasks per building")->capture_default_str()->check(CLI::Range(0, 100000));
  app.add_option("--seed", be.seed, "First building's seed")->capture_default_str();
  app.add_option("--taskography", be.taskography, "Folder with taskographyv2tiny1.pddl and its problems (default ../shared/data/taskography; none: skip)");
  app.add_option("--taskography-limit", be.taskography_limit, "Taskography problems at most (0: all)")->check(CLI::Range(0, 100000));
  app.add_option("--backends", be.backends, "symbolic and/or llm")->check(CLI::IsMember({"symbolic", "llm"}));
  app.add_option("--url", be.url, "llm: OpenAI-compatible chat-completions endpoint");
  app.add_option("--model", be.model, "llm: model name");
  app.add_option("--cache-dir", be.cache_dir, "llm: reply cache folder; a rerun sends no request (see stages/llm)");
  app.add_flag("--no-cache", be.no_cache, "llm: bypass the reply cache");
  app.add_option("--time-limit", be.time_limit, "Seconds per planning round")->capture_default_str()->check(CLI::Range(0.01, 3600.0));
  app.add_option("--improve", be.improve, "Symbolic: seconds spent shortening the first plan (0: none)")->capture_default_str()->check(CLI::Range(0.0, 600.0));
  app.add_option("--max-rounds", be.max_rounds, "Iterative: planning rounds in all")->capture_default_str()->check(CLI::Range(1, 100));

  return sgflow::evaluation::run_main(app, argc, argv, [&] { return eval_building(be); });
}
